"""Plants of the closed loop: the :class:`Plant` protocol and its implementations.

:func:`make_plant` builds the plant a scenario's settings name (``SimulationSettings.plant``):
``"pinocchio"`` (the reference, Pinocchio's constrained dynamics), ``"minimal"`` (the pose and
its rates, Kane's terms, no constraint solver) or ``"mujoco"`` (MuJoCo's soft closures, the
``mujoco`` extra). The compiled engine has the Pinocchio and the minimal plant built in.
"""

from __future__ import annotations

from ...errors import InputError
from ...options import PLANTS
from ..scenario import Scenario
from .minimal import MinimalPlant
from .mujoco import MujocoLoopPlant
from .pinocchio import PinocchioPlant
from .protocol import Plant


def make_plant(sc: Scenario, kind: str | None = None, settings=None) -> Plant:
    """The plant of a scenario, at rest at its initial state.

    Args:
        sc: The scenario.
        kind: ``"pinocchio"``, ``"minimal"`` or ``"mujoco"``; ``None``: ``sc.settings.plant``.
        settings: Plant-specific set-up (``MujocoSettings`` for ``"mujoco"``; ``None``: the
            defaults at the scenario's dt; the other plants take none).

    Raises:
        InputError: Unknown plant kind, or settings given to a plant that takes none.
    """
    kind = sc.settings.plant if kind is None else kind
    damping = sc.actuators.velocity_gain
    if sc.transmission is not None:  # the sliders see the drives through the springs
        damping = sc.transmission.slider_gain(damping)
    if kind == "pinocchio":
        if settings is not None:
            raise InputError("plant 'pinocchio' takes no plant settings (its solver settings "
                             "are the PinocchioModel's)")
        return PinocchioPlant(sc.plant, damping, sc.dt)
    if kind == "minimal":
        if settings is not None:
            raise InputError("plant 'minimal' takes no plant settings")
        return MinimalPlant(sc.plant, damping, sc.dt,
                            integrator=sc.settings.plant_integrator)
    if kind == "mujoco":
        return MujocoLoopPlant(sc.plant, damping, sc.dt, settings)
    raise InputError(f"plant: expected one of {PLANTS}, got {kind!r}")


__all__ = ["MinimalPlant", "MujocoLoopPlant", "PinocchioPlant", "Plant", "make_plant"]
