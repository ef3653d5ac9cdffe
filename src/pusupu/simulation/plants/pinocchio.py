r"""The reference plant: Pinocchio's constrained dynamics of the URDF tree with six closures.

One step is :meth:`pusupu.dynamics.PinocchioModel.advance` (``constraintDynamics``, then
semi-implicit Euler) under the joint forces :math:`\tau_s = f_0 - G v` on the sliders, with
:math:`dt\,G` already in the slider armature (the scenario's
:class:`~pusupu.simulation.scenario.PlantSpec`): the linearly implicit step of
``docs/actuators.md``. Slider friction, when present, is applied the same way: its force
:math:`F_f(v)` at the start velocity and its slope as :math:`dt\,s(v)` on the armature of that
step (:mod:`pusupu.dynamics.friction`). This class is the one place the armature is written
during a run; :meth:`close` restores the scenario's.
"""

from __future__ import annotations

import numpy as np

from ...description.kinematics import middle_pose
from ..scenario import PlantSpec


class PinocchioPlant:
    """The scenario's Pinocchio closed-loop model as a :class:`~pusupu.simulation.plants.Plant`.

    Args:
        spec: The scenario's plant (model, initial state, indices, friction, armature).
        damping: The servos' implicit slider damping G of shape (6,) [N s/m].
        dt: Control period [s].

    Attributes:
        spec: The plant description.
        q: Tree positions (nq,) (Pinocchio order) of the current state.
        v: Tree velocities (nv,).
    """

    name = "pinocchio"

    def __init__(self, spec: PlantSpec, damping: np.ndarray, dt: float):
        self.spec = spec
        self._pm = spec.model
        self._dt = dt
        self._damping = damping
        self._sq, self._sv, self._mq = spec.slider_q, spec.slider_v, spec.middle_q
        self._tau = np.zeros(self._pm.model.nv)
        self._friction = spec.friction
        assert spec.armature is not None
        # The armature of a step: rotor + dt G (the plant's own) [+ dt s(v) with friction].
        self._armature = spec.armature.copy()
        self._base = spec.armature[self._sv].copy()
        self._written = False
        self._loaded = False
        self.reset()

    def reset(self) -> None:
        """Back to rest at the scenario's initial state; one solve initialises the gaps."""
        self.q, self.v = self.spec.q0.copy(), self.spec.v0.copy()
        # The constraint datas hold the gap of the last solve; one solve at rest sets them.
        self._pm.forward_dynamics(self.q, self.v, np.zeros(6))

    def sliders(self) -> np.ndarray:
        """Slider positions (6,) [m]."""
        return self.q[self._sq]

    def slider_velocities(self) -> np.ndarray:
        """Slider velocities (6,) [m/s]."""
        return self.v[self._sv]

    def pose(self) -> np.ndarray:
        """Platform pose (5,) [m, rad] from the middle branch's joints."""
        return middle_pose(self.q[self._mq])

    def step(self, f0: np.ndarray, damping: np.ndarray | None = None,
             wrench: np.ndarray | None = None) -> None:
        """One semi-implicit Euler step under ``f0 - G v`` (G implicit through the armature).

        Args:
            f0: Slider forces at zero new velocity (6,) [N].
            damping: This step's G (6,) [N s/m] when a drive saturated, else ``None`` (the
                G the plant was built with).
            wrench: Platform wrench (6,) [N, N m] at O_B in frame A, or ``None``.
        """
        sv, tau = self._sv, self._tau
        if wrench is not None:  # J_P^T w at the step's start positions
            tau[:] = self._pm.platform_wrench_torques(self.q, wrench)
        elif self._loaded:
            tau[:] = 0.0
        self._loaded = wrench is not None
        vs = self.v[sv]
        base = self._base
        slider = f0 - (self._damping if damping is None else damping) * vs
        if wrench is None:
            tau[sv] = slider
        else:  # the sliders' share of J_P^T w plus their forces
            tau[sv] += slider
        if damping is not None:  # the rotor's armature + this step's dt G
            base = self.spec.rotor_inertia + self._dt * damping
        if self._friction is not None:  # linearly implicit: F_f(v) now, dt s(v) as armature
            force, slope = self._friction.force_and_slope(vs)
            tau[sv] += force
            self._armature[sv] = base + self._dt * slope
            self._write_armature()
        elif damping is not None or self._written:
            self._armature[sv] = base
            self._write_armature()
        self.q, self.v = self._pm.advance(self.q, self.v, tau, self._dt)

    def _write_armature(self) -> None:
        self._pm.model.armature = self._armature
        self._written = True

    def closure_gap(self) -> float:
        """Largest tip-to-hinge distance of the last constraint solve [m]."""
        return self._pm.closure_gap()

    def finite(self) -> bool:
        """Whether every tree position is finite."""
        return bool(np.isfinite(self.q).all())

    def close(self) -> None:
        """Leave the scenario's model with the armature it was built with."""
        if self._written:
            self._pm.model.armature = self.spec.armature
            self._written = False
