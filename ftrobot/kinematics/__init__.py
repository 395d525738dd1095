"""Compiled kinematics: a serial chain as arrays and the numba kernels on it.

Modules, in the order they build on each other:

* :mod:`~ftrobot.kinematics.chain`: :class:`Chain` and :class:`ChainArrays`,
  the arrays the kernels take, extracted from an :class:`~ftrobot.arm.ArmModel`;
* :mod:`~ftrobot.kinematics.kernels`: FK, Jacobian, K (Eq. (3)) and the
  damped-least-squares IK, compiled with numba;
* :mod:`~ftrobot.kinematics.engine`: :class:`BatchEngine`, the kernels over
  many configurations on all cores.

This layer imports :mod:`ftrobot.arm` (to read a model) and below. Every
kernel is checked against Pinocchio in ``tests/kinematics``.
"""

from ftrobot.kinematics.chain import Chain, ChainArrays, chain_from_arm
from ftrobot.kinematics.engine import BatchEngine, BatchIKResult

__all__ = ["BatchEngine", "BatchIKResult", "Chain", "ChainArrays", "chain_from_arm"]
