"""Post-failure analysis: what an arm still reaches after a joint locks.

The room above :mod:`ftrobot.workspace` (its samples, estimates and stores):

* :mod:`~ftrobot.failure.grid`: post-failure workspaces for every joint locked
  at every angle of a grid, each lock by the locked arm's IK (``ftrobot failure``);
* :mod:`~ftrobot.failure.loops`: the post-failure 6-D workspaces of every lock
  angle at once from the self-motion loops' joint intervals (``--method loops``);
* :mod:`~ftrobot.failure.union`: the union of the two methods' retained
  samples, the tightest lower bound of a post-failure 6-D workspace.
* :mod:`~ftrobot.failure.pairs`: two failures, every pair of joints locked at
  every pair of grid angles in the 3-D task (``--failures 2``).
* artificial joint limits and the failure-tolerant workspace FTW(B)
  (``ftrobot limits``): :mod:`~ftrobot.failure.box` (the box),
  :mod:`~ftrobot.failure.loop_points` and :mod:`~ftrobot.failure.box_kernel`
  (the loops' configurations and the box test), :mod:`~ftrobot.failure.pose_ftw`
  and :mod:`~ftrobot.failure.position_ftw` (FTW(B) in each task),
  :mod:`~ftrobot.failure.box_search` (the search), :mod:`~ftrobot.failure.region`
  (a region that must be failure tolerant), :mod:`~ftrobot.failure.limits`
  (the study) and :mod:`~ftrobot.failure.limits_urdf` (the URDF with the box).

This layer imports :mod:`ftrobot.workspace` and below; :mod:`ftrobot.studies`
and :mod:`ftrobot.sweep` build on it.
"""
