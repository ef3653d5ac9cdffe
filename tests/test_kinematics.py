"""Kinematics: IK/FK identity, Jacobians against finite differences, workspace checks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import random_states

from pusupu.description.kinematics import euler_rate_matrix, rotation
from pusupu.description.robot import Robot
from pusupu.errors import ConvergenceError, InputError, WorkspaceError

FK_TOL = 1e-10  # [m, rad]
FD_STEP = 1e-6
FD_TOL = 1e-7


def test_ik_fk_identity_at_500_random_poses(robot):
    """Forward kinematics inverts inverse kinematics at 500 seeded workspace poses."""
    pose, _, _ = random_states(robot, 500, seed=1)
    sliders = robot.inverse_kinematics(pose)
    back = robot.forward_kinematics(sliders)
    assert np.max(np.abs(back - pose)) < FK_TOL


def test_single_pose_shapes(robot):
    """A single pose in gives unbatched arrays out."""
    assert robot.inverse_kinematics(robot.home_pose).shape == (6,)
    assert robot.jacobian(robot.home_pose).shape == (6, 5)
    assert robot.forward_kinematics(robot.inverse_kinematics(robot.home_pose)).shape == (5,)


def test_jacobian_matches_finite_differences(robot):
    """J_H equals central finite differences of the inverse kinematics, column by column."""
    pose, _, _ = random_states(robot, 40, seed=2)
    J = robot.jacobian(pose)
    for k in range(5):
        dp = np.zeros(5)
        dp[k] = FD_STEP
        fd = (robot.inverse_kinematics(pose + dp) - robot.inverse_kinematics(pose - dp)) / (
            2 * FD_STEP)
        assert np.max(np.abs(fd - J[:, :, k])) < FD_TOL


def test_acceleration_term_matches_finite_differences(robot):
    """dJ/dt qdot + J qddot equals the second derivative of the slider positions along a path."""
    pose, vel, acc = random_states(robot, 40, seed=3)
    h = 1e-4
    ls = [robot.inverse_kinematics(pose + vel * t + 0.5 * acc * t * t) for t in (-h, 0.0, h)]
    fd = (ls[0] - 2 * ls[1] + ls[2]) / h**2
    J = robot.jacobian(pose)
    model = robot.jacobian_derivative_term(pose, vel) + np.einsum("nij,nj->ni", J, acc)
    assert np.max(np.abs(fd - model)) < 1e-5


def test_angular_velocity_matches_rotation_derivative(robot):
    """The angular velocity from J_d (with the corrected element (2, 3)) equals vee(dR/dt R^T)."""
    pose, vel, _ = random_states(robot, 20, seed=4)
    m0 = robot.motion(pose, vel)
    Rp = robot.motion(pose + FD_STEP * vel).R
    Rm = robot.motion(pose - FD_STEP * vel).R
    Om = np.einsum("nij,nkj->nik", (Rp - Rm) / (2 * FD_STEP), m0.R)
    w = np.stack([Om[:, 2, 1], Om[:, 0, 2], Om[:, 1, 0]], axis=1)
    assert np.max(np.abs(w - m0.omega)) < FD_TOL


def test_jd_erratum_element():
    """J_d(2, 3) is -sin(alpha) cos(beta), not the paper's printed -sin(alpha)."""
    a, b = np.array([0.3]), np.array([0.4])
    assert np.isclose(euler_rate_matrix(a, b)[0, 1, 2], -np.sin(0.3) * np.cos(0.4))


def test_middle_branch_fixes_the_spin(robot):
    """The UPU branch's joint angles reproduce the platform orientation R = Rx Ry Rz(gamma)."""
    pose, _, _ = random_states(robot, 50, seed=5)
    m = robot.motion(pose)
    th1, th2, _, th4, th5 = m.middle.q.T
    Rm = rotation(th1, th2 + th4, np.zeros_like(th1)) @ rotation(th5, np.zeros_like(th1),
                                                                 np.zeros_like(th1))
    assert np.max(np.abs(Rm - m.R)) < 1e-12


def test_home_layout_properties(robot):
    """At home: links ~49 deg from horizontal, cond(J_H) ~3, null space of J_H^T alternating."""
    m = robot.motion(robot.home_pose)
    elev = np.degrees(np.arcsin(-m.n[0, :, 2]))
    assert np.allclose(elev, elev[0]) and 45.0 < elev[0] < 53.0
    rep = robot.workspace_report(robot.home_pose)
    assert 2.0 < rep.condition[0] < 3.5
    _, _, vt = np.linalg.svd(m.jacobian[0].T)
    null = vt[-1] / vt[-1][1]
    assert np.allclose(null, [-1, 1, -1, 1, -1, 1], atol=1e-12)


def _literal_paper_robot(robot) -> Robot:
    g = dataclasses.replace(robot.params.geometry, rail_radius=robot.params.geometry.frame_radius,
                            hinge_azimuths_deg=robot.params.geometry.rail_azimuths_deg)
    return Robot.from_params(dataclasses.replace(robot.params, geometry=g))


def test_literal_paper_layout_is_degenerate(robot):
    """U-joints on R = 500 mm facing hinges on r = 135 mm: <= 6 mm reach margin, singular J_H."""
    lit = _literal_paper_robot(robot)
    rep = lit.workspace_report(lit.home_pose)
    g = robot.params.geometry
    assert np.all(rep.reach_margin[0] <= g.link_length - (g.frame_radius - g.platform_radius)
                  + 1e-12)
    assert rep.reach_margin[0].max() < 0.0061
    assert rep.condition[0] > 1e12
    # A 1 cm sideways move is already out of reach for some leg.
    shifted = lit.home_pose + np.array([0.01, 0, 0, 0, 0])
    assert not lit.workspace_report(shifted).valid[0]
    # Our layout keeps > 90 mm of reach margin and a small condition number 5 cm off home.
    ours = robot.workspace_report(robot.home_pose + np.array([0.05, 0, 0, 0, 0]))
    assert ours.valid[0] and ours.reach_margin.min() > 0.09 and ours.condition[0] < 5.0


def test_outside_workspace_error_names_legs_and_sample(robot):
    """A pose beyond reach raises WorkspaceError naming the sample, the legs and the margin."""
    poses = np.tile(robot.home_pose, (3, 1))
    poses[2, 0] = 0.4
    with pytest.raises(WorkspaceError) as info:
        robot.inverse_kinematics(poses)
    err = info.value
    assert err.sample == 2 and len(err.legs) > 0 and err.margin is not None
    assert "sample 2" in str(err) and "leg" in str(err)


def test_stroke_limit_error(robot):
    """A pose that drives sliders past the rail end is rejected with the legs named."""
    p = robot.home_pose.copy()
    p[2] = -0.88
    with pytest.raises(WorkspaceError, match="stroke"):
        robot.inverse_kinematics(p)


def test_platform_above_base_rejected(robot):
    """The platform hangs below the fixed frame; z >= 0 is an error, not NaN."""
    p = robot.home_pose.copy()
    p[2] = 0.1
    with pytest.raises(WorkspaceError, match="z < 0"):
        robot.inverse_kinematics(p)


@pytest.mark.parametrize("bad", [np.zeros(4), np.zeros((3, 6)), [[0, 0, np.nan, 0, 0]],
                                 [0, 0, -0.6, np.inf, 0], np.zeros((0, 5))])
def test_bad_pose_input(robot, bad):
    """Wrong shapes, empty batches and NaN/inf poses raise InputError."""
    with pytest.raises(InputError):
        robot.inverse_kinematics(bad)


def test_nan_error_names_sample_and_column(robot):
    """The NaN error says which sample and which column."""
    p = np.tile(robot.home_pose, (4, 1))
    p[3, 4] = np.nan
    with pytest.raises(InputError, match="sample 3, column 4"):
        robot.jacobian(p)


def test_fk_inconsistent_sliders_raise(robot):
    """Six slider values that no pose can produce make FK raise, not return a wrong pose."""
    s = robot.inverse_kinematics(robot.home_pose).copy()
    s[0] += 0.02  # 2 cm on one leg only: the internal-force direction, not a motion
    s[1] -= 0.02
    with pytest.raises(ConvergenceError, match="sample 0"):
        robot.forward_kinematics(s)


def test_pose_from_middle_joints_inverts_the_branch(robot):
    """The middle branch's forward kinematics recovers the pose from its joint values."""
    from pusupu.description.kinematics import pose_from_middle_joints

    pose, _, _ = random_states(robot, 100, seed=6)
    q, _, _ = robot.tree_state(pose)
    assert np.max(np.abs(pose_from_middle_joints(q[:, :5]) - pose)) < 1e-12


def test_middle_pose_scalar_path_equals_batch(robot):
    """The scalar middle_pose gives the batch pose_from_middle_joints at every sample."""
    from pusupu.description.kinematics import middle_pose, pose_from_middle_joints

    rng = np.random.default_rng(7)
    pose = robot.home_pose + rng.uniform(-1, 1, (50, 5)) * np.array([0.05, 0.05, 0.05, 0.1, 0.1])
    qm = robot.tree_state(pose)[0][:, :5]
    batch = pose_from_middle_joints(qm)
    for k in range(pose.shape[0]):
        np.testing.assert_allclose(middle_pose(qm[k]), batch[k], rtol=0, atol=1e-15)
