"""Discrete-time controllers: PI, position servo, force loop, Smith predictor."""

from .base import Controller
from .delay import DelayLine
from .force import ForceController, ForceGains, OffsetController
from .lti import DiscreteStateSpace
from .pid import PIController, PIGains, PISettings
from .servo import ImplicitCurrent, PositionServo, ServoBank
from .smith_model import branch6_linear_model
from .smith_predictor import (
    LoopResponse,
    RobustnessRow,
    SmithPredictor,
    StepMetrics,
    smith_robustness,
)

__all__ = [
    "Controller",
    "DelayLine",
    "DiscreteStateSpace",
    "ForceController",
    "ForceGains",
    "ImplicitCurrent",
    "LoopResponse",
    "OffsetController",
    "PIController",
    "PIGains",
    "PISettings",
    "PositionServo",
    "RobustnessRow",
    "ServoBank",
    "SmithPredictor",
    "StepMetrics",
    "branch6_linear_model",
    "smith_robustness",
]
