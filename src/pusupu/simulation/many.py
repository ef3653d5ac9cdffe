"""Run many closed-loop scenarios in one call, on threads (the compiled loop releases the GIL).

:func:`simulate_many` is N :func:`~pusupu.simulation.simulate` calls: each scenario is built
and run by one worker thread, its result assembled (and its feedback warnings raised) by the
calling thread in input order. The compiled engine's loop (src/core/engine.cpp) runs without
the GIL, so two loops (or one loop and another scenario's Python build) run on two cores at
once. The results are those of the single calls, bit for bit, whatever the thread count or the
order: no state is shared between scenarios (each builds its own plant, noise and tables; the
default T–S model is fitted once, before the threads start, and only read afterwards).
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, fields

from ..description.robot import Robot
from ..errors import InputError
from ..force_models import default_branch6_model
from ..identification import TSFuzzyModel
from .engines import get_engine, python, resolve_engine
from .plants import make_plant
from .recording import EngineOutput
from .result import SimulationResult
from .run import finish
from .scenario import Feedback, Scenario, build_scenario
from .settings import SimulationSettings, as_settings


@dataclass(frozen=True)
class ScenarioFailure:
    """A scenario of :func:`simulate_many` that raised instead of returning a result.

    Attributes:
        index: Its position in the settings passed.
        settings: Its settings (the object passed, whatever its type).
        error: What it raised: a :class:`~pusupu.errors.DivergenceError` (with ``.partial``,
            the result up to the divergence), an ``InputError``, a ``SettingError``, ...
    """

    index: int
    settings: object
    error: Exception

    @property
    def message(self) -> str:
        """``scenario <index> (<settings that differ from the defaults>): <Type>: <error>``."""
        return (f"scenario {self.index} ({describe_settings(self.settings)}): "
                f"{type(self.error).__name__}: {self.error}")


def describe_settings(settings: object) -> str:
    """The fields of ``settings`` that differ from the defaults, as ``name=value`` pairs."""
    if not isinstance(settings, SimulationSettings):
        return f"not a SimulationSettings: {type(settings).__name__}"
    default = SimulationSettings()
    parts = [f"{f.name}={getattr(settings, f.name)!r}" for f in fields(settings)
             if getattr(settings, f.name) != getattr(default, f.name)]
    return ", ".join(parts) or "the defaults"


def _run_one(robot: Robot, settings: object, branch6_model: Feedback | TSFuzzyModel | None,
             plant_robot: Robot | None, engine: str | None
             ) -> tuple[Scenario, EngineOutput, float]:
    """Build and run one scenario (a worker thread's job); its wall time [s]."""
    name = resolve_engine(engine, settings if isinstance(settings, SimulationSettings) else None)
    run_engine = get_engine(name)
    wall0 = time.perf_counter()
    sc = build_scenario(robot, settings, branch6_model,  # type: ignore[arg-type]
                        plant_robot=plant_robot)
    out = (python.run(sc, False, make_plant(sc)) if name == "python"
           else run_engine(sc, False))
    return sc, out, time.perf_counter() - wall0


def simulate_many(robot: Robot, settings: Sequence[SimulationSettings | None],
                  branch6_model: Feedback | TSFuzzyModel | None = None, *,
                  plant_robot: Robot | None = None, engine: str | None = None,
                  threads: int | None = None
                  ) -> tuple[SimulationResult | ScenarioFailure, ...]:
    """Run one closed-loop scenario per settings, ``threads`` at a time.

    Each scenario is exactly ``simulate(robot, s, branch6_model, plant_robot=plant_robot,
    engine=engine)``: the same numbers, bit for bit, for any ``threads`` and any order of
    ``settings`` (only the wall times differ). The compiled engine's loop runs without the
    GIL, so threads run loops in parallel. A scenario whose feedback model is a Python callable
    (not a :class:`~pusupu.identification.TSFuzzyModel`) holds the GIL through its loop (it calls
    back into Python each step), as the Python engine does: correct, but not in parallel.

    Args:
        robot: The robot the controllers, theory and models use.
        settings: One :class:`~pusupu.simulation.SimulationSettings` (or ``None``: the defaults)
            per scenario.
        branch6_model: For the ``fuzzy-pi`` scenarios, as in :func:`simulate` (``None``: the
            default T–S model, fitted once here).
        plant_robot: The plant's robot when it differs from ``robot`` (all scenarios).
        engine: ``"core"``, ``"python"`` or ``None`` (per scenario, as in :func:`simulate`).
        threads: Worker threads (default: the CPU count, at most the number of scenarios).

    Returns:
        One entry per settings, in their order: the :class:`SimulationResult` of a completed
        run, or a :class:`ScenarioFailure` naming the scenario (index, settings) and holding
        what it raised (a :class:`~pusupu.errors.DivergenceError` keeps its partial result).
        A failing scenario never stops the others.

    Raises:
        InputError: ``threads`` is not a positive integer.
        CoreUnavailableError: A scenario asks for the compiled engine and it cannot be loaded
            (before any scenario runs).

    Warns:
        ExtrapolationWarning, UncoveredInputWarning: As :func:`simulate`, per scenario, in
            input order (raised by the calling thread).
    """
    items = list(settings)
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int)
                                or threads < 1):
        raise InputError(f"threads: expected an integer >= 1, got {threads!r}")
    if not items:
        return ()
    n_threads = min(len(items), threads if threads is not None else (os.cpu_count() or 1))
    engines = set()
    for s in items:
        try:
            engines.add(resolve_engine(engine, s if isinstance(s, SimulationSettings) else None))
        except InputError:
            continue  # that scenario's own failure, reported in its place
    for name in sorted(engines):
        get_engine(name)  # a missing extension fails before any work
    if branch6_model is None and any(_is_fuzzy(s) for s in items):
        default_branch6_model(robot)  # fitted (and cached) once, before the threads read it

    entries: list[SimulationResult | ScenarioFailure] = []
    with ThreadPoolExecutor(max_workers=n_threads, thread_name_prefix="pusupu-sim") as pool:
        futures: list[Future] = [pool.submit(_run_one, robot, s, branch6_model, plant_robot,
                                             engine) for s in items]
        try:
            for i, (s, fut) in enumerate(zip(items, futures, strict=True)):
                try:
                    sc, out, wall = fut.result()
                    entries.append(finish(sc, out, wall))
                except Exception as exc:  # noqa: BLE001 - one scenario's failure is its entry
                    entries.append(ScenarioFailure(index=i, settings=s, error=exc))
        except BaseException:  # KeyboardInterrupt: drop what has not started
            for f in futures:
                f.cancel()
            raise
    return tuple(entries)


def _is_fuzzy(s: object) -> bool:
    try:
        return as_settings(s).controller == "fuzzy-pi"
    except Exception:  # noqa: BLE001 - a bad settings object fails in its own scenario
        return False

