"""Every figure and the animation; the only package that imports matplotlib.

:mod:`.style` holds the colours and sizes all figures share; :mod:`.trajectory` a run's path and
time series; :mod:`.hardware` wheel speeds and the rate study; :mod:`besselnav.plots.sweep`,
:mod:`besselnav.plots.comparison` and :mod:`besselnav.plots.bench` the figures of those commands;
:mod:`.animation` the GIF.  Each module loads matplotlib when it is imported, so the command line
imports them only when a figure is drawn.
"""
