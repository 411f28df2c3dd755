"""A navigation benchmark: Bessel's controller against the controllers people use instead.

Layers: :mod:`.world` (worlds, cases and the robot's limits), the suites that make them, the
controllers (the baselines and Bessel's controller as a per-sample controller), the one sampled
loop that runs every controller with the same limits and collision check, the metrics, and the
runner that spreads cases over processes or a Dask cluster.
"""
