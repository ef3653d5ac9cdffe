"""Engines that run a :class:`~pusupu.simulation.Scenario`: the compiled core and the reference."""

from __future__ import annotations

from collections.abc import Callable

from ...compiled import build_info
from ...errors import CoreUnavailableError, InputError
from ...options import DEFAULT_ENGINE, ENGINES, PLANTS
from ..recording import EngineOutput
from ..scenario import Scenario
from . import python

Engine = Callable[[Scenario, bool], EngineOutput]


#: The plants the compiled engine has built in.
CORE_PLANTS = ("pinocchio",)


def resolve_engine(engine: str | None, plant: str) -> str:
    """The engine that runs a plant: ``engine``, or for ``None`` the default one that has it.

    Args:
        engine: ``"core"``, ``"python"`` or ``None`` (:data:`~pusupu.options.DEFAULT_ENGINE`
            for a plant the compiled engine has, else ``"python"``).
        plant: The plant kind (``SimulationSettings.plant``).

    Raises:
        InputError: An unknown engine or plant, or the compiled engine asked for a plant it
            does not have (the message says to use the Python engine).
    """
    if plant not in PLANTS:
        raise InputError(f"plant: expected one of {PLANTS}, got {plant!r}")
    if engine is None:
        return DEFAULT_ENGINE if plant in CORE_PLANTS else "python"
    if engine not in ENGINES:
        raise InputError(f"engine: expected one of {ENGINES}, got {engine!r}")
    if engine == "core" and plant not in CORE_PLANTS:
        raise InputError(f"engine 'core' has no {plant!r} plant (it has {CORE_PLANTS}): the "
                         f"{plant} plant runs in the Python engine (engine='python', "
                         f"--engine python, or leave the engine unset)")
    return engine


def get_engine(name: str) -> Engine:
    """The run function of an engine.

    Raises:
        CoreUnavailableError: ``"core"`` and the compiled extension cannot be loaded.
    """
    if name == "python":
        return python.run
    from . import core  # the compiled engine, loaded on first use (CoreUnavailableError)

    return core.run


def engine_info() -> dict[str, str]:
    """The default engine, whether the compiled core loads and what it was built with."""
    info = {"default": DEFAULT_ENGINE}
    try:
        built = build_info()
    except CoreUnavailableError as exc:
        info["core"] = f"unavailable ({exc})"
        return info
    info["core"] = "available"
    info.update({f"core_{k}": v for k, v in built.items()})
    return info
