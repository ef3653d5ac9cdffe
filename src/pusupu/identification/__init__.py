"""T-S fuzzy identification of the driving forces (paper Sect. 3)."""

from .baselines import AffineModel
from .branches import BranchForceModels
from .estimation import (
    min_norm_least_squares,
    ridge_least_squares,
    rls_information,
    rls_recursive,
)
from .exceptions import (
    ConstantInputWarning,
    ExtrapolationWarning,
    IdentificationError,
    IdentificationWarning,
    UncoveredInputWarning,
    UnderdeterminedWarning,
)
from .lpv import LPVFuzzyModel
from .membership import triangular_memberships
from .metrics import FitMetrics
from .presets import (
    DEFAULT_PARTITIONS,
    PAPER_ALPHA,
    PAPER_PARTITIONS,
    POSE_INPUT_NAMES,
    POSE_INPUT_UNITS,
)
from .rule_base import RuleBase
from .ts_fuzzy import TSFuzzyModel

__all__ = [
    "DEFAULT_PARTITIONS",
    "PAPER_ALPHA",
    "PAPER_PARTITIONS",
    "POSE_INPUT_NAMES",
    "POSE_INPUT_UNITS",
    "AffineModel",
    "BranchForceModels",
    "ConstantInputWarning",
    "ExtrapolationWarning",
    "FitMetrics",
    "IdentificationError",
    "IdentificationWarning",
    "LPVFuzzyModel",
    "RuleBase",
    "TSFuzzyModel",
    "UncoveredInputWarning",
    "UnderdeterminedWarning",
    "min_norm_least_squares",
    "ridge_least_squares",
    "rls_information",
    "rls_recursive",
    "triangular_memberships",
]
