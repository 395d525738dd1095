"""All column orders of a Jacobian as designs, measured on a Dask cluster (Fig. 3).

Modules, in pipeline order:

* :mod:`~ftrobot.sweep.run`: options, the per-design evaluation (synthesis,
  URDF, Pinocchio, R_max, optionally the volumes) and the task loop;
* :mod:`~ftrobot.sweep.store`: the SQLite store, one committed row per design;
* :mod:`~ftrobot.sweep.cluster`: the Dask client (a LocalCluster on loopback,
  or an existing scheduler);
* :mod:`~ftrobot.sweep.report`: rankings, CSV and the Fig. 3 plot of a store.

This layer imports :mod:`ftrobot.workspace`, :mod:`ftrobot.design` and below.

The public names are in the flat API, :mod:`ftrobot`; import the modules
themselves for the rest.
"""
