"""Post-failure analysis: what an arm still reaches after a joint locks.

The room above :mod:`ftrobot.workspace` (its samples, estimates and stores):

* :mod:`~ftrobot.failure.grid`: post-failure workspaces for every joint locked
  at every angle of a grid, each lock by the locked arm's IK (``ftrobot failure``);
* :mod:`~ftrobot.failure.loops`: the post-failure 6-D workspaces of every lock
  angle at once from the self-motion loops' joint intervals (``--method loops``);
* :mod:`~ftrobot.failure.union`: the union of the two methods' retained
  samples, the tightest lower bound of a post-failure 6-D workspace.

This layer imports :mod:`ftrobot.workspace` and below; :mod:`ftrobot.studies`
and :mod:`ftrobot.sweep` build on it.
"""
