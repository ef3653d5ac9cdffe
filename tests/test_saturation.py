"""Drive saturation: current and bus-voltage limits on the current references, with anti-windup."""

from __future__ import annotations

import numpy as np
import pytest
from plant_robots import weak_misfit

from pusupu.actuators import ActuatorBank, BankMatrices, BankState
from pusupu.simulation import SimulationResult, SimulationSettings, internal_force, simulate

#: Largest overshoot of a limit: the reference is bounded at the start velocity of the step,
#: the held reference then moves with v+ (measured 2.4 % on the 1 mm misfit run, 2026-12-23).
OVERSHOOT = 0.05


@pytest.fixture(scope="module")
def pair(robot):
    plant = weak_misfit(robot)
    return {sat: simulate(robot, SimulationSettings(controller="position", duration=3.0,
                                                    saturation=sat),
                          plant_robot=plant, engine="python") for sat in (False, True)}


def test_current_stays_at_the_limit(pair):
    """With saturation the currents stop near the 1 A limit; without they pass it by far."""
    free, limited = pair[False], pair[True]
    assert np.abs(free.currents).max() > 2.0
    assert np.abs(limited.currents).max() <= 1.0 * (1 + OVERSHOOT)
    assert np.abs(internal_force(limited)).max() < 0.5 * np.abs(internal_force(free)).max()


def test_saturation_is_counted_and_dated(pair):
    """The steps on the limit and the first one are recorded per drive, none without it."""
    free, limited = pair[False], pair[True]
    assert free.saturated_steps == (0,) * 6 and free.first_saturation == (None,) * 6
    hit = [i for i, n in enumerate(limited.saturated_steps) if n > 0]
    assert hit and all(limited.first_saturation[i] is not None for i in hit)
    assert all(limited.first_saturation[i] is None for i in range(6) if i not in hit)
    # The drives that saturate are those whose current the free run takes past the limit.
    over = set(np.flatnonzero(np.abs(free.currents).max(axis=0) > 1.0))
    assert set(hit) <= over


def test_saturation_counts_survive_a_file(pair, tmp_path):
    """save/load keeps the saturation counts and first times."""
    back = SimulationResult.load(pair[True].save(tmp_path / "r.npz"))
    assert back.saturated_steps == pair[True].saturated_steps
    assert back.first_saturation == pair[True].first_saturation


def test_no_limit_reached_is_bit_for_bit_the_unsaturated_run(robot):
    """On the nominal plant no drive reaches 9 A: saturation on changes nothing, bit for bit."""
    runs = [simulate(robot, SimulationSettings(controller="force-pi", duration=0.5,
                                               saturation=sat), engine="python")
            for sat in (False, True)]
    assert runs[1].saturated_steps == (0,) * 6
    for name in ("forces_actual", "currents", "sliders", "pose_actual"):
        assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name)), name


def test_limit_freezes_the_speed_integral_and_drops_the_servo_gain(robot):
    """A saturated branch holds the bound, has no servo dF/dv+ and integrates nothing."""
    p = robot.params
    m = BankMatrices.from_params(p.motor, p.controller, 1e-3, saturation=True)
    bank = ActuatorBank.from_matrices(m, BankState.at_rest(np.zeros(6), p.motor, p.controller))
    s_ref = np.zeros(5)
    s = np.array([0.05, 0.0, 0.0, 0.0, 0.0])  # branch 1 50 mm off: far past the limit
    bank.prepare(s_ref, s, 0.0)
    bank.limit(np.zeros(6))
    assert bank.saturated.tolist() == [True] + [False] * 5
    back_emf = -m.force_per_amp * m.lam2[1] * m.screw_ratio
    assert bank.step_gain[0] == pytest.approx(back_emf)
    assert np.array_equal(bank.step_gain[1:], m.velocity_gain[1:])
    before = bank.state.speed_integral.copy()
    bank.commit(np.zeros(6))
    after = bank.state.speed_integral
    assert after[0] == before[0] and np.array_equal(after[1:], before[1:])


def test_bus_voltage_bounds_the_current_at_speed(robot):
    """Near the bus voltage the back-EMF leaves (V - K_e w) / R of current, not the 9 A limit."""
    p = robot.params
    m = BankMatrices.from_params(p.motor, p.controller, 1e-3, saturation=True)
    bank = ActuatorBank.from_matrices(m, BankState.at_rest(np.zeros(6), p.motor, p.controller))
    bank.prepare(np.zeros(5), np.zeros(5), 10.0 * m.force_per_amp)  # branch 6 asks 10 A
    w = 1.9 * m.voltage_limit / m.emf_constant / m.screw_ratio  # 0.95 V_bus of back-EMF
    v = np.full(6, 0.5 * w)
    f0 = bank.limit(v)
    assert bank.saturated[5]
    current = (m.voltage_limit - m.emf_constant * m.screw_ratio * v[5]) / m.resistance
    assert 0.0 < current < 0.2 * m.current_limit  # far below the 9 A current limit
    assert f0[5] == pytest.approx(m.force_per_current_ref * current, abs=1e-9)
