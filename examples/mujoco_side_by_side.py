"""The same closed loop on the project's Pinocchio plant and on a MuJoCo plant, side by side.

Both runs are the one closed loop with the same controllers, trajectory and T–S model; only
the plant differs (``SimulationSettings(plant=...)``): the project's own (Pinocchio,
Baumgarte-held closures) and MuJoCo's (equality constraints, stiff soft closures). Needs the
``mujoco`` extra (``pip install -e '.[mujoco]'``). Run it with
``python examples/mujoco_side_by_side.py [--quick]`` (``--quick``: 0.3 s runs).
"""

import dataclasses
import sys

import numpy as np

import pusupu

QUICK = "--quick" in sys.argv

robot = pusupu.load_robot()
settings = pusupu.SimulationSettings(controller="force-pi", duration=0.3 if QUICK else 1.0)
ours = pusupu.simulate(robot, settings)
theirs = pusupu.simulate(robot, dataclasses.replace(settings, plant="mujoco"))
print("E per branch, Pinocchio plant [N]:", np.round(pusupu.run_metrics(ours).E, 4))
print("E per branch, MuJoCo plant [N]:   ", np.round(pusupu.run_metrics(theirs).E, 4))
print(f"largest slider difference: {np.abs(ours.sliders - theirs.sliders).max():.2e} m")
print(f"largest force difference: {np.abs(ours.forces_actual - theirs.forces_actual).max():.2e} N")
