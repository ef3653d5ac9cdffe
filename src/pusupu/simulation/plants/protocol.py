"""What the closed loop needs from a simulated mechanism: the :class:`Plant` protocol."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Plant(Protocol):
    r"""A simulated 6PUS-UPU mechanism, stepped one control period at a time.

    The closed loop (:mod:`pusupu.simulation.engines.python`) reads the sliders and the
    platform pose, computes the step-mean slider forces of the servos and actuators as
    :math:`F = f_0 - G v^+` (affine in the new slider velocity :math:`v^+`, ``docs/actuators.md``)
    and hands :math:`f_0` to :meth:`step`. A plant is built knowing :math:`G` (the servos'
    implicit damping, ``BankMatrices.velocity_gain`` [N s/m]) and the period dt, and treats
    :math:`G` implicitly: its step solves for :math:`v^+` with the damping inside. The plant
    also owns its own physics beyond the rigid mechanism (slider friction, the reflected rotor
    inertia as slider armature). A plant is stateful; :meth:`reset` puts it back at rest at
    the scenario's initial state.

    Implementations: :class:`~pusupu.simulation.plants.PinocchioPlant` (Pinocchio's
    constrained dynamics, the reference) and :class:`~pusupu.simulation.plants.MujocoLoopPlant`
    (MuJoCo's soft closures, needs the ``mujoco`` extra).

    Attributes:
        name: The plant's kind (``"pinocchio"``, ``"mujoco"``), quoted in errors and results.
    """

    name: str

    def reset(self) -> None:
        """Back to rest at the initial state (and any solver state re-initialised)."""

    def sliders(self) -> np.ndarray:
        """Slider positions of shape (6,) [m] (a new array)."""

    def slider_velocities(self) -> np.ndarray:
        """Slider velocities of shape (6,) [m/s] (a new array)."""

    def pose(self) -> np.ndarray:
        """The measured platform pose (x, y, z [m], alpha, beta [rad]) of shape (5,).

        Read from the middle branch's joint encoders with the nominal formulas (what the
        controller sees), not from the plant's own geometry.
        """

    def step(self, f0: np.ndarray, damping: np.ndarray | None = None,
             wrench: np.ndarray | None = None) -> None:
        r"""Advance one control period under slider forces :math:`f_0 - G v^+` [N], f0 (6,).

        ``damping`` is this step's G (6,) [N s/m] when it differs from the one the plant was
        built with (a drive saturated this step), ``None`` otherwise. ``wrench`` is an
        external wrench on the platform held over the step (6,): force at O_B [N], moment
        about O_B [N m], frame A; ``None`` for none.
        """

    def closure_gap(self) -> float:
        """Largest tip-to-hinge distance of the six loops at the last solved state [m]."""

    def finite(self) -> bool:
        """Whether the state is finite (and the plant's own solver reported no failure)."""

    def close(self) -> None:
        """Undo what the plant changed in shared objects (called once after a run)."""
