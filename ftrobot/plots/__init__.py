"""Every matplotlib figure of ftrobot (Agg backend, imported only when plotting).

Modules:

* :mod:`~ftrobot.plots.figures`: convergence (Fig. 2), sorted reach (Fig. 3),
  K histograms and workspace slices.

This layer reads results of :mod:`ftrobot.workspace` and the studies; nothing
below imports it.
"""
