"""Engines that run a :class:`~pusupu.simulation.Scenario`: the compiled core and the reference."""

from __future__ import annotations

from collections.abc import Callable

from ...compiled import build_info
from ...errors import CoreUnavailableError, InputError
from ...options import DEFAULT_ENGINE, ENGINES
from ..recording import EngineOutput
from ..scenario import Scenario
from ..settings import SimulationSettings
from . import python

Engine = Callable[[Scenario, bool], EngineOutput]


#: The plants the compiled engine has built in.
CORE_PLANTS = ("pinocchio", "minimal")


def core_lacks(settings: SimulationSettings) -> str:
    """What of ``settings`` the compiled engine does not run, in words ("" if it runs all)."""
    if settings.plant not in CORE_PLANTS:
        return f"the {settings.plant!r} plant"
    return ""


def resolve_engine(engine: str | None, settings: SimulationSettings | None = None) -> str:
    """The engine that runs ``settings``: ``engine``, or for ``None`` the default that can.

    Args:
        engine: ``"core"``, ``"python"`` or ``None`` (:data:`~pusupu.options.DEFAULT_ENGINE`
            when the compiled engine runs everything the settings ask, else ``"python"``).
        settings: The run's settings (``None``: the defaults).

    Raises:
        InputError: An unknown engine, or the compiled engine asked for something it does not
            run (the message names it and says to use the Python engine).
    """
    lacks = core_lacks(settings if settings is not None else SimulationSettings())
    if engine is None:
        return "python" if lacks else DEFAULT_ENGINE
    if engine not in ENGINES:
        raise InputError(f"engine: expected one of {ENGINES}, got {engine!r}")
    if engine == "core" and lacks:
        raise InputError(f"engine 'core' does not run {lacks}: use the Python engine "
                         f"(engine='python', --engine python, or leave the engine unset)")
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
