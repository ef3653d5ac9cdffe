r"""Cascaded position servo of the position-controlled branches (paper Sect. 4.1, Table 4).

The loops work in motor angle :math:`\theta = (2\pi/\mathrm{lead})\, s` [rad] and motor speed
:math:`\omega` [rad/s], as a servo drive does:

.. math::

    \omega_{ref} = K_p (\theta_{ref} - \theta) \;[+\, \dot\theta_{ref}], \qquad
    i_{ref} = K_v \Big(e_\omega + \frac{1}{T_v} \int e_\omega \, dt\Big), \quad
    e_\omega = \omega_{ref} - \omega,

then the current PI, inverter and winding of :class:`pusupu.actuators.PMSMActuator`.
The speed feed-forward :math:`\dot\theta_{ref}` is optional and off by default: the paper shows
none, and without it the following error of a ramp is :math:`v / K_p` (1.3 mm at 20 mm/s, the
paper's "below 1.5 mm").

The paper's servo is a continuous Simulink model; here the position and speed loops are
evaluated once per step ``dt`` (the speed-PI integral, time constant :math:`T_v = 5` s, by Euler)
and the stiff electrical part by exact zero-order hold, so results converge to the continuous
loop as ``dt`` shrinks (:func:`closed_loop_state_space` is that continuous loop).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..actuators.pmsm import (
    ActuatorOutput,
    ImplicitForce,
    PMSMActuator,
    as_vector,
    check_step,
    electrical_state_space,
)
from ..description.params import ControllerParams, MotorParams
from ..errors import InputError, PusupuError
from .base import Controller

__all__ = [
    "AxisResult",
    "ImplicitCurrent",
    "PositionServo",
    "ServoBank",
    "closed_loop_poles",
    "closed_loop_state_space",
    "simulate_single_axis",
    "stability_margin",
    "step_map_spectral_radius",
]

SCHEMES = ("explicit", "implicit")


@dataclass(frozen=True)
class ImplicitCurrent:
    r"""The speed-loop output as an affine function of the end-of-step motor speed.

    :math:`i_{ref} = i_0 - b_\omega\, \omega_{new} - b_\theta\, (\theta_{new} - \theta)` with
    :math:`\theta_{new} = \theta + dt\, \omega_{new}`.

    Attributes:
        i0: Current reference at ``w_new = 0`` [A], shape (n,).
        per_speed: :math:`b_\omega` [A s/rad], shape (n,).
        per_angle: :math:`b_\theta` [A/rad], shape (n,).
        dt: The step [s].
    """

    i0: np.ndarray
    per_speed: np.ndarray
    per_angle: np.ndarray
    dt: float


class PositionServo(Controller):
    """Position P and speed PI loops of ``n`` branches; the command is the current reference.

    Args:
        controller: Gains (paper Table 4): ``position_kp`` [1/s], ``speed_kv`` [A s/rad],
            ``speed_tv`` [s].
        n: Number of branches (5 in the robot: branches 1-5 are position controlled).
        dt: Control period [s] used by :meth:`step`.
        speed_feedforward: Add the reference's speed to the speed reference.

    Attributes:
        controller: The gains.
        n: Number of branches.
        dt: Control period [s].
        speed_feedforward: Whether the reference speed is fed forward.
    """

    def __init__(self, controller: ControllerParams, n: int = 5, dt: float = 1e-4,
                 speed_feedforward: bool = False):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise InputError(f"n: expected a positive number of branches, got {n!r}")
        self.controller = controller
        self.n = int(n)
        self.dt = check_step(dt)
        self.speed_feedforward = bool(speed_feedforward)
        self._xw = np.zeros(self.n)
        self._pending: tuple[float, np.ndarray, np.ndarray] | None = None

    @property
    def speed_integral(self) -> np.ndarray:
        r"""Speed-PI integral :math:`\int e_\omega dt` [rad], shape (n,) (a copy)."""
        return self._xw.copy()

    @speed_integral.setter
    def speed_integral(self, value: np.ndarray) -> None:
        self._xw = as_vector(value, self.n, "speed_integral [rad]")
        self._pending = None

    def reset(self) -> None:
        """Zero the speed-PI integrals."""
        self._xw[:] = 0.0
        self._pending = None

    def preload(self, current: np.ndarray | float) -> None:
        """Set the speed-PI integral so that zero errors command ``current`` [A], shape (n,)."""
        i = as_vector(current, self.n, "current [A]")
        self._xw = i * self.controller.speed_tv / self.controller.speed_kv
        self._pending = None

    def step(self, reference: np.ndarray | float, measurement: np.ndarray | float,
             feedforward: np.ndarray | float | None = None, *,
             speed: np.ndarray | float | None = None) -> np.ndarray:
        """Advance one control period ``dt`` and return the current reference [A].

        Args:
            reference: Motor angle reference theta_ref [rad], shape (n,).
            measurement: Motor angle theta [rad], shape (n,).
            feedforward: Reference speed w_ref [rad/s], shape (n,), used when
                ``speed_feedforward`` is on (ignored otherwise).
            speed: The measured motor speed w [rad/s], shape (n,) (required).

        Returns:
            The current reference i_ref [A], shape (n,), to hold for ``dt``.

        Raises:
            InputError: Missing speed, wrong shapes, NaN/inf.
        """
        if speed is None:
            raise InputError("PositionServo.step(theta_ref, theta[, w_ref], speed=w): pass the "
                             "measured motor speed w [rad/s]")
        return self._explicit(as_vector(reference, self.n, "theta_ref [rad]"),
                              as_vector(measurement, self.n, "theta [rad]"),
                              as_vector(speed, self.n, "w [rad/s]"),
                              self._feedforward(feedforward), self.dt)

    def _feedforward(self, w_ff: object) -> np.ndarray | None:
        if not self.speed_feedforward:
            return None
        if w_ff is None:
            raise InputError("speed_feedforward is on: pass the reference speed w_ref [rad/s]")
        return as_vector(w_ff, self.n, "w_ref [rad/s]")

    def _speed_reference(self, theta_ref: np.ndarray, theta: np.ndarray,
                         w_ff: np.ndarray | None) -> np.ndarray:
        w_ref = self.controller.position_kp * (theta_ref - theta)
        return w_ref if w_ff is None else w_ref + w_ff

    def _explicit(self, theta_ref: np.ndarray, theta: np.ndarray, w: np.ndarray,
                  w_ff: np.ndarray | None, dt: float) -> np.ndarray:
        e_w = self._speed_reference(theta_ref, theta, w_ff) - w
        c = self.controller
        i_ref = c.speed_kv * (e_w + self._xw / c.speed_tv)
        self._xw = self._xw + dt * e_w
        self._pending = None
        return i_ref

    def prepare(self, theta_ref: np.ndarray | float, theta: np.ndarray | float,
                         dt: float, w_ref: np.ndarray | float | None = None) -> ImplicitCurrent:
        """Current reference affine in the end-of-step speed; call :meth:`commit` next.

        Both loops are evaluated at the end of the step (backward Euler on the speed-PI
        integral), with ``theta_new = theta + dt * w_new``.

        Args:
            theta_ref: Motor angle reference at the END of the step [rad], shape (n,).
            theta: Motor angle at the start of the step [rad], shape (n,).
            dt: Step [s].
            w_ref: Reference speed at the end of the step [rad/s] (feed-forward only).

        Returns:
            The affine current law.
        """
        return self._prepare(as_vector(theta_ref, self.n, "theta_ref [rad]"),
                                      as_vector(theta, self.n, "theta [rad]"),
                                      self._feedforward(w_ref), check_step(dt))

    def _prepare(self, theta_ref: np.ndarray, th: np.ndarray,
                          w_ff: np.ndarray | None, h: float) -> ImplicitCurrent:
        e0 = self._speed_reference(theta_ref, th, w_ff)  # e_w at w_new = 0
        c = self.controller
        g = c.speed_kv * (1.0 + h / c.speed_tv)
        i0 = g * e0 + c.speed_kv * self._xw / c.speed_tv
        self._pending = (h, e0, self._xw.copy())
        return ImplicitCurrent(i0=i0, per_speed=np.full(self.n, g),
                               per_angle=np.full(self.n, g * c.position_kp), dt=h)

    def commit(self, w_new: np.ndarray | float) -> np.ndarray:
        """Finish the step prepared by :meth:`prepare`; returns the held i_ref [A].

        Raises:
            PusupuError: No :meth:`prepare` call is pending.
        """
        return self._commit(as_vector(w_new, self.n, "w_new [rad/s]"))

    def _commit(self, w: np.ndarray) -> np.ndarray:
        if self._pending is None:
            raise PusupuError("PositionServo.commit() needs a preceding prepare()")
        h, e0, xw = self._pending
        e_w = e0 - (1.0 + self.controller.position_kp * h) * w
        self._xw = xw + h * e_w
        self._pending = None
        c = self.controller
        return c.speed_kv * (e_w + self._xw / c.speed_tv)


class ServoBank:
    r"""Position servos and actuators of ``n`` sliders, in slider units, for a multibody step.

    A simulator holds slider positions ``s`` [m] and velocities ``v`` [m/s]; inside, the loops
    use ``theta = screw_ratio * s`` and ``w = screw_ratio * v``. The mechanics must carry the
    reflected rotor inertia (``motor.reflected_inertia`` [kg]) in the slider joints' armature;
    the bank returns the electromagnetic force ``F_em``.

    Step contract, explicit (stable only for small ``dt``, see ``docs/actuators.md``)::

        out = bank.step(s_ref(t), s, v, dt)          # loops sample s, v at t
        # apply out.force [N] on the slider joints over [t, t + dt]

    Step contract, linearly implicit (recommended)::

        f = bank.prepare(s_ref(t + dt), s, dt)      # reference at the END of the step
        # (M + diag(armature + f.armature)) v_new = M v + dt (tau(q, v) + f.f0)
        # i.e. the slider force is f.f0 - f.velocity_gain * v_new, s_new = s + dt v_new
        out = bank.commit(v_new)                           # out.force == f.force(v_new)

    Args:
        motor: Motor, inverter and screw parameters (paper Table 2).
        controller: Gains (paper Table 4).
        n: Number of position-controlled sliders.
        speed_feedforward: Feed the reference slider speed forward (default off, as the paper).

    Attributes:
        servo: The position/speed loops (motor units).
        actuator: The actuators (current loop, inverter, winding).
    """

    def __init__(self, motor: MotorParams, controller: ControllerParams, n: int = 5,
                 speed_feedforward: bool = False):
        self.motor = motor
        self.servo = PositionServo(controller, n=n, speed_feedforward=speed_feedforward)
        self.actuator = PMSMActuator(motor, controller, n=n)
        self.n = self.servo.n
        self._pending = False

    def reset(self) -> None:
        """Zero every integrator, current and voltage."""
        self.servo.reset()
        self.actuator.reset()
        self._pending = False

    def preload(self, force: np.ndarray | float) -> None:
        """Start at rest holding the electromagnetic force ``force`` [N] (e.g. gravity)."""
        i = as_vector(force, self.n, "force [N]") / self.motor.force_per_amp
        self.servo.preload(i)
        self.actuator.preload(i)
        self._pending = False

    def _reference_speed(self, v_ref: object) -> np.ndarray | None:
        if not self.servo.speed_feedforward:
            return None
        if v_ref is None:
            raise InputError("speed_feedforward is on: pass the reference slider speed v_ref "
                             "[m/s]")
        return self.motor.screw_ratio * as_vector(v_ref, self.n, "v_ref [m/s]")

    def step(self, s_ref: np.ndarray | float, s: np.ndarray | float, v: np.ndarray | float,
             dt: float, v_ref: np.ndarray | float | None = None) -> ActuatorOutput:
        """Explicit step: loops sample ``s``, ``v`` at the start; speed held over the step.

        Args:
            s_ref: Slider reference at the start of the step [m], shape (n,).
            s: Slider positions [m], shape (n,).
            v: Slider velocities [m/s], shape (n,).
            dt: Step [s].
            v_ref: Reference slider speed [m/s] (used only with speed feed-forward).

        Returns:
            The step-mean ``F_em`` [N] and the end-of-step current.
        """
        blk = self.actuator.block(dt)
        r = self.motor.screw_ratio
        th_ref = r * as_vector(s_ref, self.n, "s_ref [m]")
        th = r * as_vector(s, self.n, "s [m]")
        w = r * as_vector(v, self.n, "v [m/s]")
        i_ref = self.servo._explicit(th_ref, th, w, self._reference_speed(v_ref), blk.dt)
        self._pending = False
        return self.actuator._advance(blk, i_ref, w)

    def prepare(self, s_ref: np.ndarray | float, s: np.ndarray | float, dt: float,
                       v_ref: np.ndarray | float | None = None) -> ImplicitForce:
        """Linearly implicit step, part 1: the force affine in the new slider velocity.

        Args:
            s_ref: Slider reference at the END of the step, ``t + dt`` [m], shape (n,).
            s: Slider positions at the start of the step [m], shape (n,).
            dt: Step [s].
            v_ref: Reference slider speed at ``t + dt`` [m/s] (feed-forward only).

        Returns:
            ``F = f0 - velocity_gain * v_new`` exactly; see :class:`ImplicitForce`.
        """
        r = self.motor.screw_ratio
        blk = self.actuator.block(dt)
        cur = self.servo._prepare(r * as_vector(s_ref, self.n, "s_ref [m]"),
                                           r * as_vector(s, self.n, "s [m]"),
                                           self._reference_speed(v_ref), blk.dt)
        self._pending = True
        return self.actuator._prepare(cur.i0, cur.per_speed * r, cur.per_angle * r, blk)

    def commit(self, v_new: np.ndarray | float) -> ActuatorOutput:
        """Linearly implicit step, part 2: advance with the solved new velocity ``v_new`` [m/s].

        Raises:
            PusupuError: No :meth:`prepare` call is pending.
        """
        if not self._pending:
            raise PusupuError("ServoBank.commit() needs a preceding prepare()")
        v = as_vector(v_new, self.n, "v_new [m/s]")
        self.servo._commit(self.motor.screw_ratio * v)
        self._pending = False
        return self.actuator._commit(v)


def closed_loop_state_space(motor: MotorParams, controller: ControllerParams, mass: float,
                            speed_feedforward: bool = False
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""Continuous closed loop of one servo axis driving a rigid mass.

    States ``(s [m], v [m/s], x_w [rad], z [A s], u [V], i [A])``, inputs
    ``(s_ref [m], v_ref [m/s], F_ext [N])``, outputs ``(s [m], i [A])``. The mechanics is
    :math:`m \ddot s = F_{em} + F_{ext}`, ``mass`` including the reflected rotor inertia.

    Args:
        motor: Motor parameters.
        controller: Gains.
        mass: Total moving mass on the slider axis [kg] (reflected rotor + slider + load).
        speed_feedforward: Include the reference speed feed-forward.

    Returns:
        ``(A, B, C, D)`` of shapes (6, 6), (6, 3), (2, 6), (2, 3).
    """
    if not np.isfinite(mass) or mass <= 0:
        raise InputError(f"mass: expected a positive mass in [kg], got {mass!r}")
    r, fpa = motor.screw_ratio, motor.force_per_amp
    kp, kv, tv = controller.position_kp, controller.speed_kv, controller.speed_tv
    ae, be = electrical_state_space(motor, controller)
    ff = 1.0 if speed_feedforward else 0.0
    # e_w = kp r (s_ref - s) + ff r v_ref - r v ; rows over (state, input)
    ew_x = np.array([-kp * r, -r, 0.0, 0.0, 0.0, 0.0])
    ew_u = np.array([kp * r, ff * r, 0.0])
    iref_x = kv * ew_x + np.array([0.0, 0.0, kv / tv, 0.0, 0.0, 0.0])
    iref_u = kv * ew_u
    w_x = np.array([0.0, r, 0.0, 0.0, 0.0, 0.0])
    a = np.zeros((6, 6))
    b = np.zeros((6, 3))
    a[0, 1] = 1.0
    a[1, 5] = fpa / mass
    b[1, 2] = 1.0 / mass
    a[2] = ew_x
    b[2] = ew_u
    a[3:, 3:] = ae
    a[3:] += np.outer(be[:, 0], iref_x) + np.outer(be[:, 1], w_x)
    b[3:] += np.outer(be[:, 0], iref_u)
    c = np.zeros((2, 6))
    c[0, 0] = 1.0
    c[1, 5] = 1.0
    return a, b, c, np.zeros((2, 3))


def closed_loop_poles(motor: MotorParams, controller: ControllerParams, mass: float,
                      speed_feedforward: bool = False) -> np.ndarray:
    """Continuous closed-loop poles [rad/s] of one axis on a rigid ``mass`` [kg], shape (6,).

    Sorted by real part, most negative first. Feed-forward does not move them; the argument is
    accepted for symmetry with :func:`closed_loop_state_space`.
    """
    a = closed_loop_state_space(motor, controller, mass, speed_feedforward)[0]
    p = np.linalg.eigvals(a)
    return p[np.lexsort((p.imag, p.real))]


def stability_margin(motor: MotorParams, controller: ControllerParams, mass: float) -> float:
    """Distance of the slowest closed-loop pole from the imaginary axis [rad/s].

    Positive: stable (every pole in the open left half-plane); zero or negative: unstable.
    """
    return float(-np.max(closed_loop_poles(motor, controller, mass).real))


@dataclass(frozen=True)
class AxisResult:
    """A single-axis servo simulation.

    Attributes:
        time: Sample times [s], shape (N + 1,).
        position: Slider position [m], shape (N + 1,).
        velocity: Slider velocity [m/s], shape (N + 1,).
        reference: Slider reference [m], shape (N + 1,).
        current: q-axis current [A], shape (N + 1,).
        force: Step-mean electromagnetic force over ``[t_k, t_k+1]`` [N], shape (N,).
        scheme: ``"explicit"`` or ``"implicit"``.
        dt: Step [s].
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    reference: np.ndarray
    current: np.ndarray
    force: np.ndarray
    scheme: str
    dt: float

    @property
    def following_error(self) -> np.ndarray:
        """Reference minus position [m], shape (N + 1,)."""
        return self.reference - self.position


def _axis_step(bank: ServoBank, mass: float, load: float, s: np.ndarray, v: np.ndarray,
               ref_now: float, ref_next: float, vref_now: float | None,
               vref_next: float | None, dt: float, scheme: str
               ) -> tuple[np.ndarray, np.ndarray, ActuatorOutput]:
    if scheme == "explicit":
        out = bank.step(ref_now, s, v, dt, vref_now)
        v_new = v + dt * (out.force + load) / mass
    else:
        f = bank.prepare(ref_next, s, dt, vref_next)
        v_new = (mass * v + dt * (f.f0 + load)) / (mass + f.armature)
        out = bank.commit(v_new)
    return s + dt * v_new, v_new, out


def _sample(function: Callable[[float], float], t: np.ndarray, name: str) -> np.ndarray:
    """``function`` at every time of ``t`` [s], as floats; the error names the bad sample.

    Raises:
        InputError: A value is not a real number, or is NaN or inf.
    """
    values = np.empty(t.size)
    for k, tk in enumerate(t):
        value = function(float(tk))
        try:
            values[k] = value
        except (TypeError, ValueError) as exc:
            raise InputError(f"{name}(t) at t = {tk} s (sample {k}): expected a number, "
                             f"got {value!r}") from exc
        if not np.isfinite(values[k]):
            raise InputError(f"{name}(t) at t = {tk} s (sample {k}): non-finite value {value!r}")
    return values


def simulate_single_axis(motor: MotorParams, controller: ControllerParams, mass: float,
                         dt: float, t_end: float, reference: Callable[[float], float],
                         reference_velocity: Callable[[float], float] | None = None,
                         load_force: float = 0.0, scheme: str = "implicit",
                         speed_feedforward: bool = False, preload: bool = True,
                         s0: float = 0.0) -> AxisResult:
    """Simulate one servo axis on a rigid mass with semi-implicit Euler mechanics.

    The mechanics is ``mass * s'' = F_em + load_force``; this is the reference use of the
    :class:`ServoBank` step contract.

    Args:
        motor: Motor parameters.
        controller: Gains.
        mass: Total moving mass [kg], including ``motor.reflected_inertia``.
        dt: Step [s].
        t_end: Duration [s].
        reference: Slider reference ``s_ref(t)`` [m].
        reference_velocity: ``ds_ref/dt(t)`` [m/s], needed with ``speed_feedforward``.
        load_force: Constant external force on the slider [N] (e.g. ``-m g``).
        scheme: ``"explicit"`` or ``"implicit"`` coupling (see :class:`ServoBank`).
        speed_feedforward: Feed the reference speed forward.
        preload: Start in equilibrium carrying ``-load_force`` (integrators preloaded).
        s0: Initial slider position [m].

    Returns:
        The sampled trajectory.

    Raises:
        InputError: Unknown scheme, ``t_end`` shorter than one step, feed-forward without
            ``reference_velocity``, or a reference that returns a non-number, NaN or inf
            (the error names the function, the time and the sample).
    """
    if scheme not in SCHEMES:
        raise InputError(f"scheme: expected one of {SCHEMES}, got {scheme!r}")
    h = check_step(dt)
    steps = int(round(t_end / h))
    if steps < 1:
        raise InputError(f"t_end = {t_end!r} s is shorter than one step of {h} s")
    if speed_feedforward and reference_velocity is None:
        raise InputError("speed_feedforward needs reference_velocity")
    bank = ServoBank(motor, controller, n=1, speed_feedforward=speed_feedforward)
    if preload:
        bank.preload(-load_force)
    t = h * np.arange(steps + 1)
    ref = _sample(reference, t, "reference")
    vref = None if reference_velocity is None else _sample(reference_velocity, t,
                                                           "reference_velocity")
    pos, vel, cur = np.empty(steps + 1), np.empty(steps + 1), np.empty(steps + 1)
    force = np.empty(steps)
    s, v = np.array([float(s0)]), np.zeros(1)
    pos[0], vel[0], cur[0] = s[0], v[0], bank.actuator.current[0]
    for k in range(steps):
        s, v, out = _axis_step(bank, mass, load_force, s, v, ref[k], ref[k + 1],
                               None if vref is None else vref[k],
                               None if vref is None else vref[k + 1], h, scheme)
        pos[k + 1], vel[k + 1], cur[k + 1], force[k] = s[0], v[0], out.current[0], out.force[0]
    return AxisResult(time=t, position=pos, velocity=vel, reference=ref, current=cur,
                      force=force, scheme=scheme, dt=h)


def step_map_spectral_radius(motor: MotorParams, controller: ControllerParams, mass: float,
                             dt: float, scheme: str = "implicit") -> float:
    """Spectral radius of the one-step map of the discrete single-axis loop [-].

    The loop (servo, exact-ZOH actuator, semi-implicit Euler mass) is linear, so its step map
    from the state ``(s, v, x_w, z, u, i)`` is a 6 x 6 matrix, read off column by column by
    stepping six independent copies. Below 1: the scheme is stable at this ``dt``.
    """
    if scheme not in SCHEMES:
        raise InputError(f"scheme: expected one of {SCHEMES}, got {scheme!r}")
    h = check_step(dt)
    eye = np.eye(6)
    bank = ServoBank(motor, controller, n=6)
    bank.servo.speed_integral = eye[2]
    bank.actuator.set_state(eye[3:].T)
    s_new, v_new, _ = _axis_step(bank, mass, 0.0, eye[0].copy(), eye[1].copy(), 0.0, 0.0,
                                 None, None, h, scheme)
    cols = np.vstack((s_new, v_new, bank.servo.speed_integral, bank.actuator.state.T))
    return float(np.max(np.abs(np.linalg.eigvals(cols))))
