"""Worker processes report the progress of the items they run (besselnav.studies.parallel): a
long item moves a study's progress bar before it ends."""

from __future__ import annotations

import time
from collections.abc import Callable

from besselnav.studies.parallel import run_in_processes


def slow_square(item: float, progress: Callable[[float], None]) -> float:
    """A long item: reports a quarter, a half and three quarters done on its way."""
    for share in (0.25, 0.5, 0.75):
        time.sleep(0.3 * item)
        progress(share)
    time.sleep(0.3 * item)
    return item * item


def test_a_pool_reports_the_items_under_way_and_returns_every_result() -> None:
    seen: list[dict[int, float]] = []
    results = dict(run_in_processes(slow_square, [2.0, 0.5, 0.5], workers=2, running=seen.append))
    assert results == {0: 4.0, 1: 0.25, 2: 0.25}
    # The long item (index 0) was seen under way, part done, before it ended.
    shares = sorted({fractions[0] for fractions in seen if 0 in fractions})
    assert shares and 0.0 < max(shares) < 1.0 and set(shares) <= {0.0, 0.25, 0.5, 0.75}
    assert all(0.0 <= f <= 1.0 for fractions in seen for f in fractions.values())


def test_in_this_process_each_report_is_passed_on_as_it_comes() -> None:
    seen: list[dict[int, float]] = []
    results = list(run_in_processes(slow_square, [0.01, 0.02], workers=1, running=seen.append))
    assert results == [(0, 0.0001), (1, 0.0004)]
    assert seen == [{0: 0.25}, {0: 0.5}, {0: 0.75}, {1: 0.25}, {1: 0.5}, {1: 0.75}]
