"""Actuator equilibria, the implicit-force contract and the input checks, by hand.

Equilibria from the winding and PI equations of paper Table 2 set to rest (di/dt = du/dt =
0): u = R i + K_e w, and the current PI's integral supplies u / K_n; the speed PI's integral
supplies the current reference. Each is checked as a property: stepping from it changes
nothing.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pusupu.actuators import ActuatorBank, PMSMActuator
from pusupu.actuators.bank import BankMatrices, BankState
from pusupu.actuators.pmsm import ImplicitForce, as_vector, check_step, screw_force
from pusupu.errors import InputError

HAND = 1e-12  # [-] a few float64 operations
REST = 1e-9  # [-] relative drift of a state stepped at its equilibrium


@pytest.fixture(scope="module")
def params(robot):
    return robot.params.motor, robot.params.controller


def test_preload_is_the_equilibrium_by_hand_and_stays_put(params):
    """preload(i, w): z = T_I u / (K_n K_I), u = R i + K_e w, i; one held step keeps it."""
    motor, ctl = params
    act = PMSMActuator(motor, ctl, n=2)
    i, w = np.array([0.4, -1.1]), np.array([0.0, 30.0])
    act.preload(i, w)
    u = motor.resistance * i + motor.torque_constant * w
    np.testing.assert_allclose(act.state[:, 0], ctl.current_ti * u
                               / (motor.inverter_gain * ctl.current_ki), rtol=HAND)
    np.testing.assert_allclose(act.state[:, 1], u, rtol=HAND)
    np.testing.assert_allclose(act.current, i, rtol=HAND)
    before = act.state
    out = act.step(i, w, 1e-3)
    np.testing.assert_allclose(act.state, before, rtol=REST, atol=REST)
    np.testing.assert_allclose(out.force, motor.force_per_amp * i, rtol=REST)
    np.testing.assert_allclose(out.voltage, u, rtol=REST)
    np.testing.assert_array_equal(out.current_reference, i)
    act.reset()
    assert not act.state.any()


def test_bank_at_rest_holds_its_forces_and_from_matrices_starts_there(params):
    """BankState.at_rest(F): i = F / k_f, speed integrals i T_v / K_v; a step at rest holds F."""
    motor, ctl = params
    forces = np.array([150.0, 160.0, 170.0, 180.0, 190.0, 200.0])  # [N]
    st = BankState.at_rest(forces, motor, ctl)
    i = forces / motor.force_per_amp
    np.testing.assert_allclose(st.electrical[:, 2], i, rtol=HAND)
    np.testing.assert_allclose(st.electrical[:, 1], motor.resistance * i, rtol=HAND)
    np.testing.assert_allclose(st.speed_integral, i[:5] * ctl.speed_tv / ctl.speed_kv,
                               rtol=HAND)
    m = BankMatrices.from_params(motor, ctl, 1e-3)
    bank = ActuatorBank.from_matrices(m, st)
    preloaded = ActuatorBank(motor, ctl, 1e-3)
    preloaded.preload(forces, motor, ctl)
    np.testing.assert_array_equal(bank.state.electrical, preloaded.state.electrical)
    np.testing.assert_array_equal(bank.state.speed_integral, preloaded.state.speed_integral)
    s = np.full(5, -0.3)
    f0 = bank.prepare(s, s, forces[5])  # at the reference, at rest, branch 6 commanded F6
    np.testing.assert_allclose(f0, forces, rtol=REST)
    f_em, currents = bank.commit(np.zeros(6))
    np.testing.assert_allclose(f_em, forces, rtol=REST)
    np.testing.assert_allclose(currents, i, rtol=REST)
    np.testing.assert_allclose(bank.state.speed_integral, st.speed_integral, rtol=REST)
    assert bank.dt == 1e-3
    np.testing.assert_array_equal(bank.velocity_gain, m.velocity_gain)
    np.testing.assert_array_equal(bank.armature, 1e-3 * m.velocity_gain)


def test_bank_at_rest_with_a_speed_gain_other_than_one(params):
    """With K_v = 2.5 A s/rad, T_v = 5 s the speed integrals are i T_v / K_v = 2 i [rad].

    The shipped K_v is 1, where dividing and multiplying by it agree. The speed PI's integral
    must supply the current reference at rest (K_v x / T_v = i), so a step at rest, at the
    reference, holds the forces.
    """
    motor, ctl = params
    ctl = dataclasses.replace(ctl, speed_kv=2.5, speed_tv=5.0)
    forces = np.array([150.0, -160.0, 170.0, 180.0, 190.0, 200.0])  # [N]
    st = BankState.at_rest(forces, motor, ctl)
    i = forces / motor.force_per_amp
    np.testing.assert_allclose(st.speed_integral, 2.0 * i[:5], rtol=HAND)
    bank = ActuatorBank.from_matrices(BankMatrices.from_params(motor, ctl, 1e-3), st)
    s = np.zeros(5)
    np.testing.assert_allclose(bank.prepare(s, s, forces[5]), forces, rtol=REST)
    f_em, _ = bank.commit(np.zeros(6))
    np.testing.assert_allclose(f_em, forces, rtol=REST)


def test_bank_at_rest_from_single_precision_forces_is_double(params):
    """float32 forces [N] are converted before the division: the state is float64 throughout.

    A float32 division would round the currents to ~6e-8 relative; the rest state must be the
    one of the same forces in double precision (to a few ulp).
    """
    motor, ctl = params
    forces = np.array([150.1, 160.2, 170.3, 180.4, 190.5, 200.6], dtype=np.float32)  # [N]
    st = BankState.at_rest(forces, motor, ctl)
    i = forces.astype(np.float64) / motor.force_per_amp
    assert st.electrical.dtype == np.float64 and st.speed_integral.dtype == np.float64
    np.testing.assert_allclose(st.electrical[:, 2], i, rtol=1e-15)
    np.testing.assert_allclose(st.speed_integral, i[:5] * ctl.speed_tv / ctl.speed_kv,
                               rtol=1e-15)


def test_bank_matrices_by_hand(params):
    """The bank's speed gain K_v (1 + dt/T_v) and the position loop in its velocity gain."""
    motor, ctl = params
    dt = 2e-3
    m = BankMatrices.from_params(motor, ctl, dt)
    g = ctl.speed_kv * (1.0 + dt / ctl.speed_tv)
    assert m.speed_gain == pytest.approx(g, rel=HAND)
    r = motor.screw_ratio
    np.testing.assert_allclose(m.current_per_velocity[:5], g * r * (1.0 + dt * ctl.position_kp),
                               rtol=HAND)
    assert m.current_per_velocity[5] == 0.0
    assert (m.dt, m.screw_ratio, m.force_per_amp) == (dt, r, motor.force_per_amp)
    assert (m.position_kp, m.speed_kv, m.speed_tv) == (ctl.position_kp, ctl.speed_kv,
                                                       ctl.speed_tv)
    np.testing.assert_allclose(m.armature, dt * m.velocity_gain, rtol=HAND)
    assert m.force_per_current_ref == pytest.approx(motor.force_per_amp * m.lam2[0], rel=HAND)


def test_implicit_force_contract_by_hand():
    """velocity_gain = c + dt k, armature = dt (c + dt k), F(v) = f0 - (c + dt k) v."""
    f = ImplicitForce(f0=np.array([10.0, -4.0]), damping=np.array([2.0, 3.0]),
                      stiffness=np.array([100.0, 50.0]), dt=0.01)
    np.testing.assert_allclose(f.velocity_gain, [3.0, 3.5], rtol=HAND)
    np.testing.assert_allclose(f.armature, [0.03, 0.035], rtol=HAND)
    np.testing.assert_allclose(f.force([1.0, 2.0]), [7.0, -11.0], rtol=HAND)
    np.testing.assert_allclose(f.joint_force([-1.0, 0.0]), [13.0, -4.0], rtol=HAND)


def test_screw_force_takes_the_reflected_rotor_inertia(params):
    """F_screw = F_em - J (2 pi/lead)^2 a; shapes must match and values be finite."""
    motor, _ = params
    j = motor.rotor_inertia * (2 * np.pi / motor.screw_lead) ** 2  # [kg]
    np.testing.assert_allclose(screw_force([100.0, 50.0], [0.5, -2.0], motor),
                               [100.0 - 0.5 * j, 50.0 + 2.0 * j], rtol=HAND)
    with pytest.raises(InputError, match=r"^screw_force: f_em has shape \(2,\) but "
                                         r"slider_acceleration has shape \(3,\)"):
        screw_force([1.0, 2.0], [0.0, 0.0, 0.0], motor)
    with pytest.raises(InputError, match="^screw_force: non-finite force or acceleration$"):
        screw_force([1.0], [np.nan], motor)


def test_vector_and_step_checks_name_what_is_wrong():
    """as_vector broadcasts scalars and names the argument; check_step names dt."""
    np.testing.assert_array_equal(as_vector(2.5, 3, "x [A]"), [2.5, 2.5, 2.5])
    assert as_vector([1, 2], 2, "x [A]").dtype == np.float64
    with pytest.raises(InputError, match=r"^i_ref \[A\]: expected numbers, got 'a'"):
        as_vector("a", 2, "i_ref [A]")
    with pytest.raises(InputError, match=r"^w: expected shape \(2,\) \(one entry per actuator\) "
                                         r"or a scalar, got shape \(3,\)$"):
        as_vector([1.0, 2.0, 3.0], 2, "w")
    with pytest.raises(InputError, match=r"^v: non-finite value inf at index 1; check"):
        as_vector([0.0, np.inf, np.nan], 3, "v")
    assert check_step(np.float32(0.5)) == 0.5 and isinstance(check_step(1), float)
    with pytest.raises(InputError, match=r"^dt: expected a number of seconds, got 'x'$"):
        check_step("x")
    for bad in (0.0, -1e-3, np.inf, np.nan):
        with pytest.raises(InputError, match=r"^dt: expected a positive finite step in \[s\]"):
            check_step(bad)


def test_actuator_state_and_count_checks(params):
    """set_state needs finite (n, 3); n must be a positive int (not a bool)."""
    motor, ctl = params
    act = PMSMActuator(motor, ctl, n=2)
    act.set_state(np.ones((2, 3)))
    np.testing.assert_array_equal(act.state, 1.0)
    for bad in (np.ones((3, 3)), np.full((2, 3), np.nan)):
        with pytest.raises(InputError, match=r"^state: expected finite values of shape \(2, 3\)"):
            act.set_state(bad)
    for n in (0, True, 1.5):
        with pytest.raises(InputError, match="^n: expected a positive number of actuators"):
            PMSMActuator(motor, ctl, n=n)
    assert PMSMActuator(motor, ctl, n=np.int64(3)).n == 3


def test_block_cache_is_per_step_and_bounded(params):
    """The ZOH block is cached per dt (same object) and the cache never exceeds 65 entries."""
    motor, ctl = params
    act = PMSMActuator(motor, ctl)
    assert act.block(1e-3) is act.block(1e-3)
    assert act.block(2e-3) is not act.block(1e-3)
    for k in range(200):
        act.block(1e-4 * (k + 1))
        assert len(act._blocks) <= 65
