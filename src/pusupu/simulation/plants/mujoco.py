r"""MuJoCo as the plant of the project's closed loop (needs the ``mujoco`` extra).

The scenario's mechanism compiled by MuJoCo (:class:`pusupu.peers.mujoco.MujocoPlant`: the same
URDF tree, the six loops closed by soft site-to-site ``connect`` equalities) with the slider
armature of the scenario's Pinocchio plant (reflected rotor inertia plus the servos' implicit
:math:`dt\,G`), :math:`f_0 - G v` in ``qfrc_applied`` and one ``mj_step`` per control period.
Slider friction is treated as on the Pinocchio plant: :math:`F_f(v)` at the start velocity and
:math:`dt\,s(v)` on the slider armature of that step. Every other block of the loop (servos,
sensor, force law, Smith predictor, delay, readings) is the one loop's
(:mod:`pusupu.simulation.engines.python`), so every controller option runs on MuJoCo too.
"""

from __future__ import annotations

import numpy as np

from ...errors import InputError
from ..scenario import PlantSpec


class MujocoLoopPlant:
    """The scenario's mechanism in MuJoCo as a :class:`~pusupu.simulation.plants.Plant`.

    Args:
        spec: The scenario's plant: its robot, initial state, slider armature and friction.
        damping: The servos' implicit slider damping G of shape (6,) [N s/m].
        dt: Control period [s]; MuJoCo's timestep must equal it.
        settings: MuJoCo set-up (a :class:`pusupu.peers.mujoco.MujocoSettings`; default: the
            stiff closures at ``dt``).

    Attributes:
        mujoco: The :class:`pusupu.peers.mujoco.MujocoPlant` stepped.

    Raises:
        InputError: ``settings.timestep`` differs from ``dt``.
        MissingDependencyError: MuJoCo is not installed.
    """

    name = "mujoco"

    def __init__(self, spec: PlantSpec, damping: np.ndarray, dt: float, settings=None):
        from ...peers.mujoco import MujocoPlant, MujocoSettings  # the optional dependency

        mj = settings if settings is not None else MujocoSettings(timestep=dt)
        if mj.timestep != dt:
            raise InputError(f"MujocoSettings.timestep ({mj.timestep} s) must equal the control "
                             f"period dt ({dt} s)")
        pm = spec.model
        self.mujoco = MujocoPlant(pm.robot, mj)
        if spec.tool_mass > 0.0:
            self.mujoco.add_platform_point_mass(spec.tool_mass)
        self._base = pm.slider_armature  # rotor + the servos' dt G
        self._rotor = spec.rotor_inertia
        self._written = False
        self.mujoco.set_slider_armature(self._base)
        self._q0 = spec.q0[pm.tree_q_indices]
        self._v0 = spec.v0[pm.tree_v_indices]
        self._damping = damping
        self._dt = dt
        self._friction = spec.friction
        self._dof = self.mujoco.slider_dof
        self.reset()

    def reset(self) -> None:
        """Back to rest at the scenario's initial state (positions and rates), forces cleared."""
        self.mujoco.set_state(self._q0, self._v0)
        self.mujoco.apply_slider_forces(np.zeros(6))
        self.mujoco.forward()

    def sliders(self) -> np.ndarray:
        """Slider positions (6,) [m]."""
        return self.mujoco.sliders()

    def slider_velocities(self) -> np.ndarray:
        """Slider velocities (6,) [m/s]."""
        return self.mujoco.slider_velocities()

    def pose(self) -> np.ndarray:
        """Platform pose (5,) [m, rad] from the middle branch's joints."""
        return self.mujoco.pose()

    def step(self, f0: np.ndarray, damping: np.ndarray | None = None,
             wrench: np.ndarray | None = None) -> None:
        """One ``mj_step`` under ``f0 - G v`` (G implicit through the armature).

        Args:
            f0: Slider forces at zero new velocity (6,) [N].
            damping: This step's G (6,) [N s/m] when a drive saturated, else ``None``.
            wrench: Platform wrench (6,) [N, N m] at O_B in frame A, or ``None``.
        """
        vs = self.mujoco.slider_velocities()
        base = self._base
        if damping is None:
            u = f0 - self._damping * vs
        else:
            u = f0 - damping * vs
            base = self._rotor + self._dt * damping
        if self._friction is not None:  # linearly implicit: F_f(v) now, dt s(v) as armature
            force, slope = self._friction.force_and_slope(vs)
            u += force
            self.mujoco.set_slider_armature(base + self._dt * slope)
        elif damping is not None or self._written:
            self.mujoco.set_slider_armature(base)
            self._written = damping is not None
        self.mujoco.apply_slider_forces(u)
        if wrench is not None:
            self.mujoco.apply_platform_wrench(wrench)
        self.mujoco.step()

    def closure_gap(self) -> float:
        """Largest tip-to-hinge distance at the positions the last step started from [m]."""
        return self.mujoco.closure_gap()

    def finite(self) -> bool:
        """False once MuJoCo flagged a bad acceleration, position or velocity."""
        return not self.mujoco.unstable()

    def close(self) -> None:
        """Nothing shared to restore (the MuJoCo model is this plant's own)."""
