"""A feedback model of your own for the fuzzy-PI controller's branch 6.

The fuzzy-PI controller feeds back a model of the driving force F6 at the measured pose (the
paper's T–S fuzzy model). Any callable ``pose (5,) [m, rad] -> F6 [N]`` can take its place:
here the static force from the Kane model (what holds the platform at rest at that pose),
which knows nothing of the motion's inertia. The script compares it with the default T–S
model. Run it with ``python examples/custom_feedback.py [--quick]`` (``--quick``: 0.5 s runs).
"""

import sys

import numpy as np

import pusupu

QUICK = "--quick" in sys.argv

robot = pusupu.load_robot()
kane = pusupu.KaneModel(robot)
rest = np.zeros(5)


def static_f6(pose: np.ndarray) -> float:
    """F6 [N] that holds the platform at rest at ``pose``."""
    return float(kane.inverse_dynamics(pose, rest, rest).forces[0, 5])


print(f"static model at home: F6 = {static_f6(robot.home_pose):.3f} N")
settings = pusupu.SimulationSettings(controller="fuzzy-pi", duration=0.5 if QUICK else None)
for name, model in (("T-S (default)", None), ("static Kane", static_f6)):
    m = pusupu.run_metrics(pusupu.simulate(robot, settings, branch6_model=model))
    print(f"{name}: E6 = {m.E[5]:.3f} N, peak internal force {m.peak_internal_force:.2f} N")
