"""Every matplotlib figure of ftrobot (Agg backend, matplotlib imported only when drawing).

Each function draws results that were already computed and returns the path
of the image it wrote; the format follows the suffix (``.png``, ``.pdf``, ``.svg``).

Modules, in pipeline order:

* :mod:`~ftrobot.plots.figure`: the one backend set-up and save helper;
* :mod:`~ftrobot.plots.workspace`: the distribution of K over samples and a
  slice of the sampled workspace (one analysis);
* :mod:`~ftrobot.plots.convergence`: Fig. 2, the estimates against the sample
  count (from the points or the CSV of ``ftrobot analyze --plot``);
* :mod:`~ftrobot.plots.sweep`: Fig. 3, the maximum reach of many designs in
  increasing order;
* :mod:`~ftrobot.plots.compare`: K histograms, volumes and critical joints of
  several arms;
* :mod:`~ftrobot.plots.tool_offset`: the PA-10-like arm against the tool offset;
* :mod:`~ftrobot.plots.failure`: the failure map and the survivors' slice of a
  post-failure analysis;
* :mod:`~ftrobot.plots.self_motion`: K and the joint angles along a self-motion loop;
* :mod:`~ftrobot.plots.optimize`: K against iteration of ``ftrobot optimize-jacobian``;
* :mod:`~ftrobot.plots.pareto`: the Pareto front of a sweep, every pair of its objectives.

This layer reads results of :mod:`ftrobot.workspace`, :mod:`ftrobot.sweep`
and :mod:`ftrobot.studies`; nothing below imports it.
"""

from ftrobot.plots.compare import plot_comparison
from ftrobot.plots.convergence import plot_convergence, plot_convergence_csv
from ftrobot.plots.failure import plot_failure_map, plot_failure_slice
from ftrobot.plots.sweep import plot_fig3, plot_reach_sorted
from ftrobot.plots.tool_offset import plot_tool_offset
from ftrobot.plots.workspace import plot_k_histogram, plot_workspace_slice

__all__ = [
    "plot_comparison",
    "plot_convergence",
    "plot_convergence_csv",
    "plot_failure_map",
    "plot_failure_slice",
    "plot_fig3",
    "plot_k_histogram",
    "plot_reach_sorted",
    "plot_tool_offset",
    "plot_workspace_slice",
]
