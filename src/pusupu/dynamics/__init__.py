"""Closed-loop dynamics: Kane's-method model and the Pinocchio constrained reference."""

from .base import (
    INTERNAL_SIGN_REFERENCE,
    InverseDynamicsModel,
    InverseDynamicsResult,
    PlatformWrench,
    min_norm_solution,
)
from .kane import KaneModel
from .pinocchio_model import ConstraintSettings, PinocchioModel

__all__ = [
    "INTERNAL_SIGN_REFERENCE",
    "ConstraintSettings",
    "InverseDynamicsModel",
    "InverseDynamicsResult",
    "KaneModel",
    "PinocchioModel",
    "PlatformWrench",
    "min_norm_solution",
]
