"""The robot description: parameters, assembly errors, geometry and kinematics, URDF, paths.

What the mechanism is and where it should go, before any dynamics: :mod:`.params` (paper
Tables 2-4 from TOML), :mod:`.assembly` (the per-leg deviations of a built robot),
:mod:`.robot` (the derived geometry and the :class:`~.robot.Robot`), :mod:`.kinematics`
(inverse and forward kinematics, J_H), :mod:`.urdf` (the URDF tree and its closures),
:mod:`.trajectory` and :mod:`.trajectory_file` (the desired paths). The package root
re-exports the public names (``pusupu.load_robot`` etc.); import the modules for the rest.
"""
