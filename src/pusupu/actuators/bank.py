r"""The six branches' servos and actuators as one linearly implicit step (the hot path).

Branches 1-5: position P -> speed PI -> current PI -> inverter -> winding
(:class:`~pusupu.controllers.ServoBank`); branch 6: current PI -> inverter -> winding driven by a
force command (:class:`~pusupu.actuators.PMSMActuator`), or, for the all-position controllers
(``position``, ``internal-force``), a sixth position servo like the others
(``position_branches = 6``). Any branch may also take an extra force command on top of its
servo (the internal-force correction along n). This class computes exactly what those
two objects compute for one step (``tests/test_actuation.py`` checks equality to round-off) but
on preallocated arrays and without per-call validation, because it runs every control period.

Step contract (``docs/actuators.md``, the :class:`~pusupu.actuators.TwoStageStep` protocol):
:meth:`ActuatorBank.prepare` returns the step-mean slider forces affine in the new slider
velocities, :math:`F = f_0 - G v^+`, and the armature :math:`dt\,G` to add to the slider joints;
after the mechanics solved for :math:`v^+`, :meth:`ActuatorBank.commit` advances the states and
returns the electromagnetic forces and currents.

The constant part of the step (:class:`BankMatrices`) and the state (:class:`BankState`) are
plain frozen values, so that a simulation scenario can hand both to any engine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description.params import ControllerParams, MotorParams
from .pmsm import zoh_block


@dataclass(frozen=True, eq=False)
class BankMatrices:
    r"""The constant coefficients of the fused step for one step size.

    Attributes:
        dt: Step [s].
        screw_ratio: Motor angle per slider travel 2 pi / lead [rad/m].
        force_per_amp: Slider force per q-axis ampere [N/A].
        position_kp: Position-loop gain [1/s].
        speed_kv: Speed-loop gain [A s/rad].
        speed_tv: Speed-loop integral time [s].
        phi: Exact-ZOH state transition of the electrical block, shape (3, 3).
        gamma: Exact-ZOH input matrix, shape (3, 2) (inputs i_ref [A], w [rad/s]).
        psi2: Row of the step-mean map that gives the mean current, shape (3,).
        lam2: Mean current per held input (i_ref, w), shape (2,).
        speed_gain: :math:`K_v (1 + dt/T_v)` [A s/rad].
        current_per_velocity: Current reference per new slider velocity, shape (6,) [A s/m]
            (speed and position loops of the position-servoed branches; 0 for a force branch).
        force_per_current_ref: Step-mean force per held current reference [N/A].
        velocity_gain: :math:`|dF/dv^+|` per branch, back-EMF included, shape (6,) [N s/m].
        armature: :math:`dt` x ``velocity_gain``, the implicit mass per slider, shape (6,) [kg].
        position_branches: Branches on position servos, the first 5 (branch 6 force-commanded)
            or all 6.
        current_limit: The drive's current limit [A], or ``None`` (no saturation).
        voltage_limit: The drive's bus voltage [V] bounding :math:`R i + K_e \omega` (with
            ``current_limit``).
        resistance: Winding resistance R [ohm] (for the voltage limit).
        emf_constant: Back-EMF constant K_e [V s/rad] (for the voltage limit).
    """

    dt: float
    screw_ratio: float
    force_per_amp: float
    position_kp: float
    speed_kv: float
    speed_tv: float
    phi: np.ndarray
    gamma: np.ndarray
    psi2: np.ndarray
    lam2: np.ndarray
    speed_gain: float
    current_per_velocity: np.ndarray
    force_per_current_ref: float
    velocity_gain: np.ndarray
    armature: np.ndarray
    position_branches: int = 5
    current_limit: float | None = None
    voltage_limit: float = 0.0
    resistance: float = 0.0
    emf_constant: float = 0.0

    @classmethod
    def from_params(cls, motor: MotorParams, gains: ControllerParams, dt: float,
                    position_branches: int = 5, saturation: bool = False) -> BankMatrices:
        """Discretise the servos and actuators for a step ``dt`` [s] (exact ZOH).

        Args:
            motor: Motor, inverter and screw parameters (paper Table 2).
            gains: Servo gains (paper Table 4).
            dt: Step [s].
            position_branches: 5 (branch 6 force-commanded, the paper's hybrid scheme) or 6.
            saturation: Bound the current reference by the drive's current and bus-voltage
                limits (``motor.peak_current``, ``motor.bus_voltage``).
        """
        if position_branches not in (5, 6):
            raise ValueError(f"position_branches must be 5 or 6, got {position_branches!r}")
        blk = zoh_block(motor, gains, dt)
        h = float(dt)
        r, fpa = motor.screw_ratio, motor.force_per_amp
        kp, kv, tv = gains.position_kp, gains.speed_kv, gains.speed_tv
        g = kv * (1.0 + h / tv)
        lam2 = blk.lam[2].copy()
        # The speed loop and the position loop acting on s + dt v_new.
        b = np.zeros(6)
        b[:position_branches] = g * r * (1.0 + h * kp)
        per_iref = fpa * lam2[0]
        per_w = fpa * lam2[1]
        velocity_gain = per_iref * b - per_w * r
        return cls(dt=h, screw_ratio=r, force_per_amp=fpa, position_kp=kp, speed_kv=kv,
                   speed_tv=tv, phi=blk.phi.copy(), gamma=blk.gamma.copy(),
                   psi2=blk.psi[2].copy(), lam2=lam2, speed_gain=g, current_per_velocity=b,
                   force_per_current_ref=per_iref, velocity_gain=velocity_gain,
                   armature=h * velocity_gain, position_branches=position_branches,
                   current_limit=motor.peak_current if saturation else None,
                   voltage_limit=motor.bus_voltage, resistance=motor.resistance,
                   emf_constant=motor.torque_constant)


@dataclass(frozen=True, eq=False)
class BankState:
    """State of the bank.

    Attributes:
        electrical: Per branch (current-PI integral [A s], inverter voltage [V], current [A]),
            shape (6, 3).
        speed_integral: Speed-PI integrals of the position-servoed branches [rad], shape (5,)
            or (6,).
    """

    electrical: np.ndarray
    speed_integral: np.ndarray

    @classmethod
    def at_rest(cls, forces: np.ndarray, motor: MotorParams, gains: ControllerParams,
                position_branches: int = 5) -> BankState:
        """The steady state that holds electromagnetic ``forces`` (6,) [N] at rest.

        The first ``position_branches`` branches hold theirs with the speed-PI integral.
        """
        i = np.asarray(forces, dtype=float) / motor.force_per_amp
        x = np.zeros((6, 3))
        u = motor.resistance * i
        x[:, 0] = gains.current_ti * u / (motor.inverter_gain * gains.current_ki)
        x[:, 1] = u
        x[:, 2] = i
        return cls(electrical=x,
                   speed_integral=i[:position_branches] * gains.speed_tv / gains.speed_kv)


class ActuatorBank:
    """Five (or six) position servos and one force-commanded actuator (or none), fused.

    Args:
        motor: Motor, inverter and screw parameters (paper Table 2).
        gains: Servo gains (paper Table 4).
        dt: Step [s].

    Attributes:
        matrices: The constant coefficients of the step.
        dt: Step [s].
        velocity_gain: ``matrices.velocity_gain`` [N s/m], shape (6,).
        armature: ``matrices.armature`` [kg], shape (6,).
    """

    def __init__(self, motor: MotorParams, gains: ControllerParams, dt: float):
        self._init(BankMatrices.from_params(motor, gains, dt))

    @classmethod
    def from_matrices(cls, matrices: BankMatrices, state: BankState) -> ActuatorBank:
        """A bank with given coefficients, starting in ``state``."""
        bank = cls.__new__(cls)
        bank._init(matrices)
        bank._x = state.electrical.copy()
        bank._xw = state.speed_integral.copy()
        return bank

    def _init(self, m: BankMatrices) -> None:
        self.matrices = m
        self.dt = m.dt
        self._r = m.screw_ratio
        self._fpa = m.force_per_amp
        self._kp, self._kv, self._tv = m.position_kp, m.speed_kv, m.speed_tv
        self._phi_t, self._gamma_t = m.phi.T.copy(), m.gamma.T.copy()
        self._psi2, self._lam2 = m.psi2, m.lam2
        self._b = self._b_step = m.current_per_velocity
        self._g = m.speed_gain
        self._p = p = m.position_branches
        self._limit = m.current_limit
        #: Branches whose current reference sat on a drive limit in the last step (6,).
        self.saturated = np.zeros(6, dtype=bool)
        #: dF/dv+ of the last prepared step [N s/m] (6,): ``velocity_gain`` unless saturated.
        self.step_gain = m.velocity_gain
        self._per_iref = m.force_per_current_ref
        self.velocity_gain = m.velocity_gain
        self.armature = m.armature
        self._x = np.zeros((6, 3))
        self._xw = np.zeros(p)
        self._i0 = np.zeros(6)
        self._e0 = np.zeros(p)
        self._f0 = np.zeros(6)

    @property
    def state(self) -> BankState:
        """A copy of the current state."""
        return BankState(electrical=self._x.copy(), speed_integral=self._xw.copy())

    def preload(self, forces: np.ndarray, motor: MotorParams, gains: ControllerParams) -> None:
        """Start at rest holding electromagnetic ``forces`` (6,) [N] (steady state)."""
        st = BankState.at_rest(forces, motor, gains, self._p)
        self._x, self._xw = st.electrical, st.speed_integral

    def prepare(self, s_ref: np.ndarray, s: np.ndarray, f6_cmd: float,
                v_ref: np.ndarray | None = None,
                extra: np.ndarray | None = None) -> np.ndarray:
        """Step part 1: f0 (6,) [N] of F = f0 - velocity_gain * v_new.

        Args:
            s_ref: References of the position-servoed branches at the end of the step (P,) [m]
                (P = ``position_branches``).
            s: Their slider positions at the start of the step (P,) [m].
            f6_cmd: Branch-6 force command held over the step [N] (ignored when branch 6 is
                position-servoed).
            v_ref: Reference slider speeds (P,) [m/s] for speed feed-forward, or ``None``.
            extra: Force commands added to every branch's servo (6,) [N] (as current
                references), or ``None``.
        """
        p = self._p
        e0 = self._kp * self._r * (s_ref - s)
        if v_ref is not None:
            e0 = e0 + self._r * v_ref
        self._e0 = e0
        self._i0[:p] = self._g * e0 + self._kv * self._xw / self._tv
        if p == 5:
            self._i0[5] = f6_cmd / self._fpa
        if extra is not None:
            self._i0 += extra / self._fpa
        self._f0 = self._fpa * (self._x @ self._psi2) + self._per_iref * self._i0
        return self._f0

    def limit(self, v: np.ndarray) -> np.ndarray:
        r"""Bound the prepared step's current references by the drive's limits; the new f0 [N].

        Called after :meth:`prepare` with the slider velocities at the start of the step
        v (6,) [m/s]. The reference the step will hold, :math:`i_0 - b v^+`, is predicted at
        :math:`v^+ \approx v`; a branch whose prediction leaves
        :math:`[\max(-I_{max}, (-V_{bus} - K_e\omega)/R), \min(I_{max}, (V_{bus} - K_e\omega)/R)]`
        (the current limit, and the bus voltage less the back-EMF over the winding's steady
        resistance: L/R = 21 us is far below a step) holds the bound for the step, so its
        force no longer depends on :math:`v^+` through the servo (:attr:`step_gain` drops the
        servo part) and its speed integral is frozen (anti-windup by conditional
        integration). Without a limit (``current_limit=None``) nothing changes.
        """
        if self._limit is None:
            return self._f0
        m = self.matrices
        w = self._r * v
        hi = np.minimum(self._limit, (m.voltage_limit - m.emf_constant * w) / m.resistance)
        lo = np.maximum(-self._limit, (-m.voltage_limit - m.emf_constant * w) / m.resistance)
        pred = self._i0 - self._b * v
        sat = (pred > hi) | (pred < lo)
        self.saturated = sat
        if not sat.any():
            self.step_gain = m.velocity_gain
            return self._f0
        self._i0 = np.where(sat, np.clip(pred, lo, hi), self._i0)
        self._b_step = np.where(sat, 0.0, self._b)
        self.step_gain = self._per_iref * self._b_step - self._fpa * self._lam2[1] * self._r
        self._f0 = self._fpa * (self._x @ self._psi2) + self._per_iref * self._i0
        return self._f0

    def commit(self, v_new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Step part 2: advance with the new slider velocities (6,) [m/s].

        Returns:
            (step-mean electromagnetic forces (6,) [N], end-of-step currents (6,) [A]).
        """
        sat = self.saturated
        b = self._b_step if sat.any() else self._b
        i_held = self._i0 - b * v_new
        w = self._r * v_new
        g = self._gamma_t
        mean_i = self._x @ self._psi2 + self._lam2[0] * i_held + self._lam2[1] * w
        x = self._x @ self._phi_t
        x += i_held[:, None] * g[0]
        x += w[:, None] * g[1]
        self._x = x
        xw = self._xw + self.dt * (self._e0 - (1.0 + self._kp * self.dt) * w[:self._p])
        self._xw = np.where(sat[:self._p], self._xw, xw) if sat.any() else xw
        return self._fpa * mean_i, x[:, 2].copy()
