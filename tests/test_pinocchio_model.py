"""Pinocchio closed-loop model: closures, null space, inverse/forward dynamics, plant, inputs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_states

from pusupu.description.robot import TREE_JOINTS, Robot
from pusupu.dynamics import INTERNAL_SIGN_REFERENCE, PlatformWrench
from pusupu.dynamics import pinocchio_model as pm_module
from pusupu.dynamics.pinocchio_model import ConstraintSettings, PinocchioModel
from pusupu.errors import InputError, ParameterError, WorkspaceError

#: Closure residual of an exactly closed state [m, m/s, m/s^2].
CLOSURE_TOL = 1e-12
#: Null-space and basis identities (dimensionless, O(1) entries).
BASIS_TOL = 1e-12
#: Relative accuracy of linear solves on forces of O(100 N).
REL_TOL = 1e-10
#: Forward-dynamics round trip, relative to the largest acceleration.
ROUND_TRIP_TOL = 1e-6
#: Passive simulation: closure error [m] and energy change over peak kinetic energy [-].
SIM_CLOSURE_TOL = 1e-6
SIM_ENERGY_TOL = 1e-2
#: Reflected rotor inertia J (2 pi / lead)^2 of the paper's servos [kg].
ROTOR_ARMATURE = 74.0


@pytest.fixture(scope="module")
def model(robot):
    return PinocchioModel(robot)


def test_loads_committed_description(robot, model):
    """The default robot loads the committed URDF with gravity (0, 0, -g) and six closures."""
    assert model.urdf_path is not None and model.urdf_path.name == "6pus_upu.urdf"
    assert np.allclose(model.model.gravity.linear, [0.0, 0.0, -robot.params.inertia.gravity])
    assert len(model.constraint_models) == 6
    names = [model.model.names[int(model.model.getJointId(n))] for n in TREE_JOINTS]
    assert names == list(TREE_JOINTS)
    assert len(set(model.slider_v_indices.tolist())) == 6


def test_full_state_matches_tree_state_by_name(robot, model):
    """full_state puts each TREE_JOINTS column at that joint's Pinocchio q/v index."""
    pose, vel, acc = random_states(robot, 5, seed=1)
    q, v, a = model.full_state(pose, vel, acc)
    qt, vt, at = robot.tree_state(pose, vel, acc)
    for j, name in enumerate(TREE_JOINTS):
        jm = model.model.joints[model.model.getJointId(name)]
        assert np.array_equal(q[:, jm.idx_q], qt[:, j])
        assert np.array_equal(v[:, jm.idx_v], vt[:, j])
        assert np.array_equal(a[:, jm.idx_v], at[:, j])


def test_full_state_closes_every_loop(robot, model):
    """Tree states from the kinematics close all six loops to round-off (position, vel, acc)."""
    pose, vel, acc = random_states(robot, 60, seed=2)
    res = model.closure_residuals(*model.full_state(pose, vel, acc))
    assert res.position.shape == (60, 6, 3)
    pos, vel_err, acc_err = res.max_norms()
    assert pos < CLOSURE_TOL and vel_err < CLOSURE_TOL and acc_err < 10 * CLOSURE_TOL


def test_closure_residuals_detect_an_open_loop(robot, model):
    """Moving one slider off its closed value shows up as that leg's vertical position error."""
    q, _, _ = model.full_state(robot.home_pose)
    q[0, model.slider_v_indices[2]] += 1e-3
    pos = model.closure_residuals(q).position[0]
    assert np.isclose(pos[2, 2], 1e-3, rtol=1e-9)
    assert np.max(np.abs(np.delete(pos, 2, axis=0))) < CLOSURE_TOL


def test_null_space_basis(robot, model):
    """N spans ker J_c (rank 18 + 5 = 23), equals tree v per unit task rate, and S N = J_H."""
    pose, _, _ = random_states(robot, 20, seed=3)
    q, _, _ = model.full_state(pose)
    Jc = model.closure_jacobian(q)
    N = model.null_space_basis(pose)
    assert Jc.shape == (20, 18, 23) and N.shape == (20, 23, 5)
    assert np.max(np.abs(Jc @ N)) < BASIS_TOL
    assert all(np.linalg.matrix_rank(Jc[k]) == 18 for k in range(20))
    assert all(np.linalg.matrix_rank(N[k]) == 5 for k in range(20))
    _, vt, _ = robot.tree_state(np.repeat(pose, 5, axis=0), np.tile(np.eye(5), (20, 1)))
    N_tree = np.swapaxes(vt.reshape(20, 5, 23), 1, 2)
    N_ref = np.empty_like(N_tree)
    N_ref[:, model.tree_v_indices] = N_tree
    assert np.max(np.abs(N - N_ref)) < BASIS_TOL
    assert np.max(np.abs(N[:, model.slider_v_indices] - robot.jacobian(pose))) < BASIS_TOL


def test_closure_jacobian_matches_pinocchio(robot, model):
    """Our frame-A closure Jacobian is pin.getConstraintsJacobian rotated out of the tip frames."""
    pose, vel, _ = random_states(robot, 3, seed=4)
    q, v, _ = model.full_state(pose, vel)
    Jc = model.closure_jacobian(q)
    m, d = model.model, model.model.createData()
    cms = model.constraint_models
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    pin.initConstraintDynamics(m, d, cms, cds)
    for k in range(3):
        pin.constraintDynamics(m, d, q[k], v[k], np.zeros(m.nv), cms, cds,
                               pin.ProximalSettings(1e-12, 1e-8, 20))
        Jl = pin.getConstraintsJacobian(m, d, cms, cds).reshape(6, 3, m.nv)
        Jw = np.einsum("kij,kjv->kiv", np.array([c.oMc1.rotation for c in cds]), Jl)
        assert np.max(np.abs(Jw.reshape(18, m.nv) - Jc[k])) < BASIS_TOL


def test_inverse_dynamics_solves_closed_loop_equation(robot, model):
    """u* solves G u = rhs, and S^T u* + J_c^T lambda reproduces the tree's RNEA torque."""
    pose, vel, acc = random_states(robot, 50, seed=5)
    res = model.inverse_dynamics(pose, vel, acc)
    assert res.model == "pinocchio" and res.forces.shape == (50, 6)
    assert res.closure_forces is not None and res.closure_forces.shape == (50, 6, 3)
    scale = np.abs(res.forces).max()
    assert np.max(np.abs(res.residual(res.forces))) < REL_TOL * scale
    assert np.max(np.abs(np.einsum("nij,nj->ni", res.G, res.internal_direction))) < BASIS_TOL
    assert np.all(res.internal_direction @ INTERNAL_SIGN_REFERENCE > 0)
    assert np.allclose(res.G, np.swapaxes(robot.jacobian(pose), 1, 2), atol=BASIS_TOL)
    q, v, a = model.full_state(pose, vel, acc)
    tau = np.array([pin.rnea(model.model, model.data, q[k], v[k], a[k]) for k in range(50)])
    Jc = model.closure_jacobian(q)
    St_u = np.zeros_like(tau)
    St_u[:, model.slider_v_indices] = res.forces
    lhs = St_u + np.einsum("nij,ni->nj", Jc, res.closure_forces.reshape(50, 18))
    assert np.max(np.abs(lhs - tau)) < REL_TOL * np.abs(tau).max()


def test_forward_dynamics_round_trip(robot, model):
    """Pinocchio constraintDynamics under u* + c n reproduces the commanded tree acceleration."""
    pose, vel, acc = random_states(robot, 20, seed=6)
    res = model.inverse_dynamics(pose, vel, acc)
    q, v, a = model.full_state(pose, vel, acc)
    for k, c in enumerate(np.linspace(-300.0, 300.0, 20)):
        fd = model.forward_dynamics(q[k], v[k], res.forces[k] + c * res.internal_direction[k])
        assert np.max(np.abs(fd.acc - a[k])) < ROUND_TRIP_TOL * np.max(np.abs(a[k]))
        assert fd.position_residual < CLOSURE_TOL and fd.velocity_residual < CLOSURE_TOL
    fd = model.forward_dynamics(q[0], v[0], res.forces[0])
    assert np.allclose(fd.closure_forces, res.closure_forces[0],
                       atol=ROUND_TRIP_TOL * np.abs(res.closure_forces[0]).max())


def test_internal_direction_at_home(robot, model):
    """At home the internal-force direction is +[-1, 1, -1, 1, -1, 1] / sqrt(6)."""
    res = model.inverse_dynamics(robot.home_pose, np.zeros(5), np.zeros(5))
    assert np.allclose(res.internal_direction[0], INTERNAL_SIGN_REFERENCE / np.sqrt(6.0),
                       atol=1e-12)


def test_static_forces_carry_the_weight(robot, model):
    """At home at rest, sum_i J_H[i, z] u_i is the weight of every body that moves with z."""
    res = model.inverse_dynamics(robot.home_pose, np.zeros(5), np.zeros(5))
    g = robot.params.inertia.gravity
    # The upper rod of the middle branch and its cross pivot at the base: a vertical platform
    # motion does not move them, so theirs is the one weight the sliders do not carry.
    moving = (robot.total_mass - robot.params.inertia.middle_upper_mass
              - robot.params.inertia.cross_mass)
    jz = robot.jacobian(robot.home_pose)[:, 2]
    for lam in (0.0, 250.0, -400.0):
        u = res.with_internal(lam)[0]
        assert np.isclose(jz @ u, moving * g, rtol=REL_TOL)
    assert np.allclose(res.forces[0], moving * g / 6.0, rtol=REL_TOL)
    # The links hang the platform: each pulls its hinge up, so the platform pulls the tips down.
    assert np.all(res.closure_forces[0][:, 2] < 0.0)


def test_vertical_force_acts_like_platform_weight(robot, model):
    """A downward force m g at O_B changes u* as adding m to the platform mass does (at rest)."""
    extra = 7.5  # [kg]
    p = robot.params
    heavier = Robot.from_params(dataclasses.replace(
        p, inertia=dataclasses.replace(p.inertia, platform_mass=p.inertia.platform_mass + extra)))
    other = PinocchioModel(heavier)
    assert other.urdf_path is None  # not the committed description: generated for it
    pose, _, _ = random_states(robot, 10, seed=7)
    zero = np.zeros_like(pose)
    force = np.array([0.0, 0.0, -extra * p.inertia.gravity])
    with_force = model.inverse_dynamics(pose, zero, zero, PlatformWrench(force, np.zeros(3)))
    with_mass = other.inverse_dynamics(pose, zero, zero)
    assert np.allclose(with_force.forces, with_mass.forces, rtol=REL_TOL, atol=1e-9)
    assert np.allclose(with_force.rhs, with_mass.rhs, rtol=REL_TOL, atol=1e-9)
    at_home = model.inverse_dynamics(robot.home_pose, np.zeros(5), np.zeros(5),
                                     PlatformWrench(force, np.zeros(3)))
    base = model.inverse_dynamics(robot.home_pose, np.zeros(5), np.zeros(5))
    assert np.allclose(at_home.forces - base.forces, extra * p.inertia.gravity / 6.0)


def test_wrench_matches_rnea_fext(robot, model):
    """The wrench's generalised force equals rnea's fext on the platform joint (LOCAL frame)."""
    rng = np.random.default_rng(8)
    pose, vel, acc = random_states(robot, 4, seed=8)
    force, moment = rng.normal(size=(4, 3)) * 50.0, rng.normal(size=(4, 3)) * 5.0
    res = model.inverse_dynamics(pose, vel, acc, PlatformWrench(force, moment))
    q, v, a = model.full_state(pose, vel, acc)
    N = model.null_space_basis(pose)
    m, d = model.model, model.model.createData()
    jid = m.getJointId(pm_module.PLATFORM_JOINT)
    for k in range(4):
        pin.forwardKinematics(m, d, q[k])
        Rt = d.oMi[jid].rotation.T
        fext = pin.StdVec_Force()
        for _ in range(m.njoints):
            fext.append(pin.Force.Zero())
        fext[jid] = pin.Force(Rt @ force[k], Rt @ moment[k])
        tau = pin.rnea(m, d, q[k], v[k], a[k], fext)
        assert np.allclose(res.rhs[k], N[k].T @ tau, rtol=REL_TOL, atol=1e-9)
        # The plant applies the same wrench: u* under it reproduces the acceleration.
        fd = model.forward_dynamics(q[k], v[k], res.forces[k],
                                    wrench=PlatformWrench(force[k], moment[k]))
        assert np.max(np.abs(fd.acc - a[k])) < ROUND_TRIP_TOL * np.max(np.abs(a[k]))


def test_armature_adds_reflected_inertia(robot):
    """Slider armature m_a adds m_a * slider acc to the force, in ID and in constraintDynamics."""
    plain = PinocchioModel(robot)
    geared = PinocchioModel(robot, slider_armature=ROTOR_ARMATURE)
    assert np.allclose(geared.slider_armature, ROTOR_ARMATURE)
    pose, vel, acc = random_states(robot, 10, seed=9)
    r0 = plain.inverse_dynamics(pose, vel, acc)
    ra = geared.inverse_dynamics(pose, vel, acc)
    q, v, a = plain.full_state(pose, vel, acc)
    extra = ROTOR_ARMATURE * a[:, plain.slider_v_indices]          # [N]
    # u*_a - u*_0 - m_a a_s lies along n: it solves the same projected equation.
    diff = ra.forces - r0.forces - extra
    assert np.max(np.abs(np.einsum("nij,nj->ni", ra.G, diff))) < REL_TOL * np.abs(extra).max()
    for k in range(10):
        fd = geared.forward_dynamics(q[k], v[k], r0.forces[k] + extra[k])
        assert np.max(np.abs(fd.acc - a[k])) < ROUND_TRIP_TOL * np.max(np.abs(a[k]))
        slow = geared.forward_dynamics(q[k], v[k], r0.forces[k])
        assert np.max(np.abs(slow.acc - a[k])) > 1e3 * ROUND_TRIP_TOL * np.max(np.abs(a[k]))
    geared.set_armature(0.0)
    assert np.allclose(geared.inverse_dynamics(pose, vel, acc).forces, r0.forces)


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_passive_simulation_keeps_loops_closed_and_energy(robot, model, dt):
    """Undamped 1 s run under constant holding forces: closures stay shut, energy is kept."""
    # u = 0 would drop the robot out of its workspace; hold it with the static u* at home and
    # start off the equilibrium (offset pose, non-zero rates): the motion is the perturbation.
    u = model.inverse_dynamics(robot.home_pose, np.zeros(5), np.zeros(5)).forces[0]
    start = robot.home_pose + np.array([0.005, 0.0, 0.005, 0.02, 0.0])
    q, v, _ = model.full_state(start, np.array([0.02, -0.01, 0.02, 0.05, -0.05]))
    sim = model.passive_simulation(q[0], v[0], duration=1.0, dt=dt, u=u)
    assert sim.time[-1] == pytest.approx(1.0) and len(sim.time) == round(1.0 / dt) + 1
    assert np.max(sim.closure_error) < SIM_CLOSURE_TOL
    assert sim.energy_drift < SIM_ENERGY_TOL * (dt / 1e-3)
    assert np.ptp(sim.kinetic) > 0.5 * np.max(sim.kinetic)  # it really moves
    poses = robot.forward_kinematics(sim.q[::50][:, model.slider_v_indices], tol=1e-7)
    assert robot.workspace_report(poses).valid.all()


def test_baumgarte_pulls_an_open_loop_shut(robot):
    """With stabilisation a 1e-4 m closure error decays; without, it persists."""
    u_static = PinocchioModel(robot).inverse_dynamics(robot.home_pose, np.zeros(5),
                                                      np.zeros(5)).forces[0]
    errors = {}
    for name, settings in (("on", ConstraintSettings()),
                           ("off", ConstraintSettings(baumgarte_kp=0.0, baumgarte_kd=0.0))):
        m = PinocchioModel(robot, settings=settings)
        q, v, _ = m.full_state(robot.home_pose)
        q, v = q[0].copy(), v[0]
        q[m.slider_v_indices[0]] += 1e-4
        for _ in range(200):
            q, v, res = m.step(q, v, u_static, 1e-3)
        errors[name] = res.position_residual
    assert errors["on"] < 1e-6 < 5e-5 < errors["off"]


def test_regenerates_a_missing_description(robot, model, tmp_path, monkeypatch):
    """Without the repository's urdf/ folder the description is generated and gives the same ID."""
    monkeypatch.setattr(pm_module, "repo_urdf_dir", lambda: tmp_path)
    fresh = PinocchioModel(robot)
    assert fresh.urdf_path is None
    pose, vel, acc = random_states(robot, 5, seed=10)
    assert np.allclose(fresh.inverse_dynamics(pose, vel, acc).forces,
                       model.inverse_dynamics(pose, vel, acc).forces, rtol=1e-12, atol=1e-9)


def test_bad_inputs_raise_input_error(robot, model):
    """Wrong shapes and NaN raise InputError in every entry point."""
    pose, vel, acc = random_states(robot, 3, seed=11)
    q, v, _ = model.full_state(pose)
    with pytest.raises(InputError):
        model.inverse_dynamics(pose[:, :4], vel, acc)
    with pytest.raises(InputError):
        model.inverse_dynamics(pose, vel[:2], acc)
    bad = pose.copy()
    bad[1, 3] = np.nan
    with pytest.raises(InputError):
        model.inverse_dynamics(bad, vel, acc)
    with pytest.raises(InputError):
        model.inverse_dynamics(pose, vel, acc, PlatformWrench(np.zeros(2), np.zeros(3)))
    with pytest.raises(InputError):
        model.forward_dynamics(q[0][:-1], v[0], np.zeros(6))
    with pytest.raises(InputError):
        model.forward_dynamics(q[0], v[0], np.array([0, 0, np.nan, 0, 0, 0]))
    with pytest.raises(InputError):
        model.forward_dynamics(q[0], v[0], np.zeros(5))
    with pytest.raises(InputError):
        model.step(q[0], v[0], np.zeros(6), dt=0.0)
    with pytest.raises(InputError):
        model.closure_residuals(q[:, :10])
    with pytest.raises(InputError):
        model.set_armature(-1.0)
    with pytest.raises(ParameterError):
        ConstraintSettings(mu=0.0)


def test_pose_outside_workspace_raises(robot, model):
    """A pose the legs cannot reach raises WorkspaceError (from the kinematics)."""
    far = robot.home_pose + np.array([0.4, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(WorkspaceError):
        model.inverse_dynamics(far, np.zeros(5), np.zeros(5))
    with pytest.raises(WorkspaceError):
        model.full_state(far)


def test_models_of_one_urdf_do_not_share_state(robot):
    """The parsed URDF is cached, but each PinocchioModel owns its copy (armature stays apart)."""
    a, b = PinocchioModel(robot), PinocchioModel(robot)
    assert a.model is not b.model
    a.set_armature(50.0)
    assert np.all(a.slider_armature == 50.0) and np.all(b.slider_armature == 0.0)
    assert np.all(PinocchioModel(robot).slider_armature == 0.0)
