r"""MuJoCo against Kane and Pinocchio: the cross-engine figures of ``pusupu check --engine mujoco``.

Three comparisons, each of quantities the other engine computes its own way: the bodies and the
tree's mass matrix, bias forces and closure Jacobian against Pinocchio's; the closed-loop
inverse dynamics from MuJoCo's quantities (:meth:`pusupu.peers.mujoco.MujocoPlant.inverse_dynamics`)
against Kane's; and a closed-loop force-PI run of the one loop on the MuJoCo plant
(``SimulationSettings(plant="mujoco")``) against the same run on the project's Pinocchio plant.
The loop differences are :func:`loop_differences`; the bounds are :class:`CheckTolerances`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..description.robot import Robot
from ..description.trajectory import random_states, reference_trajectory
from ..dynamics.kane import KaneModel
from ..errors import InputError
from ..peers.mujoco import BodyComparison, MujocoPlant, MujocoSettings, mujoco_version
from ..simulation import SimulationResult, SimulationSettings, simulate


@dataclass(frozen=True)
class CheckTolerances:
    """Bounds of :func:`cross_engine_check` (the tests use the same values).

    The closed-loop bounds are measured differences times a margin of 3-5 (docs/dynamics.md): on
    the 1 s force-PI reference run (MuJoCo 4.0.1, 2026-12-16) MuJoCo with the stiff closures and
    the project's plant differ by 2.0e-8 m on the sliders, 5.2e-7 m on the platform position,
    2.9e-7 rad on alpha / beta and 0.078 N on the internal force, the latter at t = 0.01 s while
    MuJoCo's soft closures take up the load (8.0e-5 N after 0.1 s); the engines' closures
    differ (MuJoCo's open by 4.2e-7 m, Pinocchio's Baumgarte-held ones by 2.8e-9 m).

    Attributes:
        body: Relative body mass / inertia, and CoM [m].
        tree: Mass matrix [kg, kg m, kg m^2] and bias forces [N, N m] against Pinocchio.
        force: Inverse-dynamics u* against Kane and closure forces against Pinocchio [N].
        slider: Closed-loop slider positions [m].
        position: Closed-loop platform position [m].
        angle: Closed-loop platform angles alpha, beta [rad].
        internal: Closed-loop internal force n . F [N].
        internal_settled: The same after the first :data:`SETTLE_S` [N].
    """

    body: float = 1e-9
    tree: float = 1e-8
    force: float = 1e-7
    slider: float = 1e-7
    position: float = 2e-6
    angle: float = 1e-6
    internal: float = 0.3
    internal_settled: float = 5e-4

    def to_dict(self) -> dict:
        """Plain dict (JSON-serialisable)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class MujocoCheck:
    """MuJoCo against Kane and Pinocchio: the figures of ``pusupu check --engine mujoco``.

    Attributes:
        mujoco_version: MuJoCo library version.
        settings: The MuJoCo set-up.
        tolerances: The bounds ``ok`` is judged against.
        bodies: Body comparison with Pinocchio (largest differences).
        tree_states: Random tree states of the mass-matrix / bias comparison.
        mass_matrix_error: Largest |M_mujoco - M_pinocchio| [kg, kg m, kg m^2].
        bias_error: Largest |b_mujoco - b_pinocchio| [N, N m].
        closure_jacobian_error: Largest |J_c mujoco - J_c pinocchio| [m/rad, -].
        id_samples: States of the inverse-dynamics comparison (reference trajectory + random).
        id_force_error: Largest |u*_mujoco - u*_kane| [N].
        id_rel_force_error: The same over max |u*| [-].
        id_closure_force_error: Largest |lambda_mujoco - lambda_pinocchio| [N].
        max_force: Largest |u*| of those states [N].
        loop_duration: Simulated time of the closed-loop comparison [s].
        loop_slider_error: Largest slider-position difference MuJoCo vs project plant [m].
        loop_position_error: Largest platform-position difference [m].
        loop_angle_error: Largest alpha / beta difference [rad].
        loop_internal_error: Largest internal-force difference [N].
        loop_internal_settled_error: The same after the first :data:`SETTLE_S` [N].
        loop_closure_mujoco: Largest closure gap of the MuJoCo run [m].
        loop_closure_pinocchio: Largest closure gap of the project's run [m].
        ok: Every figure within its tolerance.
    """

    mujoco_version: str
    settings: MujocoSettings
    tolerances: CheckTolerances
    bodies: BodyComparison
    tree_states: int
    mass_matrix_error: float
    bias_error: float
    closure_jacobian_error: float
    id_samples: int
    id_force_error: float
    id_rel_force_error: float
    id_closure_force_error: float
    max_force: float
    loop_duration: float
    loop_slider_error: float
    loop_position_error: float
    loop_angle_error: float
    loop_internal_error: float
    loop_internal_settled_error: float
    loop_closure_mujoco: float
    loop_closure_pinocchio: float
    ok: bool = field(default=False)

    def to_dict(self) -> dict:
        """Plain dict (JSON-serialisable), stable keys."""
        return dataclasses.asdict(self)


#: Time after which MuJoCo's soft closures have settled under the load of the start [s].
SETTLE_S = 0.1


def loop_differences(a: SimulationResult, b: SimulationResult) -> dict[str, float]:
    """Largest differences of two recorded runs on the same time grid.

    Returns:
        ``slider`` [m], ``position`` [m], ``angle`` [rad] (alpha, beta), ``internal`` [N]
        (the internal-force component n . F of the screw forces, n along the desired path),
        and ``internal_settled`` [N], the same from :data:`SETTLE_S` on (0 for a shorter run).
    """
    if a.t.shape != b.t.shape or np.max(np.abs(a.t - b.t)) > 1e-12:
        raise InputError(f"the runs are not on the same time grid ({a.t.size} and {b.t.size} "
                         f"samples)")
    ia = np.einsum("nk,nk->n", a.forces_actual, a.internal_direction)
    ib = np.einsum("nk,nk->n", b.forces_actual, b.internal_direction)
    return {"slider": float(np.max(np.abs(a.sliders - b.sliders))),
            "position": float(np.max(np.abs(a.pose_actual[:, :3] - b.pose_actual[:, :3]))),
            "angle": float(np.max(np.abs(a.pose_actual[:, 3:] - b.pose_actual[:, 3:]))),
            "internal": float(np.max(np.abs(ia - ib))),
            "internal_settled": float(np.max(np.abs(ia - ib)[a.t >= SETTLE_S], initial=0.0))}


def _pin_order(x: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Tree-order columns (N, 23) put into Pinocchio's order (its q or v indices)."""
    out = np.empty_like(x)
    out[:, indices] = x
    return out


def cross_engine_check(robot: Robot, samples: int = 200, seed: int = 0, duration: float = 1.0,
                       settings: MujocoSettings | None = None,
                       tolerances: CheckTolerances | None = None) -> MujocoCheck:
    """Compare MuJoCo with Pinocchio's tree, Kane's inverse dynamics and the project's plant.

    Args:
        robot: The robot.
        samples: Random states (tree quantities at perturbed, unclosed states, and the
            inverse dynamics at random poses, rates and accelerations) [-].
        seed: Seed of the random states.
        duration: Length of the closed-loop force-PI run on the reference trajectory [s].
        settings: MuJoCo set-up (default: :class:`MujocoSettings`).
        tolerances: Bounds of ``ok`` (default: :class:`CheckTolerances`).

    Returns:
        The figures; ``ok`` says whether every one is within its tolerance.
    """
    if samples < 1 or duration <= 0:
        raise InputError(f"samples must be >= 1 and duration > 0, got {samples}, {duration}")
    mj = settings if settings is not None else MujocoSettings()
    tol = tolerances if tolerances is not None else CheckTolerances()
    plant = MujocoPlant(robot, mj)
    pm = plant.pinocchio
    pose, vel, acc = random_states(robot, samples, seed)
    rng = np.random.default_rng(seed + 1)  # the offsets off the closures below

    # Tree quantities (rotor armature included on both sides) at closed states moved off the
    # closures: any state is a tree state.
    q, v, _ = robot.tree_state(pose, vel)
    qo = q + rng.normal(scale=0.05, size=q.shape)
    vo = v + rng.normal(scale=0.2, size=v.shape)
    M, bias, _, _, _ = plant.tree_quantities(qo, vo)
    tq, tv = pm.tree_q_indices, pm.tree_v_indices
    M_p = pm.mass_matrix(_pin_order(qo, tq))[:, tv][:, :, tv]
    b_p = pm.bias_forces(_pin_order(qo, tq), _pin_order(vo, tv))[:, tv]
    # The closure Jacobians at the closed states (Pinocchio's takes the link tips as the points).
    Jc = plant.tree_quantities(q)[2]
    Jc_p = pm.closure_jacobian(_pin_order(q, tq))[:, :, tv]

    # Inverse dynamics of the mechanism alone (the rotor inertia is the actuator's, not in Kane).
    mech = MujocoPlant(robot, dataclasses.replace(mj, rotor_inertia=False))
    tr = reference_trajectory(robot)
    P = np.concatenate([tr.pose, pose])
    V = np.concatenate([tr.vel, vel])
    A = np.concatenate([tr.acc, acc])
    got = mech.inverse_dynamics(P, V, A)
    kane = KaneModel(robot).inverse_dynamics(P, V, A)
    pin_id = mech.pinocchio.inverse_dynamics(P, V, A)
    assert got.closure_forces is not None and pin_id.closure_forces is not None
    f_err = float(np.max(np.abs(got.forces - kane.forces)))
    f_max = float(np.max(np.abs(kane.forces)))
    c_err = float(np.max(np.abs(got.closure_forces - pin_id.closure_forces)))

    sim = SimulationSettings(controller="force-pi", duration=duration, dt=mj.timestep)
    ours = simulate(robot, sim)
    theirs = simulate(robot, dataclasses.replace(sim, plant="mujoco"), plant_settings=mj)
    loop = loop_differences(theirs, ours)

    bodies = plant.bodies
    figures = dict(
        mass_matrix_error=float(np.max(np.abs(M - M_p))),
        bias_error=float(np.max(np.abs(bias - b_p))),
        closure_jacobian_error=float(np.max(np.abs(Jc - Jc_p))),
        id_force_error=f_err, id_rel_force_error=f_err / f_max, id_closure_force_error=c_err,
        loop_slider_error=loop["slider"], loop_position_error=loop["position"],
        loop_angle_error=loop["angle"], loop_internal_error=loop["internal"],
        loop_internal_settled_error=loop["internal_settled"])
    ok = (max(bodies.mass, bodies.com, bodies.inertia) <= tol.body
          and max(figures["mass_matrix_error"], figures["bias_error"]) <= tol.tree
          and max(f_err, c_err) <= tol.force and loop["slider"] <= tol.slider
          and loop["position"] <= tol.position and loop["angle"] <= tol.angle
          and loop["internal"] <= tol.internal
          and loop["internal_settled"] <= tol.internal_settled)
    return MujocoCheck(
        mujoco_version=mujoco_version(), settings=mj, tolerances=tol, bodies=bodies,
        tree_states=samples, id_samples=int(P.shape[0]), max_force=f_max,
        loop_duration=duration, loop_closure_mujoco=float(np.max(theirs.closure_residual)),
        loop_closure_pinocchio=float(np.max(ours.closure_residual)), ok=bool(ok), **figures)
