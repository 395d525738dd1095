"""Compiled kinematics: a serial chain as arrays and the numba kernels on it.

Modules, in the order they build on each other:

* :mod:`~ftrobot.kinematics.chain`: :class:`Chain` and :class:`ChainArrays`,
  the arrays the kernels take, extracted from an :class:`~ftrobot.arm.ArmModel`;
* :mod:`~ftrobot.kinematics.fk`: the tip pose and the 6 x n Jacobian, and the
  orientation error ``log3``;
* :mod:`~ftrobot.kinematics.k_kernel`: K (Eq. (3)) of a Jacobian and the
  post-failure determinant signs, and the watch of K along an IK path;
* :mod:`~ftrobot.kinematics.ik_kernel`: the damped-least-squares IK, its
  target, options, outcome and buffers as named tuples;
* :mod:`~ftrobot.kinematics.dispatch`: each kernel over many rows on all
  cores (numba threads);
* :mod:`~ftrobot.kinematics.engine`: :class:`BatchEngine`, the Python API of
  the batched kernels;
* :mod:`~ftrobot.kinematics.kernel_cache`: one freshness stamp over every
  kernel source for numba's on-disk caches (an edit of one kernel file
  recompiles the kernels that inline it).

The kernel modules (``fk``, ``k_kernel``, ``ik_kernel``, ``dispatch``) are
compiled with numba and allocate nothing in their inner loops.

This layer imports :mod:`ftrobot.arm` (to read a model) and below. Every
kernel is checked against Pinocchio in ``tests/kinematics``.

The public names are in the flat API, :mod:`ftrobot`; import the modules
themselves for the rest.
"""
