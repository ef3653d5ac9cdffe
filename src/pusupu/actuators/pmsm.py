r"""PMSM actuators with their current loop and inverter, integrated exactly (paper Table 2).

One actuator drives one slider through a ball screw. With :math:`i_d = 0` and :math:`P_n = 1`
the q-axis model is

.. math::

    L \frac{di}{dt} = u - R i - K_e \omega, \qquad
    \tau_v \frac{du}{dt} = K_n v - u, \qquad
    v = K_I \Big(e_i + \frac{1}{T_I} \int e_i \, dt\Big), \quad e_i = i_{ref} - i,

with :math:`u` the inverter output voltage, :math:`v` the current PI's voltage command and
:math:`\omega` the motor speed. The electromagnetic slider force is
:math:`F_{em} = K_e (2\pi / \mathrm{lead})\, i` (``MotorParams.force_per_amp``).

The block is linear with inputs :math:`(i_{ref}, \omega)`, so it is integrated by exact
zero-order hold: over a step of ``dt`` with both inputs held, the end state *and* the mean state
(hence the impulse the force delivers) are matrix exponentials, whatever the stiffness
(:math:`L/R \approx 21\,\mu s`, current-loop poles near :math:`3 \cdot 10^4` rad/s).

The rotor inertia is not part of this block: reflected to the slider,
:math:`J (2\pi/\mathrm{lead})^2 \approx 74` kg, it belongs to the mechanics (Pinocchio's
``model.armature`` on the slider joint). :func:`screw_force` recovers the force the screw
actually applies to the slider.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..description.params import ControllerParams, MotorParams
from ..errors import InputError, PusupuError

N_STATES = 3  # (current PI integral [A s], inverter output [V], q-axis current [A])


def as_vector(value: object, n: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite float array of shape (n,); a scalar is broadcast.

    Args:
        value: Scalar or array-like of shape (n,).
        n: Number of channels (actuators).
        name: Argument name quoted in the error, with its unit.

    Returns:
        A new float array of shape (n,).

    Raises:
        InputError: Wrong shape, not numeric, NaN or inf.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: expected numbers, got {value!r}") from exc
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise InputError(f"{name}: expected shape ({n},) (one entry per actuator) or a scalar, "
                         f"got shape {arr.shape}")
    if not np.isfinite(arr).all():
        k = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise InputError(f"{name}: non-finite value {arr[k]} at index {k}; "
                         "check the measurement or the upstream computation")
    return arr


def check_step(dt: object) -> float:
    """Return ``dt`` as a positive finite float [s].

    Raises:
        InputError: ``dt`` is not a positive finite number.
    """
    try:
        h = float(dt)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InputError(f"dt: expected a number of seconds, got {dt!r}") from exc
    if not np.isfinite(h) or h <= 0.0:
        raise InputError(f"dt: expected a positive finite step in [s], got {dt!r}")
    return h


def electrical_state_space(motor: MotorParams,
                           controller: ControllerParams) -> tuple[np.ndarray, np.ndarray]:
    r"""Continuous state space of current PI + inverter + q-axis winding.

    States ``x = (z, u, i)``: current-PI integral :math:`z = \int e_i dt` [A s], inverter output
    voltage ``u`` [V], q-axis current ``i`` [A]. Inputs ``(i_ref [A], w [rad/s])``.
    Outputs are ``i = x[2]`` and ``F_em = force_per_amp * i`` [N].

    Args:
        motor: Motor, inverter and screw parameters (paper Table 2).
        controller: Gains; uses ``current_ki`` [V/A] and ``current_ti`` [s] (paper Table 4).

    Returns:
        ``(A, B)`` of shapes (3, 3) and (3, 2).
    """
    L, R, ke = motor.inductance, motor.resistance, motor.torque_constant
    tau, kn = motor.inverter_time_constant, motor.inverter_gain
    ki, ti = controller.current_ki, controller.current_ti
    a = np.array([
        [0.0, 0.0, -1.0],
        [kn * ki / (ti * tau), -1.0 / tau, -kn * ki / tau],
        [0.0, 1.0 / L, -R / L],
    ])
    b = np.array([
        [1.0, 0.0],
        [kn * ki / tau, 0.0],
        [0.0, -ke / L],
    ])
    return a, b


@dataclass(frozen=True)
class ZOHBlock:
    r"""Exact zero-order-hold discretisation of :func:`electrical_state_space` over one step.

    With inputs ``u_in = (i_ref, w)`` held over ``[t, t + dt]``:
    ``x(t + dt) = phi @ x + gamma @ u_in`` and the step mean
    :math:`\bar x = \frac{1}{dt}\int_t^{t+dt} x = ` ``psi @ x + lam @ u_in``.

    Attributes:
        dt: Step in [s].
        phi: State transition, shape (3, 3).
        gamma: Input matrix, shape (3, 2).
        psi: Mean-over-step state map, shape (3, 3).
        lam: Mean-over-step input map, shape (3, 2).
    """

    dt: float
    phi: np.ndarray
    gamma: np.ndarray
    psi: np.ndarray
    lam: np.ndarray


def zoh_block(motor: MotorParams, controller: ControllerParams, dt: float) -> ZOHBlock:
    """Discretise the electrical block exactly for a step ``dt`` [s].

    One matrix exponential of the system augmented with the state integral and the held inputs
    gives the end state and the mean state over the step (Van Loan's construction).

    Raises:
        InputError: ``dt`` is not a positive finite number.
    """
    h = check_step(dt)
    a, b = electrical_state_space(motor, controller)
    n, m = b.shape
    big = np.zeros((2 * n + m, 2 * n + m))
    big[:n, :n] = a
    big[:n, 2 * n:] = b
    big[n:2 * n, :n] = np.eye(n)  # q' = x, so q(dt) = integral of x over the step
    e = scipy.linalg.expm(big * h)
    # Read-only: the blocks are cached and shared (PMSMActuator.block). The flag is set on the
    # arrays stored, not on fresh views of ``e`` (those would leave the stored ones writable).
    phi, gamma = e[:n, :n], e[:n, 2 * n:]
    psi, lam = e[n:2 * n, :n] / h, e[n:2 * n, 2 * n:] / h
    for arr in (phi, gamma, psi, lam):
        arr.setflags(write=False)
    return ZOHBlock(dt=h, phi=phi, gamma=gamma, psi=psi, lam=lam)


def screw_force(f_em: np.ndarray | float, slider_acceleration: np.ndarray | float,
                motor: MotorParams) -> np.ndarray:
    r"""Force the ball screw applies to the slider, the paper's "actual driving force" [N].

    The rotor's inertia, reflected to the slider, takes its share of the electromagnetic force:
    :math:`F_{screw} = F_{em} - J (2\pi/\mathrm{lead})^2 \ddot s`.

    Args:
        f_em: Electromagnetic slider force ``force_per_amp * i`` [N], shape (k,) or scalar.
        slider_acceleration: Slider acceleration along its rail [m/s^2], same shape.
        motor: Motor parameters (rotor inertia, screw lead).

    Returns:
        The screw force [N], as an array.

    Raises:
        InputError: Non-finite values or mismatched shapes.
    """
    f = np.asarray(f_em, dtype=float)
    a = np.asarray(slider_acceleration, dtype=float)
    if f.shape != a.shape:
        raise InputError(f"screw_force: f_em has shape {f.shape} but slider_acceleration has "
                         f"shape {a.shape}; pass one value per slider")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(a))):
        raise InputError("screw_force: non-finite force or acceleration")
    return f - motor.reflected_inertia * a


@dataclass(frozen=True)
class ActuatorOutput:
    """What the actuators did over one step.

    Attributes:
        force: Mean electromagnetic slider force over the step [N], shape (k,). Applied as a
            constant over the step it gives the exact impulse of the held-input model.
        current: q-axis current at the end of the step [A], shape (k,).
        voltage: Inverter output voltage at the end of the step [V], shape (k,).
        current_reference: The current reference that was held over the step [A], shape (k,).
    """

    force: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    current_reference: np.ndarray


@dataclass(frozen=True)
class ImplicitForce:
    r"""The step-mean slider force as an affine function of the new slider velocity.

    Contract (semi-implicit Euler, ``s_new = s + dt * v_new``):
    :math:`F = f_0 - (c + dt\,k)\, v_{new}` exactly (the servo and actuator are linear).
    A multibody step adds :attr:`armature` ``= dt (c + dt k)`` [kg] to the slider joint's
    armature (mass-matrix diagonal), applies ``f0`` as the joint force, solves for ``v_new``,
    then calls ``commit(v_new)`` on the object that produced this.

    Attributes:
        f0: Force at zero new velocity [N], shape (k,).
        damping: Effective damping c [N s/m], shape (k,): speed loop and back-EMF as seen
            through one step of the current loop.
        stiffness: Effective stiffness k [N/m], shape (k,): position loop, acting on
            ``s_new``; it enters the velocity gain as ``dt * k``.
        dt: The step these values hold for [s].
    """

    f0: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    dt: float

    @property
    def velocity_gain(self) -> np.ndarray:
        """Total ``dF/dv_new`` magnitude, ``c + dt k`` [N s/m], shape (k,)."""
        return self.damping + self.dt * self.stiffness

    @property
    def armature(self) -> np.ndarray:
        """Mass to add to each slider joint for this step, ``dt (c + dt k)`` [kg], shape (k,)."""
        return self.dt * self.velocity_gain

    def force(self, v_new: np.ndarray | float) -> np.ndarray:
        """Step-mean force [N] for a new slider velocity ``v_new`` [m/s], shape (k,)."""
        return self.f0 - self.velocity_gain * np.asarray(v_new, dtype=float)

    def joint_force(self, v: np.ndarray | float) -> np.ndarray:
        r"""Force [N] for an acceleration solve with :attr:`armature` added, shape (k,).

        With :math:`v_{new} = v + dt\, a`, :math:`M a = f_0 - G v_{new} + \tau` is
        :math:`(M + dt\, G) a = (f_0 - G v) + \tau`: pass this force (at the current velocity
        ``v`` [m/s]) to the forward dynamics of the augmented-armature model.
        """
        return self.f0 - self.velocity_gain * np.asarray(v, dtype=float)


class PMSMActuator:
    """A bank of ``n`` identical PMSM actuators: current PI, inverter, q-axis winding.

    The input is the current reference ``i_ref`` [A] and the motor speed ``w`` [rad/s], both held
    over the step; the output is the step-mean electromagnetic slider force [N]. Position
    branches get ``i_ref`` from :class:`pusupu.controllers.PositionServo`; a force-controlled
    branch passes its own ``i_ref`` (e.g. ``(F* + PI(e)) / force_per_amp``).

    Two ways to advance:

    * explicit: :meth:`step` with the speed measured at the start of the step;
    * linearly implicit: :meth:`prepare` returns the force affine in the new slider
      velocity (:class:`ImplicitForce`); after the mechanics solved for it, :meth:`commit`
      advances the state with that velocity.

    Args:
        motor: Motor, inverter and screw parameters (paper Table 2).
        controller: Gains; only ``current_ki`` [V/A] and ``current_ti`` [s] are used.
        n: Number of actuators.

    Attributes:
        motor: The motor parameters.
        controller: The gains.
        n: Number of actuators.
    """

    def __init__(self, motor: MotorParams, controller: ControllerParams, n: int = 1):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise InputError(f"n: expected a positive number of actuators, got {n!r}")
        self.motor = motor
        self.controller = controller
        self.n = int(n)
        self._blocks: dict[float, ZOHBlock] = {}
        self._x = np.zeros((self.n, N_STATES))
        self._pending: tuple[float, np.ndarray, np.ndarray] | None = None

    @property
    def state(self) -> np.ndarray:
        """Copy of the electrical state, shape (n, 3): (z [A s], u [V], i [A]) per actuator."""
        return self._x.copy()

    @property
    def current(self) -> np.ndarray:
        """q-axis currents [A], shape (n,)."""
        return self._x[:, 2].copy()

    def set_state(self, state: np.ndarray) -> None:
        """Overwrite the electrical state, shape (n, 3): (z [A s], u [V], i [A]) per actuator.

        Raises:
            InputError: Wrong shape or NaN/inf.
        """
        x = np.array(state, dtype=float)
        if x.shape != (self.n, N_STATES) or not np.all(np.isfinite(x)):
            raise InputError(f"state: expected finite values of shape ({self.n}, {N_STATES}), "
                             f"got shape {x.shape}")
        self._x = x
        self._pending = None

    def reset(self) -> None:
        """Zero the currents, voltages and current-PI integrals."""
        self._x[:] = 0.0
        self._pending = None

    def preload(self, current: np.ndarray | float, w: np.ndarray | float = 0.0) -> None:
        """Set the equilibrium state that carries ``current`` [A] at motor speed ``w`` [rad/s].

        At equilibrium ``i = i_ref``, ``u = R i + K_e w`` and the PI integral supplies
        ``u / K_n``; a simulation that starts at rest under gravity starts here.
        """
        i = as_vector(current, self.n, "current [A]")
        w_ = as_vector(w, self.n, "w [rad/s]")
        m, c = self.motor, self.controller
        u = m.resistance * i + m.torque_constant * w_
        self._x[:, 0] = c.current_ti * u / (m.inverter_gain * c.current_ki)
        self._x[:, 1] = u
        self._x[:, 2] = i
        self._pending = None

    def block(self, dt: float) -> ZOHBlock:
        """The exact ZOH block for a step ``dt`` [s] (cached per step size)."""
        h = check_step(dt)
        blk = self._blocks.get(h)
        if blk is None:
            if len(self._blocks) > 64:  # variable-step callers: keep the cache bounded
                self._blocks.clear()
            blk = self._blocks[h] = zoh_block(self.motor, self.controller, h)
        return blk

    def step(self, i_ref: np.ndarray | float, w: np.ndarray | float,
             dt: float) -> ActuatorOutput:
        """Advance one step with ``i_ref`` [A] and motor speed ``w`` [rad/s] held; explicit.

        Args:
            i_ref: Current reference [A], shape (n,) or scalar.
            w: Motor speed [rad/s] (``screw_ratio`` x slider velocity), shape (n,) or scalar.
            dt: Step [s].

        Returns:
            The step-mean force and the end-of-step current and voltage.

        Raises:
            InputError: Wrong shape, NaN/inf, or a bad ``dt``.
        """
        i_ref = as_vector(i_ref, self.n, "i_ref [A]")
        w_ = as_vector(w, self.n, "w [rad/s]")
        return self._advance(self.block(dt), i_ref, w_)

    def prepare(self, i_ref: np.ndarray | float, dt: float,
                       current_per_velocity: np.ndarray | float = 0.0,
                       current_per_position: np.ndarray | float = 0.0) -> ImplicitForce:
        r"""Step-mean force affine in the new slider velocity; call :meth:`commit` next.

        The held inputs are taken at the end of the step: motor speed
        ``w = screw_ratio * v_new`` and current reference
        ``i_ref - current_per_velocity * v_new - current_per_position * dt * v_new``
        (the last term is a position loop acting on ``s_new = s + dt v_new``).

        Args:
            i_ref: Current reference at ``v_new = 0`` [A], shape (n,) or scalar.
            dt: Step [s].
            current_per_velocity: ``-d i_ref / d v_new`` from a speed loop [A s/m].
            current_per_position: ``-d i_ref / d s_new`` from a position loop [A/m].

        Returns:
            The affine force law; its ``damping`` includes the back-EMF.

        Raises:
            InputError: Wrong shape, NaN/inf, or a bad ``dt``.
        """
        i0 = as_vector(i_ref, self.n, "i_ref [A]")
        bv = as_vector(current_per_velocity, self.n, "current_per_velocity [A s/m]")
        bs = as_vector(current_per_position, self.n, "current_per_position [A/m]")
        return self._prepare(i0, bv, bs, self.block(dt))

    def _prepare(self, i0: np.ndarray, bv: np.ndarray, bs: np.ndarray,
                        blk: ZOHBlock) -> ImplicitForce:
        fpa, r = self.motor.force_per_amp, self.motor.screw_ratio
        per_iref = fpa * blk.lam[2, 0]  # [N/A]
        per_w = fpa * blk.lam[2, 1]  # [N s/rad], negative: back-EMF opposes the speed
        f0 = fpa * (self._x @ blk.psi[2]) + per_iref * i0
        damping = per_iref * bv - per_w * r
        stiffness = per_iref * bs
        self._pending = (blk.dt, i0, bv + blk.dt * bs)
        return ImplicitForce(f0=f0, damping=damping, stiffness=stiffness, dt=blk.dt)

    def commit(self, v_new: np.ndarray | float) -> ActuatorOutput:
        """Advance the step prepared by :meth:`prepare` with the new slider velocity.

        Args:
            v_new: New slider velocity [m/s] that the mechanics solved for, shape (n,).

        Returns:
            The step's output; ``force`` equals ``ImplicitForce.force(v_new)``.

        Raises:
            PusupuError: No :meth:`prepare` call is pending.
            InputError: Wrong shape or NaN/inf.
        """
        return self._commit(as_vector(v_new, self.n, "v_new [m/s]"))

    def _commit(self, v: np.ndarray) -> ActuatorOutput:
        if self._pending is None:
            raise PusupuError("PMSMActuator.commit() needs a preceding prepare() for "
                              "the same step")
        h, i0, b = self._pending
        self._pending = None
        return self._advance(self.block(h), i0 - b * v, self.motor.screw_ratio * v)

    def _advance(self, blk: ZOHBlock, i_ref: np.ndarray, w: np.ndarray) -> ActuatorOutput:
        u_in = np.column_stack((i_ref, w))
        mean_i = self._x @ blk.psi[2] + u_in @ blk.lam[2]
        self._x = self._x @ blk.phi.T + u_in @ blk.gamma.T
        self._pending = None
        return ActuatorOutput(force=self.motor.force_per_amp * mean_i, current=self._x[:, 2].copy(),
                              voltage=self._x[:, 1].copy(), current_reference=i_ref)
