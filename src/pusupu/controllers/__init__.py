"""Discrete-time controllers: PI, position servo, force loop, Smith predictor."""

from .base import Controller
from .delay import DelayLine
from .lti import DiscreteStateSpace
from .pid import PIController, PIGains, PISettings
from .servo import ImplicitCurrent, PositionServo, ServoBank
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
    "ImplicitCurrent",
    "LoopResponse",
    "PIController",
    "PIGains",
    "PISettings",
    "PositionServo",
    "RobustnessRow",
    "ServoBank",
    "SmithPredictor",
    "StepMetrics",
    "smith_robustness",
]
