"""The compiled Kane inverse dynamics equals the numpy reference, errors included.

The C++ loop (src/core/kane.cpp) performs the numpy model's operations per sample in the same
order; only the association of a few sums differs (numpy reduces over legs and matrix rows in
its own order), so the results agree to a few ulp. Measured worst (2026-12-15) over the cases
below, the heavy-inertia variant included: 1.2e-15 relative on u*, 6.6e-16 on n, 4.4e-16 on G,
4.1e-16 on F'. ``REL_TOL`` = 1e-12.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import random_states

from pusupu.description.robot import Robot
from pusupu.dynamics import KaneModel, PlatformWrench
from pusupu.errors import CoreUnavailableError, InputError, WorkspaceError

#: Relative agreement of each result array (relative to its largest |value|).
REL_TOL = 1e-12
FIELDS = ("forces", "internal_direction", "G", "rhs")


@pytest.fixture(scope="module")
def engines(robot):
    return KaneModel(robot, engine="core"), KaneModel(robot, engine="numpy")


def _states(robot, reference, validation, kind):
    if kind == "random":
        return random_states(robot, 400, seed=41)
    tr = reference if kind == "reference" else validation
    return tr.pose, tr.vel, tr.acc


def _assert_same(a, b):
    assert a.model == b.model == "kane" and a.closure_forces is b.closure_forces is None
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape
        assert np.abs(x - y).max() <= REL_TOL * np.abs(y).max(), name


@pytest.mark.parametrize("kind", ["reference", "validation", "random"])
@pytest.mark.parametrize("with_wrench", [False, True])
def test_core_equals_numpy(robot, reference, validation, engines, kind, with_wrench):
    """u*, n, G and F' of the compiled Kane equal the numpy reference's to 1e-12 relative."""
    pose, vel, acc = _states(robot, reference, validation, kind)
    rng = np.random.default_rng(42)
    w = (PlatformWrench(force=rng.normal(size=(pose.shape[0], 3)) * 50.0,
                        moment=rng.normal(size=(pose.shape[0], 3)) * 10.0)
         if with_wrench else None)
    _assert_same(*(k.inverse_dynamics(pose, vel, acc, w) for k in engines))


def test_core_equals_numpy_with_heavy_crosses_and_spinning_rods(robot, reference):
    """With the cross and rod-spin terms far above the shipped ones, the engines still agree."""
    inertia = dataclasses.replace(robot.params.inertia, rod_axial_inertia=1e-2, cross_mass=0.5,
                                  cross_inertia=2e-4)
    heavy = Robot.from_params(dataclasses.replace(robot.params, inertia=inertia))
    pose, vel, acc = random_states(heavy, 400, seed=45)
    for p, v, a in ((pose, vel, acc), (reference.pose, reference.vel, reference.acc)):
        _assert_same(*(KaneModel(heavy, engine=e).inverse_dynamics(p, v, a)
                       for e in ("core", "numpy")))


def test_single_sample_and_constant_wrench(robot, engines):
    """A single (5,) state and a (3,) wrench broadcast alike in both engines."""
    w = PlatformWrench(force=np.array([1.0, -2.0, -30.0]), moment=np.array([0.5, 0.0, 2.0]))
    z = np.zeros(5)
    a, b = (k.inverse_dynamics(robot.home_pose, z, z, w) for k in engines)
    assert a.forces.shape == (1, 6)
    _assert_same(a, b)


def _with_max_condition(robot, bound: float) -> Robot:
    g = dataclasses.replace(robot.params.geometry, max_condition=bound)
    return Robot.from_params(dataclasses.replace(robot.params, geometry=g))


def test_exact_workspace_check_when_the_fast_bound_fails(robot):
    """Poses the cheap bound cannot clear (cond < 4 <= bound) pass the exact check alike."""
    strict = _with_max_condition(robot, 4.0)  # cond(J_H) ~2.8-3.3 here, its bound ~7.3
    pose, vel, acc = random_states(strict, 50, seed=43)
    _assert_same(*(KaneModel(strict, engine=e).inverse_dynamics(pose, vel, acc)
                   for e in ("core", "numpy")))


def _error(model, pose, vel=None, acc=None):
    vel = np.zeros_like(pose) if vel is None else vel
    acc = np.zeros_like(pose) if acc is None else acc
    with pytest.raises(WorkspaceError) as info:
        model.inverse_dynamics(pose, vel, acc)
    e = info.value
    return str(e), e.sample, e.legs, e.margin


@pytest.mark.parametrize("violation", ["reach", "stroke", "above", "singular"])
def test_workspace_errors_are_the_same(robot, reference, violation):
    """Out-of-workspace samples raise the same WorkspaceError (sample, legs, message)."""
    r = _with_max_condition(robot, 3.0) if violation == "singular" else robot
    pose = reference.pose.copy()
    k = 900
    if violation == "reach":
        pose[k, 0] = 0.5
    elif violation == "stroke":
        pose[k, 2] = -0.88
    elif violation == "above":
        pose[k, 2] = 0.1
    else:  # cond(J_H) reaches 3 somewhere in this box
        pose, _, _ = random_states(r, 400, seed=44)
    core, ref = (_error(KaneModel(r, engine=e), pose) for e in ("core", "numpy"))
    assert core == ref
    assert violation == "singular" or core[1] == k


def test_bad_engine_and_missing_extension(robot, monkeypatch):
    """An unknown engine is an InputError; a missing extension a CoreUnavailableError."""
    import sys

    import pusupu
    from pusupu import compiled

    with pytest.raises(InputError, match="engine"):
        KaneModel(robot, engine="fortran")
    monkeypatch.setattr(compiled, "_MODULE", None)
    monkeypatch.setitem(sys.modules, "pusupu._core", None)
    monkeypatch.delattr(pusupu, "_core")
    with pytest.raises(CoreUnavailableError, match="pip install -e"):
        KaneModel(robot)
    assert KaneModel(robot, engine="numpy").inverse_dynamics(
        robot.home_pose, np.zeros(5), np.zeros(5)).forces.shape == (1, 6)


@pytest.mark.parametrize("kind", ["reference", "random"])
def test_slider_motion_equals_the_kinematics(robot, reference, validation, engines, kind):
    """The compiled slider kinematics equal platform_motion's to 1e-12 relative."""
    pose, vel, acc = _states(robot, reference, validation, kind)
    mot = robot.motion(pose, vel, acc)
    for got, ref in zip(engines[0].slider_motion(pose, vel, acc),
                        (mot.sliders, mot.sliders_dot, mot.sliders_ddot), strict=True):
        assert np.abs(got - ref).max() <= REL_TOL * np.abs(ref).max()
