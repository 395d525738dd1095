"""From a Jacobian to a physical arm: joint axes, a DH table and a URDF.

Modules, in pipeline order:

* :mod:`~ftrobot.design.synthesis`: a realizable Jacobian (in any column
  order) to joint axis lines and the design-point angles;
* :mod:`~ftrobot.design.dh`: standard DH tables (Table I), their FK and Jacobian;
* :mod:`~ftrobot.design.urdf_export`: a DH table to a URDF that Pinocchio loads.

This layer imports :mod:`ftrobot.jacobian` and :mod:`ftrobot.exceptions` only.

The public names are in the flat API, :mod:`ftrobot`; import the modules
themselves for the rest.
"""
