"""The compiled engine: the whole closed loop of a :class:`~pusupu.simulation.Scenario` in C++.

:func:`run` turns the scenario into its :class:`~pusupu.simulation.core_scenario.CoreScenario`
(plain frozen arrays and scalars, the typed boundary) and hands that to
``pusupu._core.run_closed_loop`` (src/core/engine.cpp), which runs
:mod:`~pusupu.simulation.engines.python`'s loop operation by operation: the same exact-ZOH
actuator step, force PI, Smith predictor, delay line, T–S evaluation from the
:class:`~pusupu.identification.rule_tables.RuleTables`, the same ``constraintDynamics`` of the
same libpinocchio, the same checks in the same order. ``tests/test_core_engine.py`` holds the
two engines together (docs/core.md gives the tolerances and why).

A feedback model that is not a T–S model (any ``pose -> F6`` callable) is called back into
Python once per control period: correct, but each step then pays a Python call.
"""

from __future__ import annotations

import numpy as np

from ...compiled import load
from ...errors import InputError
from ..core_scenario import core_scenario
from ..recording import Divergence, EngineOutput
from ..scenario import Scenario
from . import core_lacks

_core = load()  # CoreUnavailableError (an ImportError) when the extension is missing


def run_timed(sc: Scenario) -> tuple[EngineOutput, float]:
    """Run the scenario; also return the C++ loop's own wall time [s] (for benchmarks).

    Raises:
        InputError: The scenario asks for what the compiled engine does not run
            (:func:`~pusupu.simulation.engines.core_lacks`).
    """
    lacks = core_lacks(sc.settings)
    if lacks:
        raise InputError(f"engine 'core' does not run {lacks}: run the scenario with the "
                         f"Python engine (pusupu.simulation.engines.python)")
    raw = _core.run_closed_loop(core_scenario(sc))
    div = raw["divergence"]
    out = EngineOutput(
        t=raw["t"], pose=raw["pose"], sliders=raw["sliders"], forces=raw["forces"],
        command6=raw["command6"], currents=raw["currents"], closure=raw["closure"],
        clamped_steps=int(raw["clamped_steps"]), uncovered_steps=int(raw["uncovered_steps"]),
        max_excess=np.asarray(raw["max_excess"]),
        saturated_steps=np.asarray(raw["saturated_steps"]),
        first_saturation=np.asarray(raw["first_saturation"]),
        feedback=np.asarray(raw["feedback"]), model_output=np.asarray(raw["model_output"]),
        divergence=None if div is None else Divergence(*div))
    return out, float(raw["loop_s"])


def run(sc: Scenario, progress: bool = False) -> EngineOutput:
    """Run the scenario in C++.

    Args:
        sc: The scenario.
        progress: Ignored: the compiled loop shows no progress bar (7 s of simulated time take
            about a tenth of a second).

    Returns:
        The recorded signals, and the divergence that stopped the run (if any).
    """
    return run_timed(sc)[0]
