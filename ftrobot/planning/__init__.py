"""Failure-tolerant path planning: a joint motion along a path that a locked joint can finish.

Modules, in the order they build on each other:

* :mod:`~ftrobot.planning.path`: task paths (CSV, lines, circles) and their resampling.
* :mod:`~ftrobot.planning.near_kernel`: compiled distances: the graph's edges, loop membership.
* :mod:`~ftrobot.planning.locked_kernel`: compiled path following, with or without a locked joint.
* :mod:`~ftrobot.planning.continuation`: the survival of every failure of many starts.
* :mod:`~ftrobot.planning.candidates`: candidate configurations at each waypoint (the self-motion).
* :mod:`~ftrobot.planning.graph`: the layered graph and its exact dynamic programme.
* :mod:`~ftrobot.planning.baselines`: DLS tracking and K-greedy gradient projection.
* :mod:`~ftrobot.planning.plan`: :func:`plan_path` and its result, :class:`Plan`.
* :mod:`~ftrobot.planning.verify`: the independent checks on Pinocchio.

Definitions and results: ``docs/planning.md``.
"""
