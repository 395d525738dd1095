"""Studies across arms and configurations, built on the workspace analysis.

Modules, in the order they build on each other:

* :mod:`~ftrobot.studies.k_search`: the configuration of largest K within the
  joint limits (Nelder-Mead, K is not smooth), for every study;
* :mod:`~ftrobot.studies.k_histogram`: K counted on fixed bins;
* :mod:`~ftrobot.studies.best_k`: K at its best configuration, plain and
  scale-free (``R_max = 1``);
* :mod:`~ftrobot.studies.profile`: the fault-tolerance profile of one arm
  (volumes, K distribution, critical joint, best K);
* :mod:`~ftrobot.studies.compare`: the profiles of several arms side by side
  and their table;
* :mod:`~ftrobot.studies.tool_offset`: how far a longer tool rescues the
  PA-10-like elbow (Section IV);
* :mod:`~ftrobot.studies.tool_offset_report`: that study as CSV and text.

The figures of the studies are in :mod:`ftrobot.plots`. This layer imports
:mod:`ftrobot.workspace` and below.

The public names are in the flat API, :mod:`ftrobot`; import the modules
themselves for the rest.
"""
