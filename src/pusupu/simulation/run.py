"""Run one closed-loop scenario: build it, hand it to an engine, assemble the result."""

from __future__ import annotations

import time
import warnings

import numpy as np

from ..description.robot import Robot
from ..errors import DivergenceError, InputError
from ..identification import TSFuzzyModel
from ..identification.exceptions import ExtrapolationWarning, UncoveredInputWarning
from .engines import get_engine, python, resolve_engine
from .plants import make_plant
from .recording import Divergence, EngineOutput
from .result import SimulationResult
from .scenario import Feedback, Scenario, build_scenario
from .settings import SimulationSettings


def simulate(robot: Robot, settings: SimulationSettings | None = None,
             branch6_model: Feedback | TSFuzzyModel | None = None, progress: bool = False, *,
             plant_robot: Robot | None = None, engine: str | None = None,
             plant_settings: object = None) -> SimulationResult:
    """Run one closed-loop scenario of the force/position hybrid control.

    Args:
        robot: The robot.
        settings: Options (defaults: fuzzy-PI, 1 ms, the 7 s reference trajectory, no delay).
        branch6_model: For ``fuzzy-pi``: a fitted T–S model of F6 or any callable pose (5,)
            [m, rad] -> F6 estimate [N]; ``None`` fits the default T–S model on the reference
            trajectory's theoretical forces.
        progress: Show a progress bar on a terminal (the Python engine only).
        plant_robot: The robot the plant is built from, when it differs from the model the
            controllers use (a model error: same geometry, other masses or motor data);
            ``None`` means ``robot``. Theory, feed-forward, T–S and Smith models, preload and
            the servo check always use ``robot``.
        engine: ``"core"`` (the compiled engine) or ``"python"`` (the reference, any plant);
            ``None``: :data:`pusupu.options.DEFAULT_ENGINE` when the compiled engine runs
            what the settings ask (:func:`~pusupu.simulation.engines.core_lacks`), else the
            Python engine.
        plant_settings: Set-up of a plant that takes one (a
            :class:`pusupu.peers.mujoco.MujocoSettings` for ``settings.plant = "mujoco"``;
            ``None``: its defaults at the control period). The Python engine only.

    Returns:
        The recorded result.

    Raises:
        InputError: Unknown engine or bad settings, or the compiled engine asked for what it
            does not run (the MuJoCo plant, say).
        CoreUnavailableError: ``engine="core"`` and the compiled extension cannot be loaded.
        DivergenceError: A closure residual, force, current or NaN crossed its bound; the
            error names the time and the quantity and carries the partial result (``.partial``).

    Warns:
        ExtrapolationWarning: Once, when the measured pose left the T–S model's training range
            during the run (the feedback was clamped), with the number of control periods.
        UncoveredInputWarning: Once, when it fell in grid cells never visited in training.
    """
    name = resolve_engine(engine, settings if isinstance(settings, SimulationSettings) else None)
    if plant_settings is not None and name != "python":
        raise InputError("plant_settings: the compiled engine's plant takes none (they are "
                         "for a plant of the Python engine)")
    run_engine = get_engine(name)  # a missing extension fails before any work
    wall0 = time.perf_counter()
    sc = build_scenario(robot, settings, branch6_model, plant_robot=plant_robot)
    if name == "python":
        out = python.run(sc, progress, make_plant(sc, settings=plant_settings))
    else:
        out = run_engine(sc, progress)
    return finish(sc, out, time.perf_counter() - wall0)


def finish(sc: Scenario, out: EngineOutput, wall: float) -> SimulationResult:
    """The result of an engine's output: assembled, its feedback warnings raised.

    Args:
        sc: The scenario the engine ran.
        out: The engine's output.
        wall: Wall time of the build and the run [s].

    Raises:
        DivergenceError: The run stopped early (the error carries the partial result).
    """
    result = assemble(sc, out, wall)
    _warn_feedback(sc, out)
    if out.divergence is not None:
        msg, quantity = describe(sc, out.divergence)
        if sc.settings.plant != "pinocchio":
            msg = f"{sc.settings.plant} plant: {msg}"
        raise DivergenceError(msg, time=out.divergence.time, quantity=quantity, partial=result)
    return result


def describe(sc: Scenario, div: Divergence) -> tuple[str, str]:
    """The message and quantity name of a divergence (the same for every engine)."""
    t = div.time
    if div.kind == "state":
        why = f" ({div.detail})" if div.detail else ""
        return f"non-finite state at t = {t:.4f} s{why}", "state"
    if div.kind == "force":
        i = div.branch + 1
        return (f"slider force of branch {i} reached {div.value:.4g} N (bound "
                f"{sc.max_force_n:g} N) at t = {t:.4f} s", f"force[{i}]")
    if div.kind == "current":
        i = div.branch + 1
        return (f"current of branch {i} reached {div.value:.4g} A (bound "
                f"{sc.max_current_a:g} A) at t = {t:.4f} s", f"current[{i}]")
    if div.kind == "closure_residual":
        return (f"loop-closure residual reached {div.value:.3g} m (bound "
                f"{sc.max_closure_m:g} m) at t = {t:.4f} s", "closure_residual")
    return f"simulation failed at t = {t:.4f} s: {div.detail}", "exception"


def assemble(sc: Scenario, out: EngineOutput, wall: float) -> SimulationResult:
    """The :class:`SimulationResult` of an engine's output."""
    m = out.t.size
    idx = np.arange(m) * sc.record_every
    error = ""
    if out.divergence is not None:
        error = (out.divergence.detail if out.divergence.kind == "exception"
                 else describe(sc, out.divergence)[0])
    return SimulationResult(
        t=out.t, pose_desired=sc.pose_desired[idx], pose_actual=out.pose,
        slider_ref=sc.slider_ref_all[idx], sliders=out.sliders, forces_actual=out.forces,
        forces_theory=sc.forces_theory[idx], internal_direction=sc.internal_direction[idx],
        command6=out.command6, currents=out.currents, closure_residual=out.closure,
        settings=sc.settings, robot_fingerprint=sc.robot_fingerprint, wall_s=wall,
        completed=out.divergence is None, error=error,
        feedback_clamped_steps=out.clamped_steps, feedback_uncovered_steps=out.uncovered_steps,
        saturated_steps=tuple(int(n) for n in out.saturated_steps),
        first_saturation=tuple(None if np.isinf(t) else float(t) for t in out.first_saturation))


def _warn_feedback(sc: Scenario, out: EngineOutput) -> None:
    """One warning each for the control periods whose T–S input was clamped or uncovered."""
    tables = sc.branch6.tables
    if tables is None:
        return
    steps = out.t.size and int(round(out.t[-1] / sc.dt))
    if out.clamped_steps:
        parts = []
        for k, e in enumerate(out.max_excess):
            if e > tables.tolerance[k]:
                i = int(tables.active[k])
                unit = f" {tables.input_units[i]}" if tables.input_units[i] else ""
                parts.append(f"{tables.input_names[i]!r} by up to {e:.6g}{unit}")
        warnings.warn(f"fuzzy-PI feedback: the measured pose left the T-S model's training "
                      f"range in {out.clamped_steps} of {steps} control periods and was clamped "
                      f"({'; '.join(parts)})", ExtrapolationWarning, stacklevel=4)
    if out.uncovered_steps:
        warnings.warn(f"fuzzy-PI feedback: in {out.uncovered_steps} of {steps} control periods "
                      "the measured pose fired no stored T-S rule (a grid cell never visited "
                      "in training); the nearest rule's local model was extrapolated",
                      UncoveredInputWarning, stacklevel=4)
