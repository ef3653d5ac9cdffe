r"""The six branches' servos and actuators as one linearly implicit step (the hot path).

Branches 1-5: position P -> speed PI -> current PI -> inverter -> winding
(:class:`~pusupu.controllers.ServoBank`); branch 6: current PI -> inverter -> winding driven by a
force command (:class:`~pusupu.actuators.PMSMActuator`). This class computes exactly what those
two objects compute for one step (``tests/test_actuation.py`` checks equality to round-off) but
on preallocated arrays and without per-call validation, because it runs every control period.

Step contract (``docs/actuators.md``): :meth:`prepare` returns the step-mean slider forces affine
in the new slider velocities, :math:`F = f_0 - G v^+`, and the armature :math:`dt\,G` to add to
the slider joints; after the mechanics solved for :math:`v^+`, :meth:`commit` advances the
states and returns the electromagnetic forces and currents.
"""

from __future__ import annotations

import numpy as np

from .actuators import zoh_block
from .params import ControllerParams, MotorParams


class ActuatorBank:
    """Five position servos and one force-commanded actuator, fused.

    Args:
        motor: Motor, inverter and screw parameters (paper Table 2).
        gains: Servo gains (paper Table 4).
        dt: Step [s].
    """

    def __init__(self, motor: MotorParams, gains: ControllerParams, dt: float):
        blk = zoh_block(motor, gains, dt)
        self.dt = float(dt)
        self._r = motor.screw_ratio
        self._fpa = motor.force_per_amp
        self._kp, self._kv, self._tv = gains.position_kp, gains.speed_kv, gains.speed_tv
        self._phi_t, self._gamma_t = blk.phi.T.copy(), blk.gamma.T.copy()
        self._psi2, self._lam2 = blk.psi[2].copy(), blk.lam[2].copy()
        h = self.dt
        g = self._kv * (1.0 + h / self._tv)
        # Current per new slider velocity of the position branches [A s/m] (speed loop and the
        # position loop acting on s + dt v_new), zero for the force branch.
        self._b = np.zeros(6)
        self._b[:5] = g * self._r * (1.0 + h * self._kp)
        self._g = g
        per_iref = self._fpa * self._lam2[0]
        per_w = self._fpa * self._lam2[1]
        self._per_iref = per_iref
        # |dF/dv_new| = per_iref * b - per_w * r (back-EMF included) [N s/m].
        self.velocity_gain = per_iref * self._b - per_w * self._r
        self.armature = h * self.velocity_gain
        self._x = np.zeros((6, 3))
        self._xw = np.zeros(5)
        self._i0 = np.zeros(6)
        self._e0 = np.zeros(5)
        self._f0 = np.zeros(6)

    def preload(self, forces: np.ndarray, motor: MotorParams, gains: ControllerParams) -> None:
        """Start at rest holding electromagnetic ``forces`` (6,) [N] (steady state)."""
        i = np.asarray(forces, dtype=float) / self._fpa
        self._xw = i[:5] * self._tv / self._kv
        u = motor.resistance * i
        self._x[:, 0] = gains.current_ti * u / (motor.inverter_gain * gains.current_ki)
        self._x[:, 1] = u
        self._x[:, 2] = i

    def prepare(self, s_ref: np.ndarray, s: np.ndarray, f6_cmd: float,
                v_ref: np.ndarray | None = None) -> np.ndarray:
        """Step part 1: f0 (6,) [N] of F = f0 - velocity_gain * v_new.

        Args:
            s_ref: References of branches 1-5 at the end of the step (5,) [m].
            s: Slider positions of branches 1-5 at the start of the step (5,) [m].
            f6_cmd: Branch-6 force command held over the step [N].
            v_ref: Reference slider speeds (5,) [m/s] for speed feed-forward, or ``None``.
        """
        e0 = self._kp * self._r * (s_ref - s)
        if v_ref is not None:
            e0 = e0 + self._r * v_ref
        self._e0 = e0
        self._i0[:5] = self._g * e0 + self._kv * self._xw / self._tv
        self._i0[5] = f6_cmd / self._fpa
        self._f0 = self._fpa * (self._x @ self._psi2) + self._per_iref * self._i0
        return self._f0

    def commit(self, v_new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Step part 2: advance with the new slider velocities (6,) [m/s].

        Returns:
            (step-mean electromagnetic forces (6,) [N], end-of-step currents (6,) [A]).
        """
        i_held = self._i0 - self._b * v_new
        w = self._r * v_new
        g = self._gamma_t
        mean_i = self._x @ self._psi2 + self._lam2[0] * i_held + self._lam2[1] * w
        x = self._x @ self._phi_t
        x += i_held[:, None] * g[0]
        x += w[:, None] * g[1]
        self._x = x
        self._xw = self._xw + self.dt * (self._e0 - (1.0 + self._kp * self.dt) * w[:5])
        return self._fpa * mean_i, x[:, 2].copy()
