"""The workspace of one arm: R_max and the Monte Carlo volumes (Section III).

Modules, in pipeline order:

* :mod:`~ftrobot.workspace.sampling`: positions in a ball and quaternions by
  Eq. (10), in counter-based blocks;
* :mod:`~ftrobot.workspace.reach`: R_max (Section III-D) and the reach of the
  wrist points;
* :mod:`~ftrobot.workspace.classify`: the compiled per-sample kernel (which
  samples are reachable, K where they are reached);
* :mod:`~ftrobot.workspace.options`: :class:`VolumeOptions` and the kernel's
  fixed settings;
* :mod:`~ftrobot.workspace.results`: the per-sample results of a run;
* :mod:`~ftrobot.workspace.estimate`: the estimates of Eq. (11)-(13) with
  their binomial errors, under every reading of the counts;
* :mod:`~ftrobot.workspace.volumes`: the driver, which runs the kernel on
  the samples chunk by chunk;
* :mod:`~ftrobot.workspace.run_store`: the resumable on-disk store of a run;
* :mod:`~ftrobot.workspace.analysis`: :func:`analyze`, which ties them together;
* :mod:`~ftrobot.workspace.convergence`: the estimates against the sample count (Fig. 2);
* :mod:`~ftrobot.workspace.self_motion_volumes`: the self-motion loop of every
  6-D-reached sample, V_FT_best and V_FT_loop;

Post-failure workspaces, which build on these, are the room above,
:mod:`ftrobot.failure`.

This layer imports :mod:`ftrobot.kinematics`, :mod:`ftrobot.arm` and below.

The public names are in the flat API, :mod:`ftrobot`; import the modules
themselves for the rest.
"""
