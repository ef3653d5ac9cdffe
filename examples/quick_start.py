"""Quick start: inverse dynamics by Kane and by Pinocchio, then one closed-loop run.

The README's Example, as a script. Run it with ``python examples/quick_start.py``; ``--quick``
simulates 0.5 s instead of the trajectory's 7 s (the test suite's setting).
"""

import sys

import numpy as np

import pusupu

QUICK = "--quick" in sys.argv

robot = pusupu.load_robot()
traj = pusupu.reference_trajectory(robot)            # 1400 samples, 7 s
kane = pusupu.KaneModel(robot).inverse_dynamics(traj.pose, traj.vel, traj.acc)
pin_ = pusupu.PinocchioModel(robot).inverse_dynamics(traj.pose, traj.vel, traj.acc)
print("u* at t = 0 [N]:", np.round(kane.forces[0], 2))
print("internal-force direction:", np.round(kane.internal_direction[0], 3))
print("Kane vs Pinocchio:", np.abs(kane.forces - pin_.forces).max(), "N")

settings = pusupu.SimulationSettings(controller="force-pi", duration=0.5 if QUICK else None)
res = pusupu.simulate(robot, settings)
m = pusupu.run_metrics(res)
print("E per branch [N]:", np.round(m.E, 3))
print(f"max slider error {1e3 * m.max_position_error:.2f} mm, real-time factor "
      f"{res.realtime_factor:.0f}")
