"""Closed-loop dynamics: Kane's-method model and the Pinocchio constrained reference."""

from .base import (
    INTERNAL_SIGN_REFERENCE,
    InverseDynamicsModel,
    InverseDynamicsResult,
    PlatformWrench,
    min_norm_solution,
)

__all__ = [
    "INTERNAL_SIGN_REFERENCE",
    "InverseDynamicsModel",
    "InverseDynamicsResult",
    "PlatformWrench",
    "min_norm_solution",
]
