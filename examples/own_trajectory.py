"""Your own trajectory: a TOML (or CSV) file of waypoints, checked and then followed.

``my_trajectory.toml`` lifts the platform by 20 mm while it moves 20 mm in x and tilts by
0.02 rad, and brings it back. :func:`pusupu.load_trajectory` checks the file against the robot
(workspace, rail stroke, slider speed) and names what is wrong; the simulation then takes the
file's path as its ``trajectory``. Run it with ``python examples/own_trajectory.py [--quick]``
(``--quick``: the first 0.5 s only).
"""

import sys
from pathlib import Path

import numpy as np

import pusupu

QUICK = "--quick" in sys.argv
PATH = Path(__file__).resolve().parent / "my_trajectory.toml"

robot = pusupu.load_robot()
traj = pusupu.load_trajectory(PATH, robot)
print(f"'{traj.name}': {traj.kind}, {len(traj.t)} points over {traj.t[-1]:.2f} s")
print("highest platform z [m]:", round(float(traj.poses[:, 2].max()), 4))

settings = pusupu.SimulationSettings(trajectory=str(PATH), duration=0.5 if QUICK else None)
res = pusupu.simulate(robot, settings)                 # fuzzy-PI, the default controller
m = pusupu.run_metrics(res)
print(f"simulated {res.t[-1]:.2f} s; E per branch [N]:", np.round(m.E, 3))
print(f"max slider error {1e3 * m.max_position_error:.3f} mm")
