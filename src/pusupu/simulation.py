r"""Closed-loop simulation of the force/position hybrid control on the Pinocchio plant.

The plant is Pinocchio's constrained forward dynamics of the URDF tree with its six spherical
loops closed (:class:`~pusupu.dynamics.PinocchioModel`, Baumgarte-stabilised), the reflected
rotor inertia of each servo, J (2 pi / lead)^2, in the slider joints' armature. Branches 1-5 are
cascaded PMSM position servos (:class:`~pusupu.controllers.ServoBank`); branch 6 is a PMSM driven
by the force controller (:class:`~pusupu.controllers.force.ForceController`), optionally through
a transport delay and a Smith predictor (paper Sect. 5).

One step of length dt (the control period; 1 ms by default) is linearly implicit
(``docs/actuators.md``): the servos and actuators give the step-mean slider force affine in the
new slider velocity, :math:`F = f_0 - G v^+`; adding :math:`dt\,G` to the slider armature and
applying :math:`f_0 - G v` makes Pinocchio's semi-implicit Euler step solve for :math:`v^+`
with the servo damping treated implicitly, which keeps the stiff speed loops (about 2e5 N s/m on
~80 kg) stable at a step the explicit coupling could not take. The linear electrical part is
integrated exactly (zero-order hold).

The "actual driving force" of a branch (what the paper reads in ADAMS and the Kane model calls
:math:`F_{qi}`) is the force the ball screw applies to the slider:
:math:`F_{screw} = F_{em} - J (2\pi/\mathrm{lead})^2 \ddot s`, with :math:`F_{em}` the step-mean
electromagnetic force and :math:`\ddot s = (v^+ - v)/dt` the slider's acceleration over the step.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import DivergenceError, InputError
from .robot import Robot
from .urdf import robot_fingerprint

CONTROLLERS = ("fuzzy-pi", "force-pi", "feedforward")
TRAJECTORIES = ("reference", "validation", "hold")
DELAY_INITIAL = ("hold", "zero")


@dataclass(frozen=True)
class SimulationSettings:
    """Options of one closed-loop run.

    Attributes:
        controller: ``"fuzzy-pi"`` (T–S model of F6 on the measured pose in the feedback, the
            paper's proposal), ``"force-pi"`` (measured branch-6 force in the feedback, the
            paper's "traditional PI"), or ``"feedforward"`` (no PI: the theoretical force only).
        dt: Control period and integration step [s].
        trajectory: ``"reference"``, ``"validation"`` or ``"hold"`` (rest at home).
        duration: Simulated time [s]; ``None`` means the trajectory's length.
        force_entry: Where the force PI enters: ``"feedforward"`` (corrects F6*) or ``"current"``.
        delay: Transport delay in the branch-6 command [s] (paper: 0.2 s), >= 0.
        delay_initial: What the delay line outputs before its first command arrives:
            ``"hold"`` (the static command: the robot was at rest before t = 0) or ``"zero"``
            (Simulink's Transport Delay default: no branch-6 force for the first tau seconds).
        smith: Wrap the force controller in a Smith predictor.
        smith_delay_ratio: Model delay / true delay of the predictor [-].
        smith_gain_ratio: Model gain / true gain of the predictor [-].
        delay_preview: Send the branch-6 feed-forward (F6*, and the inertia term) early by the
            (model) delay: the trajectory is planned, so its theoretical force is known ahead.
            With the Smith predictor the previewed F6* is also the PI's reference (the
            predictor makes the loop act on the undelayed force); without it the PI compares
            the current F6* with the delayed measurement. Beyond the paper; off by default.
        force_noise: Standard deviation of white noise on the measured branch-6 force that the
            force-PI feedback reads [N] (0: an ideal sensor). Seeded by ``seed``.
        seed: Seed of the sensor noise.
        excitation6: Optional step (time [s], amplitude [N]) added to the branch-6 command
            before the delay: an identification experiment for the Smith model.
        record_dt: Sampling period of the recorded result [s] (a multiple of dt).
        speed_feedforward: Feed the reference slider speed forward in branches 1-5.
        inertia_feedforward: Add branch 6's own rotor inertia times its reference slider
            acceleration, J (2 pi/lead)^2 s6'', to the branch-6 command, so that the screw (not
            the motor) delivers F6*. Off by default (the issue's i_ref6 = (F6* + PI)/k_f).
        max_closure_m: Divergence bound on the loop-closure residual [m].
        max_force_n: Divergence bound on any slider force [N].
        max_current_a: Divergence bound on any q-axis current [A].
    """

    controller: str = "fuzzy-pi"
    dt: float = 1e-3
    trajectory: str = "reference"
    duration: float | None = None
    force_entry: str = "feedforward"
    delay: float = 0.0
    delay_initial: str = "hold"
    smith: bool = False
    smith_delay_ratio: float = 1.0
    smith_gain_ratio: float = 1.0
    delay_preview: bool = False
    force_noise: float = 0.0
    seed: int = 0
    excitation6: tuple[float, float] | None = None
    record_dt: float = 0.005
    speed_feedforward: bool = False
    inertia_feedforward: bool = False
    max_closure_m: float = 1e-3
    max_force_n: float = 2.0e4
    max_current_a: float = 60.0

    def __post_init__(self) -> None:
        from .controllers.force import ENTRIES

        if self.controller not in CONTROLLERS:
            raise InputError(f"controller: expected one of {CONTROLLERS}, got "
                             f"{self.controller!r}")
        if self.trajectory not in TRAJECTORIES:
            raise InputError(f"trajectory: expected one of {TRAJECTORIES}, got "
                             f"{self.trajectory!r}")
        if self.excitation6 is not None and (len(self.excitation6) != 2 or not all(
                math.isfinite(x) for x in self.excitation6) or self.excitation6[0] < 0):
            raise InputError(f"excitation6: expected (time >= 0 [s], amplitude [N]), got "
                             f"{self.excitation6!r}")
        if self.force_entry not in ENTRIES:
            raise InputError(f"force_entry: expected one of {ENTRIES}, got {self.force_entry!r}")
        if self.delay_initial not in DELAY_INITIAL:
            raise InputError(f"delay_initial: expected one of {DELAY_INITIAL}, got "
                             f"{self.delay_initial!r}")
        for name in ("dt", "record_dt", "max_closure_m", "max_force_n", "max_current_a",
                     "smith_delay_ratio", "smith_gain_ratio"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"{name}: expected a finite number > 0, got {v!r}")
        if not (math.isfinite(self.force_noise) and self.force_noise >= 0):
            raise InputError(f"force_noise: expected a finite number >= 0 N, got "
                             f"{self.force_noise!r}")
        if not (math.isfinite(self.delay) and self.delay >= 0):
            raise InputError(f"delay: expected a finite number >= 0 s, got {self.delay!r}")
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise InputError(f"duration: expected a number > 0 s, got {self.duration!r}")
        ratio = self.record_dt / self.dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise InputError(f"record_dt ({self.record_dt} s) must be a multiple of dt "
                             f"({self.dt} s)")
        if self.smith and self.delay == 0:
            raise InputError("smith=True needs a delay > 0 (the predictor compensates a delay)")

    def to_dict(self) -> dict:
        """Plain dict (JSON-serialisable)."""
        return dataclasses.asdict(self)


_ARRAY_FIELDS = ("t", "pose_desired", "pose_actual", "slider_ref", "sliders", "forces_actual",
                 "forces_theory", "internal_direction", "command6", "currents",
                 "closure_residual")


@dataclass(frozen=True)
class SimulationResult:
    """Recorded signals of one run, sampled every ``settings.record_dt`` seconds.

    Attributes:
        t: Times of shape (M,) [s].
        pose_desired: Desired poses (M, 5) [m, rad].
        pose_actual: Platform poses of the plant (M, 5) [m, rad].
        slider_ref: Slider references from the inverse kinematics of the desired pose (M, 6)
            [m] (branch 6 is force controlled; its reference is only for comparison).
        sliders: Slider positions of the plant (M, 6) [m].
        forces_actual: Ball-screw forces on the sliders (M, 6) [N].
        forces_theory: Kane minimum-norm forces along the desired trajectory (M, 6) [N].
        internal_direction: Unit internal-force direction along the desired path (M, 6).
        command6: Branch-6 force command as it reaches the actuator (after the delay) (M,) [N].
        currents: q-axis currents (M, 6) [A].
        closure_residual: Largest loop-closure gap (M,) [m].
        settings: The run's settings.
        robot_fingerprint: :func:`robot_fingerprint` of the simulated robot.
        wall_s: Wall time of the run [s].
        completed: False when the run stopped on divergence (then ``error`` says why).
        error: The divergence message, or "".
    """

    t: np.ndarray
    pose_desired: np.ndarray = field(repr=False)
    pose_actual: np.ndarray = field(repr=False)
    slider_ref: np.ndarray = field(repr=False)
    sliders: np.ndarray = field(repr=False)
    forces_actual: np.ndarray = field(repr=False)
    forces_theory: np.ndarray = field(repr=False)
    internal_direction: np.ndarray = field(repr=False)
    command6: np.ndarray = field(repr=False)
    currents: np.ndarray = field(repr=False)
    closure_residual: np.ndarray = field(repr=False)
    settings: SimulationSettings = field(default_factory=SimulationSettings)
    robot_fingerprint: str = ""
    wall_s: float = 0.0
    completed: bool = True
    error: str = ""

    @property
    def realtime_factor(self) -> float:
        """Simulated time per wall time [-]."""
        sim = float(self.t[-1] - self.t[0]) + self.settings.record_dt if self.t.size else 0.0
        return sim / self.wall_s if self.wall_s > 0 else math.inf

    def save(self, path: str | Path) -> Path:
        """Write a lossless ``.npz`` (arrays bit-exact; settings as JSON)."""
        p = Path(path)
        if p.suffix != ".npz":
            p = p.with_suffix(".npz")
        p.parent.mkdir(parents=True, exist_ok=True)
        meta = {"settings": self.settings.to_dict(), "robot_fingerprint": self.robot_fingerprint,
                "wall_s": self.wall_s, "completed": self.completed, "error": self.error,
                "format": "pusupu.SimulationResult/1"}
        arrays = {k: getattr(self, k) for k in _ARRAY_FIELDS}
        # The viewer reads `pose` and `robot_fingerprint` directly.
        np.savez(p, meta=np.array(json.dumps(meta)), pose=self.pose_actual,
                 robot_fingerprint=np.array(self.robot_fingerprint), **arrays)
        return p

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Read a file written by :meth:`save`.

        Raises:
            InputError: Missing file, not a pusupu result, or a missing field (named).
        """
        p = Path(path)
        try:
            with np.load(p, allow_pickle=False) as z:
                if "meta" not in z:
                    raise InputError(f"{p}: not a pusupu simulation result (no 'meta' entry)")
                meta = json.loads(str(z["meta"]))
                missing = [k for k in _ARRAY_FIELDS if k not in z]
                if missing:
                    raise InputError(f"{p}: missing field(s) {missing}")
                arrays = {k: np.array(z[k]) for k in _ARRAY_FIELDS}
        except (OSError, ValueError) as exc:
            raise InputError(f"{p}: cannot read simulation result ({exc})") from exc
        raw = dict(meta["settings"])
        if raw.get("excitation6") is not None:
            raw["excitation6"] = tuple(raw["excitation6"])
        settings = SimulationSettings(**raw)
        return cls(**arrays, settings=settings, robot_fingerprint=meta["robot_fingerprint"],
                   wall_s=float(meta["wall_s"]), completed=bool(meta["completed"]),
                   error=str(meta["error"]))


class _Recorder:
    """Preallocated buffers for the recorded samples."""

    def __init__(self, m: int):
        self.k = 0
        self.t = np.empty(m)
        self.pose = np.empty((m, 5))
        self.sliders = np.empty((m, 6))
        self.forces = np.empty((m, 6))
        self.command6 = np.empty(m)
        self.currents = np.empty((m, 6))
        self.closure = np.empty(m)

    def add(self, t, pose, sliders, forces, cmd6, currents, closure) -> None:
        k = self.k
        self.t[k] = t
        self.pose[k] = pose
        self.sliders[k] = sliders
        self.forces[k] = forces
        self.command6[k] = cmd6
        self.currents[k] = currents
        self.closure[k] = closure
        self.k = k + 1


def _pose_from_middle(qm: np.ndarray) -> np.ndarray:
    """Scalar fast path of :func:`pusupu.kinematics.pose_from_middle_joints`."""
    th1, th2, d, th4, th5 = qm
    s1, c1, s2, c2 = math.sin(th1), math.cos(th1), math.sin(th2), math.cos(th2)
    b = th2 + th4
    sb, cb, s5, c5 = math.sin(b), math.cos(b), math.sin(th5), math.cos(th5)
    # Rx(th1) Ry(b) = [[cb, 0, sb], [s1 sb, c1, -s1 cb], [-c1 sb, s1, c1 cb]]; column 2 of
    # R = Rx(th1) Ry(b) Rx(th5) is that times (0, -s5, c5); alpha = atan2(-R12, R22),
    # beta = asin(R02).
    r02 = sb * c5
    r12 = -c1 * s5 - s1 * cb * c5
    r22 = c1 * cb * c5 - s1 * s5
    return np.array([-d * s2, d * s1 * c2, -d * c1 * c2, math.atan2(-r12, r22),
                     math.asin(max(-1.0, min(1.0, r02)))])


Feedback = Callable[[np.ndarray], float]


def simulate(robot: Robot, settings: SimulationSettings | None = None,
             branch6_model: Feedback | None = None, progress: bool = False, *,
             plant_robot: Robot | None = None) -> SimulationResult:
    """Run one closed-loop scenario.

    Args:
        robot: The robot.
        settings: Options (defaults: fuzzy-PI, 1 ms, the 7 s reference trajectory, no delay).
        branch6_model: For ``fuzzy-pi``: a function pose (5,) [m, rad] -> F6 estimate [N]
            (e.g. a fitted T–S model's ``predict``); ``None`` fits the default T–S model on the
            reference trajectory's theoretical forces.
        progress: Show a progress bar on a terminal (quiet when stderr is not a TTY).
        plant_robot: The robot the plant is built from, when it differs from the model the
            controllers use (a model error: same geometry, other masses or motor data);
            ``None`` means ``robot``. Theory, feed-forward, T–S and Smith models, preload and
            the servo check always use ``robot``.

    Returns:
        The recorded result.

    Raises:
        DivergenceError: A closure residual, force, current or NaN crossed its bound; the
            error names the time and the quantity and carries the partial result (``.partial``).
    """
    import pinocchio as pin

    from .actuation import ActuatorBank
    from .controllers.base import Controller
    from .controllers.delay import DelayLine
    from .controllers.force import ForceController, ForceGains, OffsetController
    from .controllers.smith_predictor import SmithPredictor
    from .dynamics import KaneModel, PinocchioModel
    from .trajectory import hold_spec, reference_spec, validation_spec

    s = SimulationSettings() if settings is None else settings
    wall0 = time.perf_counter()
    p = robot.params
    motor, gains = p.motor, p.controller
    # A linearly implicit step damps fast unstable modes it cannot resolve, so an unstable
    # servo could look stable here: check the continuous closed loop of one axis first.
    from .controllers.servo import closed_loop_poles

    axis_mass = motor.reflected_inertia + p.inertia.slider_mass + robot.total_mass / 6.0
    poles = closed_loop_poles(motor, gains, axis_mass)
    if np.max(poles.real) >= 0.0:
        worst = poles[np.argmax(poles.real)]
        raise DivergenceError(f"the position servo with these gains is unstable: closed-loop "
                              f"pole {worst:.4g} rad/s for a {axis_mass:.1f} kg axis (t = 0 s, "
                              f"before the run)", time=0.0, quantity="servo closed-loop poles")
    spec = {"reference": reference_spec, "validation": validation_spec,
            "hold": hold_spec}[s.trajectory](robot)
    duration = spec.duration if s.duration is None else s.duration
    dt = s.dt
    n_steps = int(round(duration / dt))
    every = int(round(s.record_dt / dt))

    # Desired motion, slider references and theoretical forces at every control instant.
    t_all = np.arange(n_steps + 1) * dt
    pose_d, vel_d, acc_d = spec.evaluate(t_all)
    ident = KaneModel(robot).inverse_dynamics(pose_d, vel_d, acc_d)
    F_theory = ident.forces
    mot_d = robot.motion(pose_d, vel_d, acc_d, check=False)
    s_ref, v_ref = mot_d.sliders, mot_d.sliders_dot
    inertia_ff = (motor.reflected_inertia * mot_d.sliders_ddot[:, 5] if s.inertia_feedforward
                  else np.zeros(n_steps + 1))

    feedback: Feedback | None = None
    if s.controller == "fuzzy-pi":
        source: object = branch6_model
        if source is None:
            from .identification.defaults import default_branch6_model

            source = default_branch6_model(robot)
        feedback = getattr(source, "predict", None) or source  # type: ignore[assignment]
        if not callable(feedback):
            raise InputError("branch6_model must be callable (pose (5,) -> F6 [N]) or have a "
                             "predict method")

    # Plant with the reflected rotor inertia on the slider joints.
    plant = robot if plant_robot is None else plant_robot
    if plant.params.geometry != p.geometry:
        raise InputError("plant_robot must have the same geometry as robot (only masses and "
                         "motor data may differ): the trajectory and sliders are the model's")
    pm = PinocchioModel(plant, slider_armature=plant.params.motor.reflected_inertia)
    model, data = pm.model, pm.data
    cms, cds = pm.constraint_models, pm.constraint_datas
    prox = pin.ProximalSettings(pm.settings.accuracy, pm.settings.mu, pm.settings.max_iter)
    pin.initConstraintDynamics(model, data, cms, cds)
    sv = np.asarray(pm.slider_v_indices)
    mid_q = np.array([model.joints[model.getJointId(n)].idx_q
                      for n in ("m_u1", "m_u2", "m_slide", "m_u4", "m_u5")])
    sq = np.array([model.joints[int(model.getJointId(f"slider_{i}"))].idx_q
                   for i in range(1, 7)])
    base_armature = model.armature.copy()
    m_rot = plant.params.motor.reflected_inertia
    m_rot_dt = m_rot / dt
    fpa = motor.force_per_amp
    # Every joint of the tree is 1-DoF revolute or prismatic, so integrate(q, dt v) = q + dt v.
    euclidean = model.nq == model.nv
    s_ref5 = np.ascontiguousarray(s_ref[:, :5])

    q0, v0, _ = pm.full_state(pose_d[:1])
    q, v = q0[0].copy(), v0[0].copy()
    F0 = F_theory[0].copy()  # at rest, so the static min-norm solution

    act = ActuatorBank(plant.params.motor, gains, dt)
    act.preload(F0, plant.params.motor, gains)
    arm = base_armature.copy()
    arm[sv] += act.armature  # the implicit servo terms: constant for a fixed step
    model.armature = arm
    gain_v = act.velocity_gain

    if s.controller == "feedforward":
        fgains = ForceGains(kp=0.0, ki=0.0)
    else:
        fgains = ForceGains(kp=gains.force_kp, ki=gains.force_ki)
    init_int = F0[5] if s.force_entry == "current" else 0.0
    force_ctl = ForceController(fgains, dt, entry=s.force_entry, initial_integral=init_int)
    u0 = F0[5]
    ctl: Controller
    if s.smith:
        from .controllers.smith_model import branch6_linear_model

        ghat = branch6_linear_model(robot, dt).scaled(s.smith_gain_ratio)
        ctl = SmithPredictor(OffsetController(force_ctl, u0), ghat,
                             s.smith_delay_ratio * s.delay, rounding="nearest")
        offset = u0
    else:
        ctl = force_ctl
        offset = 0.0
    line = DelayLine(s.delay, dt, initial=(u0 if s.delay_initial == "hold" else 0.0),
                     rounding="nearest") if s.delay > 0 else None

    # Feed-forward preview: index shift of the planned F6* (clamped at the end of the path).
    tau_m = s.smith_delay_ratio * s.delay if s.smith else s.delay
    n_prev = int(round(tau_m / dt)) if s.delay_preview else 0
    ahead = np.minimum(np.arange(n_steps + 1) + n_prev, n_steps)
    F6_ff = F_theory[ahead, 5] + inertia_ff[ahead]
    F6_ref = F_theory[ahead, 5] if (s.smith and s.delay_preview) else F_theory[:, 5]
    inertia_now = inertia_ff if n_prev == 0 else np.zeros_like(inertia_ff)
    noise = (np.random.default_rng(s.seed).normal(0.0, s.force_noise, n_steps + 1)
             if s.force_noise > 0 else np.zeros(n_steps + 1))
    excite = np.zeros(n_steps + 1)
    if s.excitation6 is not None:
        excite[t_all >= s.excitation6[0] - 1e-12] = s.excitation6[1]

    rec = _Recorder(n_steps // every + 1)
    F_screw = F0.copy()
    currents = F0 / fpa
    cmd_plant = u0
    tau = np.zeros(model.nv)

    cd_list = list(cds)

    def closure_gap() -> float:
        worst = 0.0
        for c in cd_list:
            g = c.c1Mc2.translation
            worst = max(worst, float(g @ g))
        return math.sqrt(worst)

    def partial(msg: str) -> SimulationResult:
        return _assemble(rec, pose_d, s_ref, F_theory, ident.internal_direction, every, s,
                         robot, time.perf_counter() - wall0, completed=False, error=msg)

    # The constraint datas hold the gap of the last solve; one solve at rest initialises them.
    pin.constraintDynamics(model, data, q, v, tau, cms, cds, prox)
    rec.add(0.0, _pose_from_middle(q[mid_q]), q[sq], F_screw, cmd_plant, currents, closure_gap())

    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=n_steps, desc=f"simulate {s.controller}", unit="step",
                   mininterval=0.25, leave=False)
    k = 0
    quiet = warnings.catch_warnings()
    quiet.__enter__()
    warnings.simplefilter("ignore", UserWarning)  # per-step clamping notices: summarised below
    try:
        for k in range(n_steps):
            k1 = k + 1
            sl, vs = q[sq], v[sv]
            # Branch 6: force controller (feedback measured at the start of the step).
            if feedback is not None:
                fb = float(feedback(_pose_from_middle(q[mid_q])))
            else:
                fb = F_screw[5] + noise[k]
            if n_prev:
                cmd = float(ctl.step(F6_ref[k1], fb, F6_ff[k1])) + offset
            else:
                cmd = float(ctl.step(F_theory[k1, 5], fb)) + offset + inertia_now[k1]
            cmd += excite[k1]
            cmd_plant = float(line.push(cmd)) if line is not None else cmd
            f0 = act.prepare(s_ref5[k1], sl[:5], cmd_plant,
                             v_ref[k1, :5] if s.speed_feedforward else None)
            tau[sv] = f0 - gain_v * vs
            a = pin.constraintDynamics(model, data, q, v, tau, cms, cds, prox)
            v = v + dt * a
            q = q + dt * v if euclidean else pin.integrate(model, q, dt * v)
            vs_new = v[sv]
            F_em, currents = act.commit(vs_new)
            F_screw = F_em - m_rot_dt * (vs_new - vs)
            fmax = float(np.abs(F_screw).max())
            if not math.isfinite(fmax):
                raise DivergenceError(f"non-finite state at t = {k1 * dt:.4f} s",
                                      time=k1 * dt, quantity="state")
            if fmax > s.max_force_n:
                i = int(np.argmax(np.abs(F_screw)))
                raise DivergenceError(f"slider force of branch {i + 1} reached {fmax:.4g} N "
                                      f"(bound {s.max_force_n:g} N) at t = {k1 * dt:.4f} s",
                                      time=k1 * dt, quantity=f"force[{i + 1}]")
            imax = float(np.abs(currents).max())
            if imax > s.max_current_a:
                i = int(np.argmax(np.abs(currents)))
                raise DivergenceError(f"current of branch {i + 1} reached {imax:.4g} A (bound "
                                      f"{s.max_current_a:g} A) at t = {k1 * dt:.4f} s",
                                      time=k1 * dt, quantity=f"current[{i + 1}]")
            if k1 % every == 0:
                if not np.isfinite(q).all():
                    raise DivergenceError(f"non-finite state at t = {k1 * dt:.4f} s",
                                          time=k1 * dt, quantity="state")
                gap = closure_gap()
                if gap > s.max_closure_m:
                    raise DivergenceError(f"loop-closure residual reached {gap:.3g} m (bound "
                                          f"{s.max_closure_m:g} m) at t = {k1 * dt:.4f} s",
                                          time=k1 * dt, quantity="closure_residual")
                rec.add(k1 * dt, _pose_from_middle(q[mid_q]), q[sq], F_screw, cmd_plant,
                        currents, gap)
                if bar is not None:
                    bar.update(every)
    except DivergenceError as exc:
        res = partial(str(exc))
        raise DivergenceError(str(exc), time=exc.time, quantity=exc.quantity,
                              partial=res) from None
    except Exception as exc:  # any other failure inside the loop: keep what was computed
        t_fail = (k + 1) * dt
        res = partial(f"{type(exc).__name__}: {exc}")
        raise DivergenceError(f"simulation failed at t = {t_fail:.4f} s: {exc}", time=t_fail,
                              quantity="exception", partial=res) from exc
    finally:
        quiet.__exit__(None, None, None)
        if bar is not None:
            bar.close()
    if feedback is not None:
        _summarise_extrapolation(feedback, rec.pose[:rec.k])
    return _assemble(rec, pose_d, s_ref, F_theory, ident.internal_direction, every, s, robot,
                     time.perf_counter() - wall0, completed=True, error="")


def _summarise_extrapolation(feedback: Feedback, poses: np.ndarray) -> None:
    """Re-issue, once, the T–S model's clamping warnings for the recorded measured poses."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            feedback(poses)  # a batch call, when the model supports it
        except Exception:  # noqa: BLE001 - a scalar-only callable: nothing to summarise
            return
    msgs = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
    if msgs:
        warnings.warn(f"fuzzy-PI feedback: the measured pose left the T-S model's training "
                      f"range during the run and was clamped ({msgs[0]})", UserWarning,
                      stacklevel=3)


def _assemble(rec: _Recorder, pose_d, s_ref, F_theory, n_dir, every: int,
              s: SimulationSettings, robot: Robot, wall: float, completed: bool,
              error: str) -> SimulationResult:
    m = rec.k
    idx = np.arange(m) * every
    return SimulationResult(
        t=rec.t[:m].copy(), pose_desired=pose_d[idx], pose_actual=rec.pose[:m].copy(),
        slider_ref=s_ref[idx], sliders=rec.sliders[:m].copy(),
        forces_actual=rec.forces[:m].copy(), forces_theory=F_theory[idx],
        internal_direction=n_dir[idx], command6=rec.command6[:m].copy(),
        currents=rec.currents[:m].copy(), closure_residual=rec.closure[:m].copy(), settings=s,
        robot_fingerprint=robot_fingerprint(robot), wall_s=wall, completed=completed,
        error=error)
