"""pusupu: dynamics and force/position control of the 6PUS-UPU redundantly actuated robot."""

from .params import RobotParams, load_params
from .robot import Robot, load_robot
from .trajectory import Trajectory, reference_trajectory, validation_trajectory

__version__ = "0.1.0"

__all__ = [
    "Robot",
    "RobotParams",
    "Trajectory",
    "__version__",
    "load_params",
    "load_robot",
    "reference_trajectory",
    "validation_trajectory",
]
