"""All column orders of a Jacobian as designs, measured on a Dask cluster (Fig. 3).

Modules, in pipeline order:

* :mod:`~ftrobot.sweep.run`: options, the per-design evaluation (synthesis,
  URDF, Pinocchio, R_max, optionally the measures) and the task loops;
* :mod:`~ftrobot.sweep.measures`: a design's full measures (``analyze`` and
  ``failure_analysis``) and its cheap screen measures;
* :mod:`~ftrobot.sweep.screen`: the screen's confidence bounds and its drop
  rule, proved safe (dominance with a margin);
* :mod:`~ftrobot.sweep.store`: the SQLite store, one committed row per design;
* :mod:`~ftrobot.sweep.cluster`: the Dask client (a LocalCluster on loopback,
  or an existing scheduler);
* :mod:`~ftrobot.sweep.report`: rankings, CSV and the JSON export of a store;
* :mod:`~ftrobot.sweep.pareto`: the Pareto front, the recommended arm and the
  front designs' URDFs;
* :mod:`~ftrobot.sweep.certificate`: which front designs are proven on the
  true front of all ``n!`` orders (from the same bounds), finished sweep or not.

This layer imports :mod:`ftrobot.workspace`, :mod:`ftrobot.design` and below.

The public names are in the flat API, :mod:`ftrobot`; import the modules
themselves for the rest.
"""
