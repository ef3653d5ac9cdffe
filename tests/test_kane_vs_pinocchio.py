"""Cross-validation: Kane's-method model against the Pinocchio constrained reference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import random_states

from pusupu.description.robot import Robot
from pusupu.dynamics import KaneModel, PinocchioModel, PlatformWrench
from pusupu.dynamics.kane import ENGINES

#: Agreement of u* relative to max |u*| (the issue's bound).
AGREE_TOL = 1e-9
#: Forward-dynamics round trip, relative to the largest tree acceleration.
ROUND_TRIP_TOL = 1e-6


#: Inertias far above the shipped tiny ones (kg, kg m^2), so that every term beyond the paper's
#: (rod spin about its axis, cross mass and turn) weighs well above AGREE_TOL. The slow
#: trajectories spin the rods little: 1e-2 kg m^2 moves u* there by ~3e-5 N (70x the tolerance).
HEAVY = {
    "spinning-rods": {"rod_axial_inertia": 1e-2},
    "heavy-crosses": {"cross_mass": 0.5, "cross_inertia": 2e-4},
    "both": {"rod_axial_inertia": 1e-2, "cross_mass": 0.5, "cross_inertia": 2e-4},
}
#: How far (in units of the agreement tolerance) each variant's u* must be from the shipped one.
VARIANT_MARGIN = 10.0


@pytest.fixture(scope="module", params=ENGINES)
def models(robot, request):
    """Every comparison runs with the compiled Kane and with the numpy reference."""
    return {"kane": KaneModel(robot, engine=request.param), "pinocchio": PinocchioModel(robot)}


def _variant(robot, **inertia) -> Robot:
    p = robot.params
    return Robot.from_params(dataclasses.replace(p, inertia=dataclasses.replace(p.inertia,
                                                                                **inertia)))


@pytest.fixture(scope="module", params=ENGINES)
def heavy_models(robot, request):
    """The heavy variants, with the compiled Kane and with the numpy reference."""
    out = {}
    for name, change in HEAVY.items():
        r = _variant(robot, **change)
        out[name] = {"kane": KaneModel(r, engine=request.param), "pinocchio": PinocchioModel(r)}
    return out


def _wrenches(n: int, seed: int):
    rng = np.random.default_rng(seed)
    return [None, PlatformWrench(force=rng.normal(size=(n, 3)) * 50.0,
                                 moment=rng.normal(size=(n, 3)) * 10.0)]


def _states(robot, reference, validation, kind):
    if kind == "random":
        return random_states(robot, 250, seed=31)
    tr = reference if kind == "reference" else validation
    return tr.pose, tr.vel, tr.acc


def _agree(a, b):
    scale = np.abs(b.forces).max()
    assert np.max(np.abs(a.forces - b.forces)) < AGREE_TOL * scale
    assert np.max(np.abs(a.internal_direction - b.internal_direction)) < 1e-9
    # Each model's u* satisfies the other's equations.
    rscale = np.abs(b.rhs).max()
    assert np.max(np.abs(b.residual(a.forces))) < AGREE_TOL * rscale
    assert np.max(np.abs(a.residual(b.forces))) < AGREE_TOL * rscale


@pytest.mark.parametrize("kind", ["random", "reference", "validation"])
@pytest.mark.parametrize("with_wrench", [False, True])
def test_min_norm_forces_agree(robot, reference, validation, models, kind, with_wrench):
    """Kane and Pinocchio give the same u* and n (with and without an external wrench)."""
    pose, vel, acc = _states(robot, reference, validation, kind)
    w = _wrenches(pose.shape[0], seed=32)[int(with_wrench)]
    _agree(models["kane"].inverse_dynamics(pose, vel, acc, w),
           models["pinocchio"].inverse_dynamics(pose, vel, acc, w))


@pytest.mark.parametrize("kind", ["random", "reference", "validation"])
@pytest.mark.parametrize("variant", list(HEAVY))
def test_forces_agree_with_heavy_crosses_and_spinning_rods(robot, reference, validation, models,
                                                            heavy_models, variant, kind):
    """Kane stays exact (u*, n to round-off) for large cross masses and rod axial inertias."""
    pose, vel, acc = _states(robot, reference, validation, kind)
    w = _wrenches(pose.shape[0], seed=35)[1]
    kane = heavy_models[variant]["kane"].inverse_dynamics(pose, vel, acc, w)
    _agree(kane, heavy_models[variant]["pinocchio"].inverse_dynamics(pose, vel, acc, w))
    # The variant really differs from the shipped robot: the agreement is not the old one.
    shipped = models["kane"].inverse_dynamics(pose, vel, acc, w)
    assert np.max(np.abs(kane.forces - shipped.forces)) > VARIANT_MARGIN * AGREE_TOL * np.abs(
        shipped.forces).max()


def test_static_forces_agree(robot, models):
    """Gravity-only statics agree at random poses."""
    pose, _, _ = random_states(robot, 200, seed=33)
    z = np.zeros_like(pose)
    _agree(models["kane"].inverse_dynamics(pose, z, z),
           models["pinocchio"].inverse_dynamics(pose, z, z))


@pytest.mark.parametrize("lam", [0.0, 300.0])
def test_round_trip_through_constraint_dynamics(robot, models, lam):
    """Pinocchio's constraintDynamics under Kane's u* (+ internal force) gives the acceleration."""
    pm = models["pinocchio"]
    pose, vel, acc = random_states(robot, 30, seed=34)
    res = models["kane"].inverse_dynamics(pose, vel, acc)
    u = res.with_internal(np.full(30, lam))
    q, v, a = pm.full_state(pose, vel, acc)
    for k in range(30):
        fd = pm.forward_dynamics(q[k], v[k], u[k])
        assert np.max(np.abs(fd.acc - a[k])) < ROUND_TRIP_TOL * max(1.0, np.abs(a[k]).max())
