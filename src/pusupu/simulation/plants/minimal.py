r"""The plant in minimal coordinates: the platform pose and its rates, no constraint solver.

The mechanism has five degrees of freedom. With the pose :math:`x = (x, y, z, \alpha, \beta)`
as coordinates, the closures hold by construction: the sliders follow from the closed-form
inverse kinematics of the plant's own geometry (assembly errors included),
:math:`s = \mathrm{IK}(x)`, :math:`\dot s = J_s(x)\,\dot x`,
:math:`\ddot s = J_s \ddot x + \dot J_s \dot x`. Kane's equations (paper Eq. (31), here
:class:`~pusupu.dynamics.KaneModel` of the plant's robot) give the rest: their right-hand side
:math:`F'(x, \dot x, \ddot x)` is affine in :math:`\ddot x`, so

.. math:: M(x) = [F'(e_k) - F'(0)]_k, \qquad b(x, \dot x) = F'(x, \dot x, 0),

and :math:`J_s^T u = M \ddot x + b` for slider forces u. The slider armature :math:`a_i`
(reflected rotor inertia, the servos' implicit :math:`dt\,G_i` and, with friction, the slope
:math:`dt\,s_i(v)`), which the Pinocchio plant puts on the slider joints, enters as
:math:`J_s^T \mathrm{diag}(a) J_s` in M and :math:`J_s^T \mathrm{diag}(a) \dot J_s \dot x` in b;
a tool mass m at O_B as :math:`m I_3` on the position block of M and its weight in b
(:math:`E = \mathrm{diag}(1, 1, 1, 0, 0)`, :math:`g_E = (0, 0, g, 0, 0)`). One step solves

.. math:: \bigl(M + J_s^T A J_s + m E\bigr)\ddot x
   = J_s^T\bigl(f_0 - G \dot s + F_f(\dot s) - A \dot J_s \dot x\bigr) + J_P^T w - b - m\,g_E

and advances by semi-implicit Euler, :math:`\dot x^+ = \dot x + dt\,\ddot x`,
:math:`x^+ = x + dt\,\dot x^+`: the same linearly implicit discrete problem as
:class:`~pusupu.simulation.plants.PinocchioPlant` (``docs/simulation.md`` measures how the two
converge to each other with dt).

With ``integrator="rk4"`` the step is classical Runge-Kutta 4 of :math:`(x, \dot x)` under the
step's held inputs (zero-order hold of the controller's output): f0, G and the wrench w stay
constant while the slider force :math:`f_0 - G \dot s + F_f(\dot s)` and :math:`J_P^T(x) w`
are evaluated at each of the four stages, at the stage's own slider velocity (the servos'
velocity feedback is continuous in the plant). The implicit :math:`dt\,G` and
:math:`dt\,s(v)` leave the armature, which is the reflected rotor inertia alone. Explicit in
the servos' stiff damping, RK4 is stable while dt times the damping's fastest rate (the
largest eigenvalue of :math:`M^{-1} J_s^T G J_s`, about 1.9e3 1/s with the paper's drives)
stays below 2.785: up to 1.43 ms on the reference path (``docs/simulation.md``).

The compliant transmission is not the plant's: the loop's springs
(:class:`~pusupu.actuators.Transmission`) hand the plant slider forces :math:`f_0 - G_s v^+`
as for a rigid drive (Euler only: G_s is a discrete-time gain, no damping RK4 could hold
within the step). The compiled engine has the same plant
(``MinimalPlant`` in src/core/kane.cpp, the same operations on the same compiled Kane terms).

Failure: a pose whose inverse kinematics has no real solution (a leg out of reach, the
platform above the fixed frame) or a mass matrix that is not positive definite leaves the
state NaN, so the loop stops with its ``"state"`` divergence and keeps the samples so far;
:attr:`MinimalPlant.failure` says which.
"""

from __future__ import annotations

import numpy as np

from ...description.kinematics import middle_pose
from ...dynamics.kane import KaneModel
from ...errors import InputError
from ...options import PLANT_INTEGRATORS
from ..scenario import PlantSpec

#: Accelerations of the six Kane evaluations of one step: zero, then each unit task
#: acceleration (the columns of M) [m/s^2, rad/s^2].
_UNIT_ACCELERATIONS = np.vstack([np.zeros(5), np.eye(5)])


def _fmt(x: np.ndarray) -> str:
    """A pose on one line, for a failure message."""
    return "(" + ", ".join(f"{v:.6g}" for v in x) + ")"


class MinimalPlant:
    r"""The scenario's mechanism in minimal coordinates: :class:`~pusupu.simulation.plants.Plant`.

    Args:
        spec: The scenario's plant: its robot (geometry and inertias), initial state, slider
            indices, armature, friction and tool mass.
        damping: The servos' implicit slider damping G of shape (6,) [N s/m].
        dt: Control period [s].
        kane: Kane engine of the dynamics terms: ``"core"`` (the compiled transcription, two
            calls per step) or ``"numpy"`` (the reference twin, ~20x slower); they agree to
            round-off (``tests/test_kane_core.py``, ``tests/test_minimal_plant.py``).
        integrator: ``"euler"`` (semi-implicit Euler, the default) or ``"rk4"`` (classical
            Runge-Kutta 4 under the step's held slider-force law; four evaluations of the terms
            per step), :data:`pusupu.options.PLANT_INTEGRATORS`.

    Raises:
        InputError: An unknown integrator.

    Attributes:
        spec: The plant description.
        integrator: ``"euler"`` or ``"rk4"``.
        x: Platform pose (5,) [m, rad] of the current state.
        xd: Task rates (5,) [m/s, rad/s].
        failure: Why the state became NaN (``""`` while it is valid).
    """

    name = "minimal"

    def __init__(self, spec: PlantSpec, damping: np.ndarray, dt: float, kane: str = "core",
                 integrator: str = "euler"):
        if integrator not in PLANT_INTEGRATORS:
            raise InputError(f"integrator: expected one of {PLANT_INTEGRATORS}, got "
                             f"{integrator!r}")
        self.spec = spec
        self.integrator = integrator
        self._rk4 = integrator == "rk4"
        pm = spec.model
        self._kane = KaneModel(pm.robot, engine=kane)
        self._core = self._kane._core  # the compiled terms, or None for the numpy twin
        self._dt = dt
        self._damping = np.asarray(damping, dtype=float)
        self._sv = spec.slider_v
        assert spec.armature is not None
        self._base = spec.armature[self._sv].copy()  # rotor + dt G [kg]
        self._rotor = spec.rotor_inertia
        self._friction = spec.friction
        self._tool = float(spec.tool_mass)
        self._gravity = pm.robot.params.inertia.gravity
        # The initial pose: the middle branch's joints of q0 (the pose the scenario built q0
        # from, to round-off); the rates from the sliders' (J_s has full column rank).
        self._x0 = middle_pose(spec.q0[spec.middle_q])
        self._v0_sliders = spec.v0[self._sv].copy()
        self._pose_batch = np.empty((6, 5))
        self._vel_batch = np.empty((6, 5))
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the scenario's initial state (at rest for every built scenario)."""
        self.failure = ""
        self.x = self._x0.copy()
        self.xd = np.zeros(5)
        self._evaluate()
        if np.any(self._v0_sliders != 0.0):
            self.xd = np.linalg.lstsq(self._J, self._v0_sliders, rcond=None)[0]
            self._evaluate()

    def _evaluate(self) -> None:
        """Kinematics and Kane terms at (x, xd): sliders, J_s, Jdot_s xd, M and b."""
        if not self.x[2] < 0.0:  # the inverse kinematics needs the platform below O_A
            self._fail(f"pose {_fmt(self.x)}: the platform must hang below the fixed frame")
            return
        pose, vel = self._pose_batch, self._vel_batch
        pose[:] = self.x
        vel[:] = self.xd
        if self._core is not None:
            G, rhs = self._core.inverse_dynamics(pose, vel, _UNIT_ACCELERATIONS)[:2]
            s, sd, sdd = self._core.slider_motion(pose[:1], vel[:1], _UNIT_ACCELERATIONS[:1])
            self._s, self._sd, self._jd = s[0], sd[0], sdd[0]
        else:
            with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
                G, rhs, mot = self._kane.generalized_forces(pose, vel, _UNIT_ACCELERATIONS,
                                                            check=False)
            self._W = mot.W[0]                  # (3, 5) angular velocity per task rate
            self._s, self._sd = mot.sliders[0], mot.sliders_dot[0]
            self._jd = mot.sliders_ddot[0]      # Jdot_s xd (6,) [m/s^2]
        b = rhs[0]
        M = (rhs[1:] - b).T
        self._M = 0.5 * (M + M.T)  # symmetric to round-off; exactly so for the Cholesky
        self._b = b
        self._J = G[0].T                        # (6, 5) slider rates per task rate
        if not (np.isfinite(self._M).all() and np.isfinite(b).all()
                and np.isfinite(self._s).all() and np.isfinite(self._sd).all()):
            self._fail(f"pose {_fmt(self.x)}: the inverse kinematics has no real solution (a leg "
                       f"out of reach or singular)")

    def _wrench_forces(self, wrench: np.ndarray) -> np.ndarray:
        """Generalised forces J_P^T w (5,) of a platform wrench (6,) [N, N m] at the state."""
        if self._core is None:  # the force at O_B works on x, y, z; the moment through W
            out = self._W.T @ wrench[3:]
            out[:3] += wrench[:3]
            return out
        # Kane's F' with the wrench is F' without it minus J_P^T w.
        rhs = self._core.inverse_dynamics(self._pose_batch[:1], self._vel_batch[:1],
                                          _UNIT_ACCELERATIONS[:1], wrench[None, :3].copy(),
                                          wrench[None, 3:].copy())[1]
        return self._b - rhs[0]

    def _fail(self, why: str) -> None:
        self.failure = why
        nan = np.full(6, np.nan)
        self.x = np.full(5, np.nan)
        self.xd = np.full(5, np.nan)
        self._s, self._sd = nan, nan.copy()

    def sliders(self) -> np.ndarray:
        """Slider positions (6,) [m]: the inverse kinematics of the pose."""
        return self._s.copy()

    def slider_velocities(self) -> np.ndarray:
        """Slider velocities J_s(x) xd (6,) [m/s]."""
        return self._sd.copy()

    def pose(self) -> np.ndarray:
        """Platform pose (5,) [m, rad] as the middle branch's encoders read it: :attr:`x`.

        :class:`~pusupu.simulation.plants.PinocchioPlant` reads the middle branch's joints with
        :func:`~pusupu.description.kinematics.middle_pose`, the branch's exact forward
        kinematics. The middle branch has no assembly errors of its own (its base is O_A and
        its geometry nominal in every plant, :mod:`pusupu.description.assembly` errs the legs
        only), so that reading of the pose's joints is the pose itself, to round-off
        (``tests/test_minimal_plant.py``).
        """
        return self.x.copy()

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, armature: np.ndarray | None = None) -> np.ndarray:
        """The task-space mass matrix (5, 5) at the current pose [kg, kg m, kg m^2].

        Args:
            armature: Slider armature (6,) [kg] added as J_s^T diag(a) J_s; ``None``: the
                physical one (the reflected rotor inertia), without the servos' dt G.
        """
        a = np.full(6, self._rotor) if armature is None else np.asarray(armature, float)
        M = self._M + self._J.T @ (a[:, None] * self._J)
        M[:3, :3] += self._tool * np.eye(3)
        return M

    def bias(self, armature: np.ndarray | None = None) -> np.ndarray:
        r"""Coriolis, centrifugal and gravity forces (5,) at the current state [N, N m].

        Kane's :math:`F'` at zero task acceleration, plus :math:`J_s^T \mathrm{diag}(a)
        \dot J_s \dot x` of the slider armature and the tool's weight: the task-space
        equation reads ``mass_matrix(a) xdd + bias(a) = J_s^T u + J_P^T w``.

        Args:
            armature: Slider armature (6,) [kg]; ``None``: the reflected rotor inertia.
        """
        a = np.full(6, self._rotor) if armature is None else np.asarray(armature, float)
        h = self._b + self._J.T @ (a * self._jd)
        h[2] += self._tool * self._gravity
        return h

    def step(self, f0: np.ndarray, damping: np.ndarray | None = None,
             wrench: np.ndarray | None = None) -> None:
        """One control step under the slider forces ``f0 - G v`` (with friction, ``+ F_f(v)``).

        ``"euler"``: semi-implicit Euler, G and the friction's slope implicit through the
        armature. ``"rk4"``: classical Runge-Kutta 4 with f0, G and the wrench held over the
        step and the forces evaluated at each stage's slider velocity.

        Args:
            f0: Slider forces at zero new velocity (6,) [N].
            damping: This step's G (6,) [N s/m] when a drive saturated, else ``None`` (the
                G the plant was built with).
            wrench: Platform wrench (6,) [N, N m] at O_B in frame A, or ``None``.
        """
        if self.failure:
            return
        gain = self._damping if damping is None else damping
        if self._rk4:
            self._rk4_step(f0, gain, wrench)
            return
        dt, sd = self._dt, self._sd
        arm = self._base if damping is None else self._rotor + dt * damping
        force = f0 - gain * sd
        if self._friction is not None:  # linearly implicit: F_f(v) now, dt s(v) as armature
            ff, slope = self._friction.force_and_slope(sd)
            force = force + ff
            arm = arm + dt * slope
        xdd = self._acceleration(force, arm, wrench)
        if xdd is None:
            return
        self.xd = self.xd + dt * xdd
        self.x = self.x + dt * self.xd
        self._evaluate()

    def _rk4_step(self, f0: np.ndarray, gain: np.ndarray, wrench: np.ndarray | None) -> None:
        r"""Classical RK4 of :math:`(x, \dot x)` under the held law ``f0 - G s' + F_f(s')``.

        The armature is the physical one (the reflected rotor inertia): G and the friction act
        explicitly at each stage. Stages at 0, dt/2, dt/2, dt, then the weights 1, 2, 2, 1 / 6.
        """
        dt, x0, v0 = self._dt, self.x, self.xd
        arm = np.full(6, self._rotor)
        rates: list[np.ndarray] = []
        accelerations: list[np.ndarray] = []
        for h in (0.0, 0.5 * dt, 0.5 * dt, dt):
            if h:  # the stage's state from the previous stage's slopes
                self.x = x0 + h * rates[-1]
                self.xd = v0 + h * accelerations[-1]
                self._evaluate()
                if self.failure:
                    return
            force = f0 - gain * self._sd
            if self._friction is not None:
                force = force + self._friction.force(self._sd)
            xdd = self._acceleration(force, arm, wrench)
            if xdd is None:
                return
            rates.append(self.xd)
            accelerations.append(xdd)
        (d1, d2, d3, d4), (a1, a2, a3, a4) = rates, accelerations
        self.x = x0 + (dt / 6.0) * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
        self.xd = v0 + (dt / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        self._evaluate()

    def _acceleration(self, force: np.ndarray, arm: np.ndarray,
                      wrench: np.ndarray | None) -> np.ndarray | None:
        """The task accelerations x'' (5,) [m/s^2, rad/s^2] at the evaluated state.

        Args:
            force: Slider forces (6,) [N].
            arm: Slider armature (6,) [kg].
            wrench: Platform wrench (6,) [N, N m], or ``None``.

        Returns:
            x'' under the slider forces, or ``None`` after failing on a mass matrix that is
            not positive definite.
        """
        rhs = self._J.T @ force - self.bias(arm)
        if wrench is not None:
            rhs += self._wrench_forces(wrench)
        try:
            c = np.linalg.cholesky(self.mass_matrix(arm))
        except np.linalg.LinAlgError:
            self._fail(f"pose {_fmt(self.x)}: the mass matrix is not positive definite")
            return None
        return np.linalg.solve(c.T, np.linalg.solve(c, rhs))

    def closure_gap(self) -> float:
        """0 [m]: in minimal coordinates the six loops are closed by construction."""
        return 0.0

    def finite(self) -> bool:
        """Whether the state is finite (false after an inverse-kinematics or mass failure)."""
        return not self.failure and bool(np.isfinite(self.x).all()
                                         and np.isfinite(self.xd).all())

    def close(self) -> None:
        """Nothing to undo: the plant writes no shared object."""
