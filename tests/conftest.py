import os

# Figures are rendered off-screen; set before anything imports matplotlib.
os.environ.setdefault("MPLBACKEND", "Agg")
