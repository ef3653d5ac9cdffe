"""pusupu: dynamics and force/position control of the 6PUS-UPU redundantly actuated robot."""

from .params import RobotParams, load_params

__version__ = "0.1.0"

__all__ = ["RobotParams", "__version__", "load_params"]
