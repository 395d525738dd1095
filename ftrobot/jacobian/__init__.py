"""The Jacobian and its local measures: where a design starts.

Modules, in pipeline order:

* :mod:`~ftrobot.jacobian.matrix`: 6 x n Jacobians, the paper's Eq. (6), the
  canonical optimally fault-tolerant Jacobian of Eq. (5), column orders;
* :mod:`~ftrobot.jacobian.fault_tolerance`: K of Eq. (3), the post-failure
  singular values of Eq. (2) and the bound of Eq. (4);
* :mod:`~ftrobot.jacobian.realizability`: whether each column is a revolute
  joint's, and the nearest realizable Jacobian;
* :mod:`~ftrobot.jacobian.columns`: revolute columns from three angles each,
  realizable by construction;
* :mod:`~ftrobot.jacobian.optimize`: the realizable Jacobian of largest K;
* :mod:`~ftrobot.jacobian.files`: reading Jacobians from ``.csv`` / ``.npy``.

This layer imports only :mod:`ftrobot.exceptions`, numpy and scipy.

The public names are in the flat API, :mod:`ftrobot`; import the modules
themselves for the rest.
"""
