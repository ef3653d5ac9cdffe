r"""Build one closed-loop scenario: everything an engine needs, as plain arrays and small values.

:func:`build_scenario` turns (robot, settings, plant robot, branch-6 model) into a
:class:`Scenario`: the Pinocchio plant with its armature, the exact-ZOH actuator matrices, the
force-loop gains, the delay line and Smith predictor, the T–S rule tables, the pre-drawn sensor
noise and every desired signal at every control instant. An engine
(:mod:`pusupu.simulation.engines`) only runs it, so the Python reference engine and the compiled
engine run the same numbers (see ``docs/core.md``).

The plant is Pinocchio's constrained forward dynamics of the URDF tree with its six spherical
loops closed (:class:`~pusupu.dynamics.PinocchioModel`, Baumgarte-stabilised), the reflected
rotor inertia of each servo, J (2 pi / lead)^2, in the slider joints' armature. Branches 1-5 are
cascaded PMSM position servos; branch 6 is a PMSM driven by the force controller
(:class:`~pusupu.controllers.ForceController`), optionally through a transport delay and a
Smith predictor (paper Sect. 5).

One step of length dt is linearly implicit (``docs/actuators.md``): the servos and actuators give
the step-mean slider force affine in the new slider velocity, :math:`F = f_0 - G v^+`; adding
:math:`dt\,G` to the slider armature and applying :math:`f_0 - G v` makes Pinocchio's
semi-implicit Euler step solve for :math:`v^+` with the servo damping treated implicitly. The
linear electrical part is integrated exactly (zero-order hold).

The "actual driving force" of a branch (what the paper reads in ADAMS and the Kane model calls
:math:`F_{qi}`) is the force the ball screw applies to the slider:
:math:`F_{screw} = F_{em} - J (2\pi/\mathrm{lead})^2 \ddot s`, with :math:`F_{em}` the step-mean
electromagnetic force and :math:`\ddot s = (v^+ - v)/dt` the slider's acceleration over the step.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..actuators import BankMatrices, BankState, SensorSpec, TransmissionSpec
from ..controllers.delay import delay_samples
from ..controllers.servo import closed_loop_poles
from ..controllers.smith_model import branch6_linear_model
from ..description.assembly import AssemblyErrors
from ..description.robot import Robot
from ..description.trajectory_file import desired_path, max_slider_speed
from ..description.urdf import robot_fingerprint
from ..dynamics import PinocchioModel, SliderFriction
from ..errors import DivergenceError, InputError, SettingError
from ..force_models import default_branch6_model
from ..identification import TSFuzzyModel
from ..identification.rule_tables import RuleTables
from ..options import ALL_POSITION_CONTROLLERS
from ..validation import require_memory
from ..wrench_file import read_wrench
from .desired_motion import desired_motion
from .settings import SimulationSettings, as_settings

#: Peak memory of :func:`build_scenario` per control step [bytes]: 3.55 kB measured with
#: tracemalloc on 2000- and 4000-step builds (2026-12-15), mostly the batched Kane inverse
#: dynamics over every control instant; rounded up.
PEAK_BYTES_PER_STEP = 4000

#: A branch-6 feedback model: pose (5,) [m, rad] -> F6 estimate [N].
Feedback = Callable[[np.ndarray], float]


@dataclass(frozen=True, eq=False)
class PlantSpec:
    r"""The simulated mechanism, as the plants (:mod:`pusupu.simulation.plants`) are built from it.

    Attributes:
        model: The Pinocchio closed-loop model; its slider armature is the reflected rotor
            inertia plus the servos' implicit :math:`dt\\,G` (constant for a fixed step).
        q0: Initial tree positions (nq,) (closed, at the first desired pose).
        v0: Initial tree velocities (nv,).
        slider_q: q indices of the six slider joints, int (6,).
        slider_v: v indices of the six slider joints, int (6,).
        middle_q: q indices of the middle branch's joints (theta1, theta2, d, theta4,
            theta5), int (5,): the platform measurement.
        rotor_inertia: Reflected rotor inertia J (2 pi / lead)^2 of the plant's motors in the
            slider armature [kg] (0 with a compliant transmission: the rotor is then the
            transmission's own state, :class:`~pusupu.actuators.TransmissionSpec`).
        friction: The sliders' friction, or ``None`` (frictionless). When present, each step
            applies ``F_f(v)`` at the start velocity and sets the slider armature to
            ``armature + dt s(v)`` for that step (:mod:`pusupu.dynamics.friction`).
        armature: The model's armature without friction (nv,) [kg] (rotor + servos' dt G).
        tool_mass: Point mass carried at the platform origin [kg], in ``model``'s platform
            body already (0 for none).
    """

    model: PinocchioModel
    q0: np.ndarray
    v0: np.ndarray
    slider_q: np.ndarray
    slider_v: np.ndarray
    middle_q: np.ndarray
    rotor_inertia: float
    friction: SliderFriction | None = None
    armature: np.ndarray | None = None
    tool_mass: float = 0.0


@dataclass(frozen=True)
class ForceLaw:
    """The branch-6 force PI (:class:`~pusupu.controllers.ForceController`).

    Attributes:
        kp: Proportional gain [-] (0 for the feed-forward-only controller).
        ki: Integral gain [1/s].
        entry: ``"feedforward"`` (corrects F6*) or ``"current"`` (the PI is the command).
        initial_integral: Initial PI integral [N].
    """

    kp: float
    ki: float
    entry: str
    initial_integral: float


@dataclass(frozen=True, eq=False)
class SmithModel:
    r"""The Smith predictor around the force PI, in deviation variables about ``offset``.

    Attributes:
        a: Model state matrix (n, n) of the delay-free branch-6 model at dt.
        b: Model input matrix (n, 1).
        c: Model output matrix (1, n) (gain mismatch included).
        delay_samples: Model delay in samples.
        offset: Operating-point command the PI output is measured from [N].
        error_filter: Time constant of the low-pass on the model error [s] (0: the plain
            predictor).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    delay_samples: int
    offset: float
    error_filter: float = 0.0


@dataclass(frozen=True)
class DelaySpec:
    """A transport delay in branch 6 (the command, or the feedback).

    Attributes:
        samples: Delay in control periods.
        initial: Output before the first command arrives [N].
    """

    samples: int
    initial: float


@dataclass(frozen=True, eq=False)
class InternalForceLaw:
    r"""The internal-force PI of the ``internal-force`` controller (all six sliders servoed).

    At control instant k1 the PI compares the reference with the internal component
    :math:`n_k \cdot F` of the six slider forces of the last step (six ideal slider force
    sensors) and adds :math:`\lambda\,n_k` to the six servos' force commands, :math:`\lambda`
    its output: a force along n, which the mechanism balances internally, so it cannot move the
    platform of the rigid mechanism.

    Attributes:
        kp: Proportional gain [-].
        ki: Integral gain [1/s].
        reference: Internal-force reference :math:`n \cdot F^*` per control instant
            (n_steps + 1,) [N] (that of the Kane min-norm forces: zero to round-off).
        direction: Unit internal-force direction n of the nominal model along the desired path
            per control instant (n_steps + 1, 6).
    """

    kp: float
    ki: float
    reference: np.ndarray
    direction: np.ndarray


@dataclass(frozen=True, eq=False)
class Branch6:
    """The force-controlled branch: law, predictor, delay, feedback and its signals.

    The command at control instant k (k = 1..n_steps) is
    ``((law(reference[k], fb, feedforward[k]) + offset) + inertia[k]) + excitation[k]``
    (through the Smith predictor when there is one), then the delay line. The PI's reference,
    feedback and feed-forward are :meth:`law_inputs`: the T–S model on the measured pose is
    the feedback (``reading == "model-feedback"``: the paper's Fig. 4 read literally) or the
    reference (``"model-reference"``, the sensor's reading then fed back); without a model
    (force-PI, feed-forward) the sensor's reading of the last screw force is the feedback. All
    are read at the start of the step.

    Attributes:
        law: The force PI.
        smith: The Smith predictor, or ``None``.
        delay: The transport delay, or ``None``.
        feedback: ``"model"`` (the model's estimate is fed back) or ``"measured"`` (the
            force sensor's reading is).
        tables: T–S tables of the feedback model, when it is a :class:`TSFuzzyModel`.
        model_fn: The feedback model as a callable (any ``pose -> F6``); ``None`` for
            ``"measured"``.
        reference: PI reference F6* per control instant (n_steps + 1,) [N].
        feedforward: PI feed-forward per instant (n_steps + 1,) [N], or ``None`` (it is
            then the reference).
        offset: Added to the PI (or predictor) output [N] (the operating point with Smith).
        inertia: Added after the PI: branch 6's own rotor-inertia force (n_steps + 1,) [N].
        excitation: Added last: the identification step (n_steps + 1,) [N].
        noise: Force-sensor noise on the measured feedback (n_steps + 1,) [N].
        sensor: The force sensor's low-pass, bias and quantisation.
        feedback_delay: A transport delay on the PI's feedback (``delay_channel =
            "measurement"``), or ``None``; ``delay`` is then ``None``.
        reading: ``"model-feedback"`` or ``"model-reference"`` (with a model only; see above).
    """

    law: ForceLaw
    smith: SmithModel | None
    delay: DelaySpec | None
    feedback: str
    tables: RuleTables | None
    model_fn: Feedback | None
    reference: np.ndarray
    feedforward: np.ndarray | None
    offset: float
    inertia: np.ndarray
    excitation: np.ndarray
    noise: np.ndarray
    sensor: SensorSpec = SensorSpec()
    reading: str = "model-feedback"
    feedback_delay: DelaySpec | None = None

    def law_inputs(self, k1: int, estimate: float | None,
                   measured: float | None) -> tuple[float, float, float | None]:
        """The PI's (reference, feedback, feed-forward) at control instant k1 [N].

        Args:
            k1: Control instant (1..n_steps) the command is for.
            estimate: The model's F6 estimate on the measured pose, or ``None`` without one.
            measured: The force sensor's reading, or ``None`` when it is not read (the model
                is the feedback).

        Returns:
            The reference, the feedback, and the feed-forward (``None``: the reference is fed
            forward, :meth:`~pusupu.controllers.ForceController.step`'s default).
        """
        ff = None if self.feedforward is None else self.feedforward[k1]
        if estimate is None:  # force-PI, feed-forward only
            return self.reference[k1], measured, ff  # type: ignore[return-value]
        if self.reading == "model-reference":  # Fig. 4 reading (b)
            return estimate, measured, ff  # type: ignore[return-value]
        return self.reference[k1], estimate, ff  # reading (a), the default


@dataclass(frozen=True, eq=False)
class Scenario:
    """One closed-loop run, ready for an engine.

    Arrays indexed by control instant k = 0..n_steps (t = k dt) have n_steps + 1 rows.

    Attributes:
        settings: The run's settings.
        robot_fingerprint: Fingerprint of the model robot (recorded in the result).
        dt: Control period and step [s].
        n_steps: Number of steps.
        record_every: Steps between recorded samples.
        plant: The mechanism.
        actuators: Exact-ZOH servo/actuator coefficients.
        actuator_state: Initial servo/actuator state (holding ``initial_forces`` at rest).
        initial_forces: Static min-norm forces at the first pose (6,) [N].
        slider_ref: Slider references of the position-servoed branches (n_steps + 1, P) [m],
            P = ``actuators.position_branches`` (5 for the paper's hybrid schemes, 6 for the
            all-position controllers).
        speed_ref: Reference slider speeds (n_steps + 1, P) [m/s] for the speed
            feed-forward, or ``None``.
        branch6: The force-controlled branch (not run when all six sliders are servoed).
        internal: The internal-force PI of the ``internal-force`` controller, or ``None``.
        transmission: The compliant ball-screw transmissions, or ``None`` (rigid).
        wrench: External wrench on the platform per control instant (n_steps + 1, 6) [N, N m]
            (force at O_B, moment about O_B, frame A; held over the step it starts), or
            ``None``. The plant's only: theory and controllers do not see it.
        max_closure_m: Divergence bound on the loop-closure gap [m].
        max_force_n: Divergence bound on any screw force [N].
        max_current_a: Divergence bound on any q-axis current [A].
        pose_desired: Desired poses (n_steps + 1, 5) [m, rad].
        slider_ref_all: Inverse-kinematics slider positions of the desired poses
            (n_steps + 1, 6) [m].
        forces_theory: Kane min-norm forces along the desired path (n_steps + 1, 6) [N].
        internal_direction: Unit internal-force direction (n_steps + 1, 6).
        record_feedback: Also record the Smith predictor's feedback y_fb and model output
            (:attr:`~pusupu.simulation.recording.EngineOutput.feedback`); needs a predictor.
    """

    settings: SimulationSettings
    robot_fingerprint: str
    dt: float
    n_steps: int
    record_every: int
    plant: PlantSpec
    actuators: BankMatrices
    actuator_state: BankState
    initial_forces: np.ndarray
    slider_ref: np.ndarray
    speed_ref: np.ndarray | None
    branch6: Branch6
    internal: InternalForceLaw | None
    transmission: TransmissionSpec | None
    wrench: np.ndarray | None
    max_closure_m: float
    max_force_n: float
    max_current_a: float
    pose_desired: np.ndarray
    slider_ref_all: np.ndarray
    forces_theory: np.ndarray
    internal_direction: np.ndarray
    record_feedback: bool = False

    def __post_init__(self) -> None:
        if self.record_feedback and self.branch6.smith is None:
            raise InputError("record_feedback: the scenario has no Smith predictor (smith = "
                             "false); without one the PI's feedback is the measurement itself")

    @property
    def n_records(self) -> int:
        """Number of recorded samples of a completed run (t = 0 included)."""
        return self.n_steps // self.record_every + 1


#: The exact-ZOH matrices of a (motor, gains, dt), computed once (a matrix exponential per
#: call otherwise); BankMatrices is frozen and no engine writes its arrays.
_bank_matrices = functools.lru_cache(maxsize=16)(BankMatrices.from_params)


#: The servo's poles per (motor, gains, axis mass): an eigenvalue problem per build otherwise
#: (the parameters are frozen; the poles array is only read).
_servo_poles = functools.lru_cache(maxsize=16)(closed_loop_poles)


def _check_servo(robot: Robot) -> None:
    """Raise when the position servo's continuous closed loop is unstable.

    A linearly implicit step damps fast unstable modes it cannot resolve, so an unstable servo
    could look stable in the simulation: check one axis first.
    """
    p = robot.params
    axis_mass = p.motor.reflected_inertia + p.inertia.slider_mass + robot.total_mass / 6.0
    poles = _servo_poles(p.motor, p.controller, axis_mass)
    if np.max(poles.real) >= 0.0:
        worst = poles[np.argmax(poles.real)]
        raise DivergenceError(f"the position servo with these gains is unstable: closed-loop "
                              f"pole {worst:.4g} rad/s for a {axis_mass:.1f} kg axis (t = 0 s, "
                              f"before the run)", time=0.0, quantity="servo closed-loop poles")


def _check_speed(robot: Robot, v_ref: np.ndarray, dt: float, s: SimulationSettings) -> None:
    """Refuse a desired path whose sliders outrun the motors (:func:`max_slider_speed`)."""
    limit = max_slider_speed(robot)
    speed = np.abs(v_ref)
    if speed.max() > limit:
        k = int(np.argmax(speed.max(axis=1)))
        legs = [int(j) + 1 for j in np.flatnonzero(speed[k] > limit)]
        raise SettingError("speed_scale", f"{s.speed_scale:g} makes slider(s) {legs} of "
                           f"trajectory {s.trajectory!r} reach {speed[k].max():.3f} m/s at "
                           f"t = {k * dt:.4f} s, faster than the limit {limit:.3f} m/s")


def step_count(duration: float, s: SimulationSettings) -> int:
    """Control steps of a run of ``duration`` seconds, checked before anything is allocated.

    Raises:
        SettingError: Fewer steps than one recording period (nothing after t = 0 would be
            recorded), or more than the memory available can hold (the message gives both).
    """
    n_steps = int(round(duration / s.dt))
    every = int(round(s.record_dt / s.dt))
    if n_steps < max(every, 1):
        raise SettingError("duration", f"{duration:g} s is {n_steps} step(s) of dt = "
                           f"{s.dt:g} s, shorter than one recording period (record_dt = "
                           f"{s.record_dt:g} s): the run would record nothing after t = 0")
    require_memory(n_steps + 1, PEAK_BYTES_PER_STEP, "duration",
                   f"control steps ({duration:g} s at dt = {s.dt:g} s)",
                   "use a larger dt or a shorter duration")
    return n_steps


def _feedback_model(robot: Robot, source: object) -> tuple[RuleTables | None, Feedback]:
    """The fuzzy-PI feedback: tables when it is a T–S model, and the callable in any case."""
    model = default_branch6_model(robot) if source is None else source
    tables = RuleTables.from_model(model) if isinstance(model, TSFuzzyModel) else None
    fn = getattr(model, "predict", None) or model
    if not callable(fn):
        raise InputError("branch6_model must be callable (pose (5,) -> F6 [N]) or have a "
                         "predict method")
    return tables, fn


def _plant_robot(plant: Robot, s: SimulationSettings) -> Robot:
    """The plant robot: the settings' plant-only mass scales and random assembly errors."""
    if s.plant_link_mass_scale != 1.0 or s.plant_platform_mass_scale != 1.0:
        i = plant.params.inertia
        i = dataclasses.replace(i, link_mass=i.link_mass * s.plant_link_mass_scale,
                                platform_mass=i.platform_mass * s.plant_platform_mass_scale)
        plant = Robot.from_params(dataclasses.replace(plant.params, inertia=i))
    if s.assembly_error is None:
        return plant
    size, seed = s.assembly_error
    return plant.with_assembly_errors(
        AssemblyErrors.random(size, seed, plant.params.geometry.rail_radius))


def _plant(plant_robot: Robot, matrices: BankMatrices, pose0: np.ndarray,
           friction: SliderFriction | None, tool_mass: float = 0.0,
           transmission: TransmissionSpec | None = None) -> PlantSpec:
    rotor = plant_robot.params.motor.reflected_inertia if transmission is None else 0.0
    pm = PinocchioModel(plant_robot, slider_armature=rotor)
    if tool_mass > 0.0:
        pm.add_platform_point_mass(tool_mass)
    # The servos' implicit terms as armature, constant for a fixed step (the friction's slope
    # is added per step by the engines); through a compliant transmission, the slider's G_s.
    if transmission is None:
        pm.set_armature(pm.slider_armature + matrices.armature)
    else:
        pm.set_armature(matrices.dt * transmission.slider_gain(matrices.velocity_gain))
    m = pm.model
    middle = ("m_u1", "m_u2", "m_slide", "m_u4", "m_u5")
    q0, v0, _ = pm.full_state(pose0[None])
    return PlantSpec(model=pm, q0=q0[0].copy(), v0=v0[0].copy(),
                 slider_q=np.array([m.joints[m.getJointId(f"slider_{i}")].idx_q
                                    for i in range(1, 7)]),
                 slider_v=np.asarray(pm.slider_v_indices).copy(),
                 middle_q=np.array([m.joints[m.getJointId(n)].idx_q for n in middle]),
                 rotor_inertia=rotor, friction=friction,
                 armature=np.array(m.armature, dtype=float), tool_mass=tool_mass)


def _wrench(s: SimulationSettings, t: np.ndarray) -> np.ndarray | None:
    """The platform wrench at the control instants t (M,) [s]: (M, 6), or ``None``."""
    if s.wrench is None and s.wrench_file is None:
        return None
    w = np.zeros((t.size, 6))
    if s.wrench is not None:
        w += np.asarray(s.wrench, dtype=float)
    if s.wrench_file is not None:
        w += read_wrench(s.wrench_file).evaluate(t)
    return w


def _booked_theory(robot: Robot, forces: np.ndarray, direction: np.ndarray,
                   slider_acc: np.ndarray, s: SimulationSettings) -> np.ndarray:
    """The theory forces F* as the settings book them (H1b of docs/calibration.md) [N].

    Kane's minimum-norm forces ``forces`` (n, 6) [N], plus ``theory_rotor_share`` times the
    reflected rotor inertia [kg] times the sliders' desired accelerations ``slider_acc``
    [m/s^2], minus ``theory_slider_weight_share`` times the slider weight m_H g [N] (the rails
    are vertical, forces positive up), plus ``theory_internal_force`` [N] times the unit
    internal-force direction ``direction`` (n, 6). The same array when all three are 0.
    """
    if (s.theory_rotor_share == 0.0 and s.theory_slider_weight_share == 0.0
            and s.theory_internal_force == 0.0):
        return forces
    p = robot.params
    weight = p.inertia.slider_mass * p.inertia.gravity
    return (forces + s.theory_rotor_share * p.motor.reflected_inertia * slider_acc
            - s.theory_slider_weight_share * weight + s.theory_internal_force * direction)


def build_scenario(robot: Robot, settings: SimulationSettings | None = None,
                   branch6_model: Feedback | TSFuzzyModel | None = None, *,
                   plant_robot: Robot | None = None) -> Scenario:
    """Turn a robot and settings into a scenario an engine can run.

    Args:
        robot: The robot the controllers, theory, feed-forward and models use.
        settings: Options (defaults: fuzzy-PI, 1 ms, the 7 s reference trajectory).
        branch6_model: For ``fuzzy-pi``: a T–S model (evaluated from its tables) or any
            callable pose (5,) [m, rad] -> F6 [N]; ``None`` fits the default T–S model.
        plant_robot: The robot the plant is built from when it differs from ``robot`` (other
            masses, motor data, or geometry: assembly errors, :mod:`pusupu.description.assembly`);
            ``None``
            means ``robot``. The plant is built from its own geometry and starts at rest with
            sliders 1-5 at the model's references of the first desired pose, at the pose its
            closures then take (``docs/assembly_errors.md``). ``settings.assembly_error``
            (size, seed) replaces its assembly errors by a seeded draw.

    Returns:
        The scenario.

    Raises:
        InputError: A robot that is not a Robot, or an unusable feedback model.
        AssemblyError: The plant's closures cannot be assembled at the first pose (a
            ParameterError naming the legs and by how much).
        SettingError: ``settings`` is not a :class:`SimulationSettings`, or the run is shorter
            than one recording period or too long for the memory available.
        DivergenceError: The position servo is unstable with these gains.
    """
    s = as_settings(settings)
    for name, r in (("robot", robot), ("plant_robot", plant_robot)):
        if r is not None and not isinstance(r, Robot):
            raise InputError(f"{name}: expected a pusupu Robot (load_robot()), got "
                             f"{type(r).__name__}")
    p = robot.params
    motor, gains = p.motor, p.controller
    _check_servo(robot)
    spec = desired_path(robot, s.trajectory, s.speed_scale, s.amplitude_scale)
    duration = spec.duration if s.duration is None else s.duration
    dt = s.dt
    n_steps = step_count(duration, s)
    every = int(round(s.record_dt / dt))

    # Desired motion, slider references and theoretical forces at every control instant
    # (computed once per robot, shipped path and time grid; read-only arrays).
    t_all = np.arange(n_steps + 1) * dt
    motion = desired_motion(robot, spec, s.trajectory, s.speed_scale, s.amplitude_scale, dt,
                            n_steps)
    pose_d = motion.pose
    F_theory, n_theory = motion.forces, motion.internal_direction
    s_ref, v_ref, a_ref = motion.sliders, motion.slider_rates, motion.slider_accelerations
    F_theory = _booked_theory(robot, F_theory, n_theory, a_ref, s)
    _check_speed(robot, v_ref, dt, s)
    inertia_ff = (motor.reflected_inertia * a_ref[:, 5] if s.inertia_feedforward
                  else np.zeros(n_steps + 1))

    tables: RuleTables | None = None
    model_fn: Feedback | None = None
    if s.controller == "fuzzy-pi":
        tables, model_fn = _feedback_model(robot, branch6_model)

    plant_r = _plant_robot(robot if plant_robot is None else plant_robot, s)
    # An errored plant starts at rest where the nominal controller puts it: sliders 1-5 at the
    # model's references of the first desired pose, the pose its own closures then take.
    pose0 = (pose_d[0] if plant_r.same_geometry(robot)
             else plant_r.assembled_pose(s_ref[0, :5], pose_d[0]))
    servoed = 6 if s.controller in ALL_POSITION_CONTROLLERS else 5
    matrices = _bank_matrices(plant_r.params.motor, gains, dt, servoed, s.saturation)
    F0 = F_theory[0].copy()  # at rest, so the static min-norm solution
    state0 = BankState.at_rest(F0, plant_r.params.motor, gains, servoed)
    internal = None
    if s.controller == "internal-force":
        n_dir = n_theory
        internal = InternalForceLaw(kp=s.internal_kp, ki=s.internal_ki,
                                    reference=np.einsum("nk,nk->n", F_theory, n_dir),
                                    direction=n_dir)

    kp, ki = (0.0, 0.0) if s.controller == "feedforward" else (gains.force_kp, gains.force_ki)
    if s.force_gain_scale != 1.0:
        kp, ki = kp * s.force_gain_scale, ki * s.force_gain_scale
    law = ForceLaw(kp=kp, ki=ki, entry=s.force_entry,
                   initial_integral=F0[5] if s.force_entry == "current" else 0.0)
    u0 = float(F0[5])
    smith = None
    if s.smith:
        ghat = branch6_linear_model(robot, dt).scaled(s.smith_gain_ratio)
        smith = SmithModel(a=ghat.a, b=ghat.b, c=ghat.c,
                           delay_samples=delay_samples(s.smith_delay_ratio * s.delay, dt,
                                                       "nearest"), offset=u0,
                           error_filter=s.smith_filter)
    delay = (DelaySpec(samples=delay_samples(s.delay, dt, "nearest"),
                       initial=u0 if s.delay_initial == "hold" else 0.0)
             if s.delay > 0 else None)
    feedback_delay = None
    if s.delay_channel == "measurement":  # the feedback, not the command, arrives late
        delay, feedback_delay = None, delay

    # Feed-forward preview: index shift of the planned F6* (clamped at the end of the path).
    tau_m = s.smith_delay_ratio * s.delay if s.smith else s.delay
    n_prev = int(round(tau_m / dt)) if s.delay_preview else 0
    ahead = np.minimum(np.arange(n_steps + 1) + n_prev, n_steps)
    if n_prev:
        reference = F_theory[ahead, 5] if s.smith else F_theory[:, 5]
        feedforward: np.ndarray | None = F_theory[ahead, 5] + inertia_ff[ahead]
        inertia = np.zeros(n_steps + 1)
    else:
        reference, feedforward, inertia = F_theory[:, 5], None, inertia_ff
    noise = (np.random.default_rng(s.seed).normal(0.0, s.force_noise, n_steps + 1)
             if s.force_noise > 0 else np.zeros(n_steps + 1))
    excite = np.zeros(n_steps + 1)
    if s.excitation6 is not None:
        excite[t_all >= s.excitation6[0] - 1e-12] = s.excitation6[1]
    model_fed_back = model_fn is not None and s.reading == "model-feedback"
    branch6 = Branch6(law=law, smith=smith, delay=delay,
                      feedback="model" if model_fed_back else "measured",
                      tables=tables, model_fn=model_fn,
                      reference=np.ascontiguousarray(reference), feedforward=feedforward,
                      offset=u0 if smith is not None else 0.0, inertia=inertia,
                      excitation=excite, noise=noise,
                      sensor=SensorSpec.from_bandwidth(s.sensor_bandwidth, dt, s.sensor_bias,
                                                       s.sensor_quantum, s.sensor_gain),
                      reading=s.reading, feedback_delay=feedback_delay)
    friction = SliderFriction(s.friction_viscous, s.friction_coulomb, s.friction_speed)
    pm_ = plant_r.params.motor
    transmission = (TransmissionSpec(stiffness=pm_.screw_stiffness, damping=pm_.screw_damping,
                                     rotor_mass=pm_.reflected_inertia, dt=dt)
                    if s.compliance else None)
    return Scenario(
        settings=s, robot_fingerprint=robot_fingerprint(robot), dt=dt, n_steps=n_steps,
        record_every=every,
        plant=_plant(plant_r, matrices, pose0, friction if friction.active else None,
                     s.tool_mass, transmission),
        actuators=matrices,
        actuator_state=state0, initial_forces=F0,
        slider_ref=np.ascontiguousarray(s_ref[:, :servoed]),
        speed_ref=np.ascontiguousarray(v_ref[:, :servoed]) if s.speed_feedforward else None,
        branch6=branch6, internal=internal, transmission=transmission,
        wrench=_wrench(s, t_all),
        max_closure_m=s.max_closure_m,
        max_force_n=s.max_force_n,
        max_current_a=s.max_current_a, pose_desired=pose_d, slider_ref_all=s_ref,
        forces_theory=F_theory, internal_direction=n_theory)
