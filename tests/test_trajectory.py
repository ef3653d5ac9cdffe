"""Reference trajectories: sampling, reachability, analytic derivatives, rest to rest."""

from __future__ import annotations

import numpy as np
import pytest

from pusupu.description.trajectory import TrajectorySpec
from pusupu.errors import InputError


def test_paper_sampling(reference):
    """1400 samples over 7 s: one every 5 ms (200 Hz), the paper's m = 1400."""
    assert reference.t.size == 1400
    assert np.allclose(np.diff(reference.t), 0.005)
    assert reference.spec.duration == 7.0


def test_reachable_with_margin(robot, reference, validation):
    """Both trajectories stay inside the workspace with margin and well conditioned."""
    for tr in (reference, validation):
        rep = robot.check_workspace(tr.pose)
        assert rep.reach_margin.min() > 0.05 and rep.condition.max() < 4.0


def test_all_five_dof_move(reference):
    """Every task coordinate moves: a few cm of translation and a few degrees of tilt."""
    span = reference.pose.max(axis=0) - reference.pose.min(axis=0)
    assert np.all(span[:3] >= 0.015) and np.all(span[:3] <= 0.1)
    assert np.all(np.degrees(span[3:]) >= 2.0) and np.all(np.degrees(span[3:]) <= 10.0)


def test_derivatives_are_consistent(reference):
    """The analytic velocity and acceleration equal finite differences of the analytic pose."""
    spec = reference.spec
    t = np.linspace(0.01, 6.99, 300)
    h = 1e-5
    p0, v0, a0 = spec.evaluate(t)
    pp, vp, _ = spec.evaluate(t + h)
    pm, vm, _ = spec.evaluate(t - h)
    assert np.max(np.abs((pp - pm) / (2 * h) - v0)) < 1e-7
    assert np.max(np.abs((vp - vm) / (2 * h) - a0)) < 1e-6


def test_rest_to_rest_and_closed(reference):
    """Velocity and acceleration vanish at both ends and the path ends where it starts."""
    p0, v0, a0 = reference.spec.evaluate(np.array([0.0, 7.0]))
    assert np.allclose(v0, 0.0, atol=1e-15) and np.allclose(a0, 0.0, atol=1e-15)
    assert np.allclose(p0[0], p0[1], atol=1e-12)


def test_validation_differs_and_stays_in_training_ranges(reference, validation):
    """The held-out trajectory is another path inside the reference's coordinate ranges."""
    assert np.max(np.abs(validation.pose - reference.pose)) > 0.005
    lo, hi = reference.pose.min(axis=0), reference.pose.max(axis=0)
    assert np.all(validation.pose >= lo - 1e-12) and np.all(validation.pose <= hi + 1e-12)


def test_bad_spec():
    """A spec with the wrong number of coordinates or a non-positive duration is rejected."""
    with pytest.raises(InputError, match="amplitudes"):
        TrajectorySpec("x", 7.0, (0,) * 5, (0,) * 4, (1,) * 5, (0,) * 5)
    with pytest.raises(InputError, match="duration"):
        TrajectorySpec("x", 0.0, (0,) * 5, (0,) * 5, (1,) * 5, (0,) * 5)
