"""Kane's-method model: the solution set, statics, external wrench, bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import random_states

from pusupu.description.robot import Robot
from pusupu.dynamics import INTERNAL_SIGN_REFERENCE, PlatformWrench
from pusupu.dynamics.kane import ENGINES, KaneModel
from pusupu.errors import InputError, WorkspaceError

REL_TOL = 1e-10


@pytest.fixture(scope="module", params=ENGINES)
def kane(robot, request):
    """Every test runs on the compiled Kane and on the numpy reference."""
    return KaneModel(robot, engine=request.param)


def test_solution_set_properties(robot, kane):
    """u* solves G u = F', n is a signed unit null vector of G, and u* is normal to n."""
    pose, vel, acc = random_states(robot, 200, seed=21)
    res = kane.inverse_dynamics(pose, vel, acc)
    scale = np.abs(res.forces).max()
    assert np.max(np.abs(res.residual(res.forces))) < REL_TOL * scale
    assert np.max(np.abs(np.einsum("nij,nj->ni", res.G, res.internal_direction))) < 1e-12
    assert np.allclose(np.linalg.norm(res.internal_direction, axis=1), 1.0)
    assert np.all(res.internal_direction @ INTERNAL_SIGN_REFERENCE > 0)
    assert np.max(np.abs(res.internal_component(res.forces))) < REL_TOL * scale
    # Any point of the line also solves the dynamics.
    assert np.max(np.abs(res.residual(res.with_internal(np.full(200, 500.0))))) < 1e-9 * scale


def test_static_vertical_equilibrium_at_home(robot, kane):
    """At home at rest, the z row of Kane's equation is the weight carried by virtual work."""
    res = kane.inverse_dynamics(robot.home_pose, np.zeros(5), np.zeros(5))
    J = robot.jacobian(robot.home_pose)[:, 2]
    p = robot.params.inertia
    # The lower middle cross moves with the platform; each leg's cross with its slider.
    expected = p.gravity * (p.platform_mass + p.middle_lower_mass + p.cross_mass
                            + np.sum((p.slider_mass + p.cross_mass) * J)
                            + np.sum(p.link_mass * (J + 1) / 2))
    assert np.isclose(res.forces[0] @ J, expected, rtol=1e-12)
    assert np.allclose(res.forces[0], res.forces[0, 0], rtol=1e-12)  # symmetric layout
    assert np.allclose(res.internal_direction[0], INTERNAL_SIGN_REFERENCE / np.sqrt(6))


def test_vertical_force_equals_added_platform_mass(robot, kane):
    """A static downward force m g on the platform acts like m more platform mass."""
    pose, _, _ = random_states(robot, 20, seed=22)
    zero = np.zeros_like(pose)
    extra = 7.5  # [kg]
    heavier = Robot.from_params(dataclasses.replace(robot.params, inertia=dataclasses.replace(
        robot.params.inertia, platform_mass=robot.params.inertia.platform_mass + extra)))
    w = PlatformWrench(force=np.array([0.0, 0.0, -extra * robot.params.inertia.gravity]),
                       moment=np.zeros(3))
    a = kane.inverse_dynamics(pose, zero, zero, w).forces
    b = KaneModel(heavier).inverse_dynamics(pose, zero, zero).forces
    assert np.max(np.abs(a - b)) < 1e-10 * np.abs(b).max()


def test_spin_moment_is_reacted_by_the_middle_branch(robot, kane):
    """At home a pure moment about z needs no actuator force: the UPU branch takes it."""
    z = np.zeros(5)
    base = kane.inverse_dynamics(robot.home_pose, z, z).forces
    w = PlatformWrench(force=np.zeros(3), moment=np.array([0.0, 0.0, 50.0]))
    assert np.allclose(kane.inverse_dynamics(robot.home_pose, z, z, w).forces, base, atol=1e-9)


def test_tilt_moment_changes_forces_antisymmetrically(robot, kane):
    """At home a moment about x changes the force sum by nothing and the forces by a pattern."""
    z = np.zeros(5)
    base = kane.inverse_dynamics(robot.home_pose, z, z).forces[0]
    w = PlatformWrench(force=np.zeros(3), moment=np.array([20.0, 0.0, 0.0]))
    du = kane.inverse_dynamics(robot.home_pose, z, z, w).forces[0] - base
    assert np.abs(du).max() > 1.0 and abs(du.sum()) < 1e-9


def test_batch_equals_single_samples(robot, kane):
    """Vectorised results equal one-sample calls (no cross-talk between samples)."""
    pose, vel, acc = random_states(robot, 5, seed=23)
    batch = kane.inverse_dynamics(pose, vel, acc).forces
    single = np.vstack([kane.inverse_dynamics(pose[k], vel[k], acc[k]).forces
                        for k in range(5)])
    assert np.allclose(batch, single, rtol=1e-13, atol=1e-10)


def test_bad_inputs(robot, kane):
    """Wrong shapes, mismatched batches, NaN and out-of-workspace poses raise clear errors."""
    z = np.zeros(5)
    with pytest.raises(InputError, match="vel"):
        kane.inverse_dynamics(robot.home_pose, np.zeros(4), z)
    with pytest.raises(InputError, match="same number of samples"):
        kane.inverse_dynamics(np.tile(robot.home_pose, (3, 1)), np.zeros((2, 5)),
                              np.zeros((3, 5)))
    with pytest.raises(InputError, match="acc"):
        kane.inverse_dynamics(robot.home_pose, z, [0, 0, np.nan, 0, 0])
    with pytest.raises(WorkspaceError):
        kane.inverse_dynamics(robot.home_pose + np.array([0.5, 0, 0, 0, 0]), z, z)
    with pytest.raises(InputError, match="wrench.force"):
        kane.inverse_dynamics(robot.home_pose, z, z, PlatformWrench(np.zeros(2), np.zeros(3)))
