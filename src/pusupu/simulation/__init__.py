"""Closed-loop simulation of the force/position hybrid control (paper Sects. 4-6).

Build, then run: :func:`build_scenario` turns a robot and :class:`SimulationSettings` into a
:class:`Scenario` of plain arrays; an engine (``"core"``, compiled, or ``"python"``, the
reference) runs it; :func:`simulate` does both and returns a :class:`SimulationResult`;
:func:`simulate_many` runs many scenarios on threads.
"""

from ..options import CONTROLLERS, DELAY_INITIAL, ENGINES, READINGS, TRAJECTORIES
from .decomposition import ErrorParts, ParityFit, error_parts, parity_fit
from .many import ScenarioFailure, simulate_many
from .metrics import (
    PAPER_TABLE1,
    Comparison,
    RunMetrics,
    compare,
    force_error,
    internal_force,
    paper_table_fit,
    run_metrics,
)
from .result import SimulationResult
from .run import simulate
from .scenario import Scenario, build_scenario
from .settings import SimulationSettings

__all__ = [
    "CONTROLLERS",
    "DELAY_INITIAL",
    "ENGINES",
    "PAPER_TABLE1",
    "READINGS",
    "TRAJECTORIES",
    "Comparison",
    "ErrorParts",
    "ParityFit",
    "RunMetrics",
    "Scenario",
    "ScenarioFailure",
    "SimulationResult",
    "SimulationSettings",
    "build_scenario",
    "compare",
    "error_parts",
    "force_error",
    "internal_force",
    "paper_table_fit",
    "parity_fit",
    "run_metrics",
    "simulate",
    "simulate_many",
]
