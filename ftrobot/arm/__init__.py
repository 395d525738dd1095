"""The arm on Pinocchio: loading a URDF, the bundled robots, IK and self-motion.

Modules, in the order they build on each other:

* :mod:`~ftrobot.arm.urdf_chain`: any URDF's chain: its tip, its base frame,
  ``continuous`` joints as full-turn ones, mimic joints locked;
* :mod:`~ftrobot.arm.model`: :class:`ArmModel` (a Pinocchio model reduced to
  the chain to a tip frame), FK, the tool-point Jacobian and K(q);
* :mod:`~ftrobot.arm.scale`: K's scale: the arm's length, the scale-free K_s
  and its threshold, a singular design point;
* :mod:`~ftrobot.arm.ik`: the reference damped-least-squares IK on Pinocchio
  and :class:`IKOptions`, shared with the compiled engine;
* :mod:`~ftrobot.arm.self_motion`: the motion the other joints keep when one
  is locked (the null space of ``^f J``);
* :mod:`~ftrobot.arm.pa10`: the PA-10-like arm and its tool offset;
* :mod:`~ftrobot.arm.robots`: the registry of bundled robots (Robot 1,
  Robot 2, PA-10-like, panda, xarm7).

This layer imports :mod:`ftrobot.design`, :mod:`ftrobot.jacobian` and
Pinocchio, never the compiled kinematics or anything above.

The public names are in the flat API, :mod:`ftrobot`; import the modules
themselves for the rest.
"""
