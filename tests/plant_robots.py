"""Plant robots the tests share: a robot the controllers do not know.

``weak_misfit``: drives that stop at ``peak_current`` [A] and rail 1 moved out by ``mm`` [mm],
so that position-servoed sliders fight and the drives saturate (``pusupu bench`` builds the
same plant for its saturation ratio).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pusupu.description.robot import Robot


def weak_misfit(robot: Robot, peak_current: float = 1.0, mm: float = 1.0) -> Robot:
    """``robot`` with drives stopping at ``peak_current`` [A] and rail 1 moved out by ``mm``."""
    p = robot.params
    weak = Robot.from_params(dataclasses.replace(
        p, motor=dataclasses.replace(p.motor, peak_current=peak_current)))
    rail = weak.rail_xy.copy()
    rail[0] *= 1.0 + 1e-3 * mm / np.linalg.norm(rail[0])
    return dataclasses.replace(weak, rail_xy=rail)
