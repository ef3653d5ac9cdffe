r"""The compiled engine's input: a :class:`~pusupu.simulation.Scenario` as plain, frozen values.

:func:`core_scenario` turns a scenario into a :class:`CoreScenario`, the one thing
``pusupu._core.run_closed_loop`` reads (src/core/engine.cpp and the blocks it includes): numpy
arrays (float64 or int64, C-contiguous, read-only), Python scalars, the plant as a
:class:`CorePlant` (its Pinocchio model serialised, its closures as arrays), and the branch-6
feedback callable when it is not a T–S model. The C++ reads fields by these names only;
``tests/test_core_scenario.py`` fails when the names it reads and the dataclasses' fields differ.

Names follow the Python block each value comes from, prefixed by it: ``bank_*``
(:class:`~pusupu.actuators.BankMatrices` and :class:`~pusupu.actuators.BankState`), ``law_*``
(:class:`~pusupu.simulation.scenario.ForceLaw`), ``smith_*``, ``delay_*`` and
``feedback_delay_*`` (the command's and the feedback's), ``sensor_*``
(:class:`~pusupu.actuators.SensorSpec`), ``f6_*`` (the branch-6 signals of
:class:`~pusupu.simulation.scenario.Branch6`), ``ts_*``
(:class:`~pusupu.identification.rule_tables.RuleTables`), ``friction_*``
(:class:`~pusupu.dynamics.SliderFriction`), ``internal_*``
(:class:`~pusupu.simulation.scenario.InternalForceLaw`), ``transmission_*``
(:class:`~pusupu.actuators.TransmissionSpec`). An absent optional block has ``has_<block>`` False
and empty arrays; an absent optional signal is ``None``. Shapes below: n = n_steps + 1 control
instants, P the position-servoed branches (5 or 6), nq / nv the plant tree's sizes, c closures,
n_s Smith-model states, n_a active T–S inputs, C = 2**n_a cell corners, R stored rules, G grid
nodes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..controllers.smith_predictor import error_filter_pole
from ..description.kinematics import middle_pose
from ..description.robot import MIDDLE_JOINTS
from ..dynamics import KaneModel, PinocchioModel
from ..dynamics.pinocchio_model import PLATFORM_JOINT
from ..errors import InputError
from ..identification.rule_tables import RuleTables
from .scenario import PlantSpec, Scenario

#: The plant kinds the compiled core has a class for (src/core/plant.cpp).
PLANT_KINDS = ("pinocchio", "minimal")


def _frozen(a: object, dtype: type = np.float64) -> np.ndarray:
    """``a`` as a read-only C-contiguous array of ``dtype``; copied unless it already is one."""
    out: np.ndarray = np.asarray(a, dtype=dtype)
    if out.flags.c_contiguous and not out.flags.writeable:
        return out
    out = np.array(out, order="C", copy=True)
    out.flags.writeable = False
    return out


_EMPTY_F = _frozen(np.zeros(0))
_EMPTY_I = _frozen(np.zeros(0), np.int64)


@dataclass(frozen=True, eq=False)
class CorePlant:
    """The simulated mechanism for the compiled core (src/core/pinocchio_plant.cpp, kane.cpp).

    A field of the other kind's is empty (``""``, an empty array, 0, ``None``).

    Attributes:
        kind: Which compiled plant class runs it (:data:`PLANT_KINDS`).
        model: The ``pin.Model`` serialised by ``saveToString`` (tree, inertias, armature,
            gravity).
        joint1_id: Joint of each closure's first frame, int64 (c,).
        joint1_placement: That frame in its joint, homogeneous (c, 4, 4) [m].
        joint2_id: Joint of each closure's second frame, int64 (c,).
        joint2_placement: That frame in its joint, homogeneous (c, 4, 4) [m].
        baumgarte_kp: Baumgarte position gain of each closure (c,) [1/s^2].
        baumgarte_kd: Baumgarte velocity gain of each closure (c,) [1/s].
        accuracy: Proximal solver accuracy [-].
        mu: Proximal regularisation [-].
        max_iter: Proximal solver iterations at most.
        platform_joint_id: The platform's joint, whose Jacobian maps a platform wrench.
        kane: Kind ``"minimal"``: the compiled Kane model of the plant's robot
            (``pusupu._core.Kane``) whose terms the plant steps on.
        pose0: Kind ``"minimal"``: the initial pose (5,) [m, rad].
        slider_q: Kind ``"minimal"``: q indices of the sliders in the tree vectors, int64 (6,).
        slider_v: Kind ``"minimal"``: their v indices, int64 (6,).
        middle_q: Kind ``"minimal"``: q indices of the middle branch's joints, int64 (5,).
        middle_v: Kind ``"minimal"``: their v indices, int64 (5,) (where a wrench's J_P^T w
            is handed over).
        armature: Kind ``"minimal"``: the tree's armature without friction (nv,) [kg].
        tool_mass: Kind ``"minimal"``: point mass at O_B [kg].
        gravity: Kind ``"minimal"``: gravitational acceleration [m/s^2].
        rotor_inertia: Kind ``"minimal"``: the sliders' physical armature, the reflected rotor
            inertia [kg] (RK4's; Euler's is ``armature``).
        integrator: Kind ``"minimal"``: ``"euler"`` or ``"rk4"``
            (:data:`pusupu.options.PLANT_INTEGRATORS`).
    """

    kind: str
    model: str
    joint1_id: np.ndarray
    joint1_placement: np.ndarray
    joint2_id: np.ndarray
    joint2_placement: np.ndarray
    baumgarte_kp: np.ndarray
    baumgarte_kd: np.ndarray
    accuracy: float
    mu: float
    max_iter: int
    platform_joint_id: int
    kane: object = None
    pose0: np.ndarray = field(default_factory=lambda: _EMPTY_F)
    slider_q: np.ndarray = field(default_factory=lambda: _EMPTY_I)
    slider_v: np.ndarray = field(default_factory=lambda: _EMPTY_I)
    middle_q: np.ndarray = field(default_factory=lambda: _EMPTY_I)
    middle_v: np.ndarray = field(default_factory=lambda: _EMPTY_I)
    armature: np.ndarray = field(default_factory=lambda: _EMPTY_F)
    tool_mass: float = 0.0
    gravity: float = 0.0
    rotor_inertia: float = 0.0
    integrator: str = ""


def core_plant(pm: PinocchioModel) -> CorePlant:
    """The compiled core's plant of a Pinocchio model (its six closures as arrays).

    Raises:
        InputError: A closure is not a CONTACT_3D in the LOCAL frame (the only closure the
            core rebuilds).
    """
    cms = list(pm.constraint_models)
    for cm in cms:
        if cm.type != pin.ContactType.CONTACT_3D or cm.reference_frame != pin.LOCAL:
            raise InputError(f"closure {cm.name!r} is a {cm.type} in the {cm.reference_frame} "
                             f"frame: the compiled core rebuilds CONTACT_3D closures in the "
                             f"LOCAL frame only (run engine='python')")
    s = pm.settings
    return CorePlant(
        kind="pinocchio", model=pm.model.saveToString(),
        joint1_id=_frozen([cm.joint1_id for cm in cms], np.int64),
        joint1_placement=_frozen([cm.joint1_placement.homogeneous for cm in cms]),
        joint2_id=_frozen([cm.joint2_id for cm in cms], np.int64),
        joint2_placement=_frozen([cm.joint2_placement.homogeneous for cm in cms]),
        baumgarte_kp=_frozen([cm.m_baumgarte_parameters.Kp for cm in cms]),
        baumgarte_kd=_frozen([cm.m_baumgarte_parameters.Kd for cm in cms]),
        accuracy=float(s.accuracy), mu=float(s.mu), max_iter=int(s.max_iter),
        platform_joint_id=int(pm.model.getJointId(PLATFORM_JOINT)))


def core_minimal_plant(spec: PlantSpec,
                       integrator: str = "euler") -> tuple[CorePlant, np.ndarray]:
    """The compiled core's minimal-coordinate plant of a scenario's plant, and its q0.

    The terms are those of :class:`~pusupu.simulation.plants.MinimalPlant` with the compiled
    Kane model; q0 is the scenario's with the sliders at that model's inverse kinematics of the
    initial pose, the sliders the Python plant starts from.

    Args:
        spec: The scenario's plant.
        integrator: The plant's integrator, ``"euler"`` or ``"rk4"``.

    Raises:
        InputError: The plant does not start at rest (the compiled plant starts at rest).
    """
    if np.any(spec.v0 != 0.0):
        raise InputError("the compiled minimal plant starts at rest: v0 must be zero "
                         "(run engine='python')")
    pm = spec.model
    kane = KaneModel(pm.robot)._core
    assert kane is not None
    pose0 = middle_pose(spec.q0[spec.middle_q])
    zero = np.zeros((1, 5))
    q0 = spec.q0.copy()
    q0[spec.slider_q] = kane.slider_motion(np.ascontiguousarray(pose0[None]), zero, zero)[0][0]
    m = pm.model
    middle_v = [m.joints[m.getJointId(n)].idx_v for n in MIDDLE_JOINTS]
    assert spec.armature is not None
    plant = CorePlant(
        kind="minimal", model="", joint1_id=_EMPTY_I, joint1_placement=_EMPTY_F,
        joint2_id=_EMPTY_I, joint2_placement=_EMPTY_F, baumgarte_kp=_EMPTY_F,
        baumgarte_kd=_EMPTY_F, accuracy=0.0, mu=0.0, max_iter=0, platform_joint_id=0,
        kane=kane, pose0=_frozen(pose0), slider_q=_frozen(spec.slider_q, np.int64),
        slider_v=_frozen(spec.slider_v, np.int64), middle_q=_frozen(spec.middle_q, np.int64),
        middle_v=_frozen(middle_v, np.int64), armature=_frozen(spec.armature),
        tool_mass=float(spec.tool_mass), gravity=float(pm.robot.params.inertia.gravity),
        rotor_inertia=float(spec.rotor_inertia), integrator=integrator)
    return plant, q0


@dataclass(frozen=True, eq=False)
class CoreScenario:
    """One closed-loop run for ``pusupu._core.run_closed_loop`` (see the module doc).

    Attributes:
        plant: The mechanism.
        dt: Control period and step [s].
        n_steps: Number of steps.
        record_every: Steps between recorded samples.
        n_records: Recorded samples of a completed run (t = 0 included).
        max_force_n: Divergence bound on any screw force [N].
        max_current_a: Divergence bound on any q-axis current [A].
        max_closure_m: Divergence bound on the loop-closure gap [m].
        q0: Initial tree positions (nq,) [m, rad].
        v0: Initial tree velocities (nv,) [m/s, rad/s].
        slider_q: q indices of the six slider joints, int64 (6,).
        slider_v: v indices of the six slider joints, int64 (6,).
        middle_q: q indices of the middle branch's joints, int64 (5,) (the measured pose).
        rotor_inertia: Reflected rotor inertia J (2 pi / lead)^2 [kg].
        armature: The plant's armature without friction (nv,) [kg].
        has_friction: Whether the sliders have friction.
        friction_viscous: Viscous coefficient [N s/m].
        friction_coulomb: Coulomb force [N].
        friction_speed: Velocity scale of the tanh [m/s].
        initial_forces: Static min-norm forces at the first pose (6,) [N].
        slider_ref: Slider references of the position-servoed branches (n, P) [m].
        speed_ref: Slider speed feed-forward (n, P) [m/s], or ``None``.
        plant_damping: The servos' implicit slider damping G the plant was built with (6,)
            [N s/m]: ``bank_velocity_gain``, or through compliant transmissions their G_s.
        wrench: External platform wrench per control instant (n, 6) [N, N m] (force at O_B,
            moment about O_B, frame A), or ``None``.
        bank_screw_ratio: Motor angle per slider travel 2 pi / lead [rad/m].
        bank_force_per_amp: Slider force per q-axis ampere [N/A].
        bank_position_kp: Position-loop gain [1/s].
        bank_speed_kv: Speed-loop gain [A s/rad].
        bank_speed_tv: Speed-loop integral time [s].
        bank_speed_gain: K_v (1 + dt / T_v) [A s/rad].
        bank_force_per_current_ref: Step-mean force per held current reference [N/A].
        bank_phi: Exact-ZOH state transition (3, 3) [-].
        bank_gamma: Exact-ZOH input matrix (3, 2).
        bank_psi2: Step-mean current row (3,).
        bank_lam2: Mean current per held input (2,).
        bank_current_per_velocity: Current reference per new slider velocity (6,) [A s/m].
        bank_velocity_gain: |dF/dv+| per branch (6,) [N s/m].
        bank_position_branches: P, the position-servoed branches (5: branch 6 force-commanded;
            6: the all-position controllers).
        has_saturation: Whether the drives' current references are bounded (the limits below).
        bank_current_limit: The drive's current limit [A] (0 without saturation).
        bank_voltage_limit: The drive's bus voltage [V].
        bank_resistance: Winding resistance [ohm].
        bank_emf_constant: Back-EMF constant [V s/rad].
        bank_electrical: Initial electrical states (6, 3) [A s, V, A].
        bank_speed_integral: Initial speed-PI integrals (P,) [rad].
        has_internal: Whether the internal-force PI runs (controller ``internal-force``).
        internal_kp: Its proportional gain [-].
        internal_ki: Its integral gain [1/s].
        internal_reference: Its reference n . F* per control instant (n,) [N], or empty.
        internal_direction: The unit internal-force direction per control instant (n, 6), or
            empty.
        has_transmission: Whether the transmissions are compliant (the motor sides a state).
        transmission_stiffness: Axial stiffness k [N/m].
        transmission_damping: Axial damping c [N s/m].
        transmission_rotor_mass: Reflected rotor inertia m_r [kg].
        transmission_dt: The step the transmission is solved with [s].
        law_kp: Force-PI proportional gain [-].
        law_ki: Force-PI integral gain [1/s].
        law_initial_integral: Initial PI integral [N].
        law_feedforward_entry: True for the feed-forward entry, False for the current entry.
        has_smith: Whether a Smith predictor wraps the PI.
        smith_a: Model state matrix (n_s, n_s).
        smith_b: Model input column (n_s,).
        smith_c: Model output row (n_s,).
        smith_delay_samples: Model delay in samples.
        smith_offset: Operating-point command the PI output is measured from [N].
        smith_filter_pole: Pole a of the filtered predictor's model-error low-pass
            (:func:`~pusupu.controllers.smith_predictor.error_filter_pole`) [-]; 0: the plain
            predictor.
        has_delay: Whether the command goes through a transport delay.
        delay_samples: Transport delay in control periods.
        delay_initial: Delay-line output before the first command arrives [N].
        has_feedback_delay: Whether the PI's feedback goes through a transport delay
            (``delay_channel = "measurement"``; ``has_delay`` is then False).
        feedback_delay_samples: That delay in control periods.
        feedback_delay_initial: Its output before the first feedback arrives [N].
        record_feedback: Whether the Smith predictor's feedback y_fb and model output are
            recorded (``Scenario.record_feedback``).
        sensor_pole: Force-sensor low-pass pole [-] (0: no filter).
        sensor_bias: Force-sensor bias [N].
        sensor_quantum: Force-sensor quantisation step [N] (0: none).
        sensor_gain: Force-sensor gain on the (filtered) force [-] (1: calibrated).
        sensor_read: Whether the sensor is read each step (feedback ``"measured"``).
        model_reference: Whether the model's estimate is the PI's reference (reading (b)).
        f6_reference: PI reference F6* per control instant (n,) [N].
        f6_feedforward: PI feed-forward (n,) [N], or ``None`` (the reference is fed forward).
        f6_offset: Added to the PI (or predictor) output [N].
        f6_inertia: Branch 6's rotor-inertia force, added after the PI (n,) [N].
        f6_excitation: The identification step, added last (n,) [N].
        f6_noise: Force-sensor noise (n,) [N].
        has_tables: Whether the feedback model is a T–S model (the ``ts_*`` tables).
        ts_n_inputs: Inputs the T–S model is called with (5, the pose).
        ts_active: Indices of the active inputs, int64 (n_a,).
        ts_lower: Training minimum of each active input (n_a,) [m, rad].
        ts_upper: Training maximum of each active input (n_a,) [m, rad].
        ts_inv_span: 1 / (upper - lower) (n_a,) [1/m, 1/rad].
        ts_tolerance: Excursion clamped silently (n_a,) [m, rad].
        ts_km1: K_i - 1 per active input (n_a,).
        ts_km2: K_i - 2 per active input, int64 (n_a,).
        ts_strides: C-order grid strides, int64 (n_a,).
        ts_corner_offsets: Flat offset of each cell corner, int64 (C,).
        ts_corner_regressors: [0, bits] of each corner (C, n_a + 1).
        ts_rules: Sorted flat grid indices of the stored rules, int64 (R,).
        ts_lookup: Position of each grid node in ``ts_rules``, int64 (G,), or empty.
        ts_present: 1.0 where a grid node is a stored rule (G,), or empty.
        ts_nodes: Grid indices of each stored rule (R, n_a).
        ts_consequents: Local-model coefficients per rule (R, n_a + 1) [N, N/m, N/rad].
        ts_product: True for the product t-norm, False for the minimum.
        feedback_fn: The feedback model pose (5,) [m, rad] -> F6 [N] when it is not a T–S
            model (called back into Python each step), else ``None``.
    """

    plant: CorePlant
    dt: float
    n_steps: int
    record_every: int
    n_records: int
    max_force_n: float
    max_current_a: float
    max_closure_m: float
    q0: np.ndarray
    v0: np.ndarray
    slider_q: np.ndarray
    slider_v: np.ndarray
    middle_q: np.ndarray
    rotor_inertia: float
    armature: np.ndarray
    has_friction: bool
    friction_viscous: float
    friction_coulomb: float
    friction_speed: float
    initial_forces: np.ndarray
    slider_ref: np.ndarray
    speed_ref: np.ndarray | None
    plant_damping: np.ndarray
    wrench: np.ndarray | None
    bank_screw_ratio: float
    bank_force_per_amp: float
    bank_position_kp: float
    bank_speed_kv: float
    bank_speed_tv: float
    bank_speed_gain: float
    bank_force_per_current_ref: float
    bank_phi: np.ndarray
    bank_gamma: np.ndarray
    bank_psi2: np.ndarray
    bank_lam2: np.ndarray
    bank_current_per_velocity: np.ndarray
    bank_velocity_gain: np.ndarray
    bank_position_branches: int
    has_saturation: bool
    bank_current_limit: float
    bank_voltage_limit: float
    bank_resistance: float
    bank_emf_constant: float
    bank_electrical: np.ndarray
    bank_speed_integral: np.ndarray
    has_internal: bool
    internal_kp: float
    internal_ki: float
    internal_reference: np.ndarray
    internal_direction: np.ndarray
    has_transmission: bool
    transmission_stiffness: float
    transmission_damping: float
    transmission_rotor_mass: float
    transmission_dt: float
    law_kp: float
    law_ki: float
    law_initial_integral: float
    law_feedforward_entry: bool
    has_smith: bool
    smith_a: np.ndarray
    smith_b: np.ndarray
    smith_c: np.ndarray
    smith_delay_samples: int
    smith_offset: float
    smith_filter_pole: float
    has_delay: bool
    delay_samples: int
    delay_initial: float
    has_feedback_delay: bool
    feedback_delay_samples: int
    feedback_delay_initial: float
    record_feedback: bool
    sensor_pole: float
    sensor_bias: float
    sensor_quantum: float
    sensor_gain: float
    sensor_read: bool
    model_reference: bool
    f6_reference: np.ndarray
    f6_feedforward: np.ndarray | None
    f6_offset: float
    f6_inertia: np.ndarray
    f6_excitation: np.ndarray
    f6_noise: np.ndarray
    has_tables: bool
    ts_n_inputs: int
    ts_active: np.ndarray
    ts_lower: np.ndarray
    ts_upper: np.ndarray
    ts_inv_span: np.ndarray
    ts_tolerance: np.ndarray
    ts_km1: np.ndarray
    ts_km2: np.ndarray
    ts_strides: np.ndarray
    ts_corner_offsets: np.ndarray
    ts_corner_regressors: np.ndarray
    ts_rules: np.ndarray
    ts_lookup: np.ndarray
    ts_present: np.ndarray
    ts_nodes: np.ndarray
    ts_consequents: np.ndarray
    ts_product: bool
    feedback_fn: Callable[[np.ndarray], float] | None


def _tables(tb: RuleTables | None) -> dict[str, object]:
    """The ``ts_*`` fields of T–S tables (empty without a T–S feedback model)."""
    if tb is None:
        empty: dict[str, object] = {f"ts_{name}": _EMPTY_F for name in (
            "lower", "upper", "inv_span", "tolerance", "km1", "corner_regressors", "present",
            "nodes", "consequents")}
        empty.update({f"ts_{name}": _EMPTY_I for name in (
            "active", "km2", "strides", "corner_offsets", "rules", "lookup")})
        return {"has_tables": False, "ts_n_inputs": 0, "ts_product": False, **empty}
    i64 = np.int64
    return {
        "has_tables": True, "ts_n_inputs": int(tb.n_inputs), "ts_product": bool(tb.product),
        "ts_active": _frozen(tb.active, i64), "ts_lower": _frozen(tb.lower),
        "ts_upper": _frozen(tb.upper), "ts_inv_span": _frozen(tb.inv_span),
        "ts_tolerance": _frozen(tb.tolerance), "ts_km1": _frozen(tb.km1),
        "ts_km2": _frozen(tb.km2, i64), "ts_strides": _frozen(tb.strides, i64),
        "ts_corner_offsets": _frozen(tb.corner_offsets, i64),
        "ts_corner_regressors": _frozen(tb.corner_regressors),
        "ts_rules": _frozen(tb.rules, i64), "ts_lookup": _frozen(tb.lookup, i64),
        "ts_present": _frozen(tb.present), "ts_nodes": _frozen(tb.nodes),
        "ts_consequents": _frozen(tb.consequents)}


def core_scenario(sc: Scenario) -> CoreScenario:
    """The compiled core's input for a scenario (the same numbers, as plain frozen values).

    Args:
        sc: The scenario (:func:`~pusupu.simulation.build_scenario`).

    Returns:
        The scenario's loop inputs; the desired path, theory forces and settings stay behind.

    Raises:
        InputError: The plant has a closure the core cannot rebuild (:func:`core_plant`).
    """
    p, m, b6 = sc.plant, sc.actuators, sc.branch6
    fr, sm, dl, fd = p.friction, b6.smith, b6.delay, b6.feedback_delay
    law, tr = sc.internal, sc.transmission
    armature = p.model.model.armature if p.armature is None else p.armature
    # The G the plant is built with (plants.make_plant): through springs, the sliders' G_s.
    damping = m.velocity_gain if tr is None else tr.slider_gain(m.velocity_gain)
    q0 = p.q0
    if sc.settings.plant == "minimal":
        plant, q0 = core_minimal_plant(p, sc.settings.plant_integrator)
    else:
        plant = core_plant(p.model)
    return CoreScenario(
        plant=plant, dt=float(sc.dt), n_steps=int(sc.n_steps),
        record_every=int(sc.record_every), n_records=int(sc.n_records),
        max_force_n=float(sc.max_force_n), max_current_a=float(sc.max_current_a),
        max_closure_m=float(sc.max_closure_m),
        q0=_frozen(q0), v0=_frozen(p.v0), slider_q=_frozen(p.slider_q, np.int64),
        slider_v=_frozen(p.slider_v, np.int64), middle_q=_frozen(p.middle_q, np.int64),
        rotor_inertia=float(p.rotor_inertia), armature=_frozen(armature),
        has_friction=fr is not None,
        friction_viscous=0.0 if fr is None else float(fr.viscous),
        friction_coulomb=0.0 if fr is None else float(fr.coulomb),
        friction_speed=1.0 if fr is None else float(fr.speed),
        initial_forces=_frozen(sc.initial_forces), slider_ref=_frozen(sc.slider_ref),
        speed_ref=None if sc.speed_ref is None else _frozen(sc.speed_ref),
        plant_damping=_frozen(damping),
        wrench=None if sc.wrench is None else _frozen(sc.wrench),
        bank_screw_ratio=float(m.screw_ratio), bank_force_per_amp=float(m.force_per_amp),
        bank_position_kp=float(m.position_kp), bank_speed_kv=float(m.speed_kv),
        bank_speed_tv=float(m.speed_tv), bank_speed_gain=float(m.speed_gain),
        bank_force_per_current_ref=float(m.force_per_current_ref),
        bank_phi=_frozen(m.phi), bank_gamma=_frozen(m.gamma), bank_psi2=_frozen(m.psi2),
        bank_lam2=_frozen(m.lam2), bank_current_per_velocity=_frozen(m.current_per_velocity),
        bank_velocity_gain=_frozen(m.velocity_gain),
        bank_position_branches=int(m.position_branches),
        has_saturation=m.current_limit is not None,
        bank_current_limit=0.0 if m.current_limit is None else float(m.current_limit),
        bank_voltage_limit=float(m.voltage_limit), bank_resistance=float(m.resistance),
        bank_emf_constant=float(m.emf_constant),
        bank_electrical=_frozen(sc.actuator_state.electrical),
        bank_speed_integral=_frozen(sc.actuator_state.speed_integral),
        has_internal=law is not None,
        internal_kp=0.0 if law is None else float(law.kp),
        internal_ki=0.0 if law is None else float(law.ki),
        internal_reference=_EMPTY_F if law is None else _frozen(law.reference),
        internal_direction=_EMPTY_F.reshape(0, 6) if law is None else _frozen(law.direction),
        has_transmission=tr is not None,
        transmission_stiffness=0.0 if tr is None else float(tr.stiffness),
        transmission_damping=0.0 if tr is None else float(tr.damping),
        transmission_rotor_mass=0.0 if tr is None else float(tr.rotor_mass),
        transmission_dt=0.0 if tr is None else float(tr.dt),
        law_kp=float(b6.law.kp), law_ki=float(b6.law.ki),
        law_initial_integral=float(b6.law.initial_integral),
        law_feedforward_entry=b6.law.entry == "feedforward",
        has_smith=sm is not None,
        smith_a=_EMPTY_F.reshape(0, 0) if sm is None else _frozen(sm.a),
        smith_b=_EMPTY_F if sm is None else _frozen(sm.b).ravel(),
        smith_c=_EMPTY_F if sm is None else _frozen(sm.c).ravel(),
        smith_delay_samples=0 if sm is None else int(sm.delay_samples),
        smith_offset=0.0 if sm is None else float(sm.offset),
        smith_filter_pole=0.0 if sm is None else error_filter_pole(sm.error_filter, sc.dt),
        has_delay=dl is not None, delay_samples=0 if dl is None else int(dl.samples),
        delay_initial=0.0 if dl is None else float(dl.initial),
        has_feedback_delay=fd is not None,
        feedback_delay_samples=0 if fd is None else int(fd.samples),
        feedback_delay_initial=0.0 if fd is None else float(fd.initial),
        record_feedback=bool(sc.record_feedback),
        sensor_pole=float(b6.sensor.pole), sensor_bias=float(b6.sensor.bias),
        sensor_quantum=float(b6.sensor.quantum), sensor_gain=float(b6.sensor.gain),
        sensor_read=b6.feedback == "measured",
        model_reference=b6.reading == "model-reference",
        f6_reference=_frozen(b6.reference),
        f6_feedforward=None if b6.feedforward is None else _frozen(b6.feedforward),
        f6_offset=float(b6.offset), f6_inertia=_frozen(b6.inertia),
        f6_excitation=_frozen(b6.excitation), f6_noise=_frozen(b6.noise),
        feedback_fn=None if b6.tables is not None else b6.model_fn,
        **_tables(b6.tables))  # type: ignore[arg-type]
