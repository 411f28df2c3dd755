import os

from hypothesis import settings

# Figures are rendered off-screen; set before anything imports matplotlib.
os.environ.setdefault("MPLBACKEND", "Agg")

# Property tests are deterministic in CI: the same examples on every run, so that a submission is
# never rejected, nor a defect let through, by luck. `--hypothesis-profile explore` draws fresh
# random examples, 2,000 per property test (see docs/testing.md); a failure it finds is added to
# the test as an explicit @example and fixed.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile(
    "explore", derandomize=False, max_examples=2000, deadline=None, print_blob=True
)
settings.load_profile("ci")
