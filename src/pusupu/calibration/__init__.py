"""Which explanation of the paper's Table 1 survives: hypotheses fitted to its numbers.

``pusupu calibrate SPEC.toml`` (:func:`run_calibration`): each hypothesis of
:data:`HYPOTHESES` (or a combination) is a family of settings fitted to the paper's twelve E
values (:mod:`~pusupu.calibration.objective`) by a deterministic batch search on Dask
(:mod:`~pusupu.calibration.search`), with each parameter's profile for identifiability, and a
positive control for the paper's own rationale. docs/calibration.md has the findings.
"""

from .hypotheses import HYPOTHESES, Hypothesis, Parameter
from .objective import PAPER_E, Distance, distance
from .result import CalibrationResult, ControlRow, FamilyFit, Profile
from .run import CONTROL_CONDITIONS, run_calibration
from .spec import CalibrationSpec, Family, load_calibration_spec, parse_calibration_spec

__all__ = [
    "CONTROL_CONDITIONS",
    "HYPOTHESES",
    "PAPER_E",
    "CalibrationResult",
    "CalibrationSpec",
    "ControlRow",
    "Distance",
    "Family",
    "FamilyFit",
    "Hypothesis",
    "Parameter",
    "Profile",
    "distance",
    "load_calibration_spec",
    "parse_calibration_spec",
    "run_calibration",
]
