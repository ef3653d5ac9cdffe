"""The desired motion of a scenario build: computed once per key, shared read-only, exact."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pusupu.description.trajectory_file import desired_path
from pusupu.dynamics import KaneModel
from pusupu.simulation import SimulationSettings, build_scenario
from pusupu.simulation.desired_motion import CACHE_PER_ROBOT, desired_motion

DT = 1e-3
STEPS = 500


def _motion(robot, trajectory="reference", speed=1.0, dt=DT, steps=STEPS):
    return desired_motion(robot, desired_path(robot, trajectory, speed, 1.0), trajectory,
                          speed, 1.0, dt, steps)


def test_equals_the_batched_model(robot):
    """The arrays are Kane's batch over the sampled path, exactly (a cache changes no bit)."""
    m = _motion(robot, speed=1.5)
    pose, vel, acc = desired_path(robot, "reference", 1.5, 1.0).evaluate(
        np.arange(STEPS + 1) * DT)
    kane = KaneModel(robot)
    ident = kane.inverse_dynamics(pose, vel, acc)
    s, v, a = kane.slider_motion(pose, vel, acc)
    for got, want in ((m.pose, pose), (m.vel, vel), (m.acc, acc), (m.forces, ident.forces),
                      (m.internal_direction, ident.internal_direction), (m.sliders, s),
                      (m.slider_rates, v), (m.slider_accelerations, a)):
        assert np.array_equal(got, want)


def test_shared_read_only_and_keyed(robot):
    """The same key gives the same object, read-only; another dt, speed or robot another."""
    m = _motion(robot)
    assert _motion(robot) is m
    for a in (getattr(m, f.name) for f in dataclasses.fields(m)):
        assert not a.flags.writeable
        with pytest.raises(ValueError):
            a[0] = 0.0
    assert _motion(robot, dt=2 * DT, steps=STEPS // 2) is not m
    assert _motion(robot, speed=2.0) is not m
    other = dataclasses.replace(robot)  # equal parameters, another object: its own entry
    assert _motion(other) is not m and np.array_equal(_motion(other).forces, m.forces)


def test_bounded(robot):
    """At most CACHE_PER_ROBOT motions per robot are kept: the oldest is computed again."""
    first = _motion(robot, steps=101)
    for k in range(CACHE_PER_ROBOT):
        _motion(robot, steps=102 + k)
    again = _motion(robot, steps=101)
    assert again is not first and np.array_equal(again.forces, first.forces)


def test_scenarios_share_it_and_stay_writable_where_they_own(robot):
    """Two builds of one path share its arrays; a scenario's own signals are its own."""
    a = build_scenario(robot, SimulationSettings(duration=0.2, controller="force-pi"))
    b = build_scenario(robot, SimulationSettings(duration=0.2, controller="fuzzy-pi"))
    assert a.forces_theory is b.forces_theory and a.pose_desired is b.pose_desired
    assert a.branch6.noise is not b.branch6.noise


def test_threads_asking_at_once_compute_it_once(robot, monkeypatch):
    """Threads asking for one new key at the same moment get one object, computed once."""
    import threading
    from concurrent.futures import ThreadPoolExecutor

    import pusupu.simulation.desired_motion as dm

    computed = []
    start = threading.Barrier(4)
    compute = dm._compute

    def counted(*args):
        computed.append(args[3])
        return compute(*args)

    def ask(_):
        start.wait()  # all four threads ask together
        return _motion(robot, speed=1.25, steps=303)

    monkeypatch.setattr(dm, "_compute", counted)
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(ask, range(4)))
    assert computed == [303] and all(m is got[0] for m in got)
