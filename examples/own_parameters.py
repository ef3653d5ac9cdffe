"""Your own robot parameters: a TOML copy of the shipped file with one value changed.

``my_robot.toml`` is ``src/pusupu/data/robot.toml`` with a 10 kg heavier moving platform (a
tool). The script loads both robots, compares their masses and the slider forces that hold
the platform at home, then runs the force-feedback PI twice: on the heavy robot with models
that know the tool, and with the shipped models driving the heavy plant (a model error). Run
it with ``python examples/own_parameters.py [--quick]`` (``--quick``: 0.5 s runs).
"""

import sys
from pathlib import Path

import numpy as np

import pusupu

QUICK = "--quick" in sys.argv
HERE = Path(__file__).resolve().parent

shipped = pusupu.load_robot()
mine = pusupu.load_robot(HERE / "my_robot.toml")
print(f"moving mass: shipped {shipped.total_mass:.2f} kg, mine {mine.total_mass:.2f} kg")

rest = np.zeros(5)  # at rest: zero rate and acceleration [m/s, rad/s; m/s^2, rad/s^2]
for name, robot in (("shipped", shipped), ("mine", mine)):
    static = pusupu.KaneModel(robot).inverse_dynamics(robot.home_pose, rest, rest)
    print(f"u* holding home, {name} [N]:", np.round(static.forces[0], 2))

settings = pusupu.SimulationSettings(controller="force-pi", duration=0.5 if QUICK else None)
known = pusupu.run_metrics(pusupu.simulate(mine, settings))
# E is measured against the model's theoretical forces: with the shipped models, branch 6
# holds the shipped force and the position branches make up for the tool.
unknown = pusupu.run_metrics(pusupu.simulate(shipped, settings, plant_robot=mine))
print("E per branch, models know the tool [N]:", np.round(known.E, 3))
print("E per branch, models do not [N]:", np.round(unknown.E, 3))
