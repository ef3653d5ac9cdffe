"""PMSM actuator model: exact ZOH block, equilibria, implicit force law, screw force, inputs."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pusupu.actuators import (
    PMSMActuator,
    electrical_state_space,
    screw_force,
    zoh_block,
)
from pusupu.description.params import load_params
from pusupu.errors import InputError, PusupuError

PARAMS = load_params()
MOTOR = PARAMS.motor
GAINS = PARAMS.controller

ZOH_VS_RK45_TOL = 1e-7  # relative to the largest state magnitude; RK45 at rtol 1e-11
EQUILIBRIUM_TOL = 1e-12  # [A], [V], [A s] after one step from an exact equilibrium
AFFINE_TOL = 1e-9  # [N], implicit force law vs the committed step
DC_TRACKING_TOL = 1e-6  # [A], current after 1 s of a held reference (poles >= 90 rad/s)


def _random_case(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x0 = rng.normal(size=(n, 3)) * np.array([1e-3, 10.0, 1.0])  # [A s], [V], [A]
    i_ref = rng.normal(size=n)  # [A]
    w = 50.0 * rng.normal(size=n)  # [rad/s]
    return x0, i_ref, w


@pytest.mark.parametrize("dt", [1e-5, 1e-4, 1e-3])
def test_zoh_block_matches_rk45(dt):
    """Exact ZOH end state and step mean equal a fine RK45 solve of the held-input model."""
    rng = np.random.default_rng(5)
    a, b = electrical_state_space(MOTOR, GAINS)
    blk = zoh_block(MOTOR, GAINS, dt)
    for x0, i_ref, w in zip(*_random_case(rng, 3), strict=True):
        u = np.array([i_ref, w])

        def rhs(_t, y, u=u):
            x = y[:3]
            return np.concatenate((a @ x + b @ u, x))

        sol = solve_ivp(rhs, (0.0, dt), np.concatenate((x0, np.zeros(3))), method="RK45",
                        rtol=1e-11, atol=1e-14)
        x_end, x_mean = sol.y[:3, -1], sol.y[3:, -1] / dt
        scale = np.max(np.abs(sol.y[:3]))
        np.testing.assert_allclose(blk.phi @ x0 + blk.gamma @ u, x_end,
                                   atol=ZOH_VS_RK45_TOL * scale, rtol=0)
        np.testing.assert_allclose(blk.psi @ x0 + blk.lam @ u, x_mean,
                                   atol=ZOH_VS_RK45_TOL * scale, rtol=0)


def test_zoh_blocks_are_read_only_also_from_the_cache():
    """phi, gamma, psi and lam of a block refuse writes, the cached block of an actuator too.

    The actuator caches one block per step size and every later step reads it: a write into
    one of its matrices would change every later step silently.
    """
    act = PMSMActuator(MOTOR, GAINS, n=2)
    for blk in (zoh_block(MOTOR, GAINS, 1e-3), act.block(1e-3), act.block(1e-3)):
        for name in ("phi", "gamma", "psi", "lam"):
            arr = getattr(blk, name)
            assert not arr.flags.writeable, name
            with pytest.raises(ValueError, match="read-only"):
                arr[0, 0] = 1.0


def _winding_rhs(i_ref: float, w: float):
    """The current PI, inverter and q-axis winding written from the paper's Table 2 symbols.

    Independent of :func:`electrical_state_space`: L di/dt = u - R i - K_e w,
    tau_v du/dt = K_n v - u, v = K_I (e + z / T_I), dz/dt = e, e = i_ref - i; the last three
    states integrate z, u, i over the step (their step means).
    """
    m, c = MOTOR, GAINS

    def rhs(_t, y):
        z, u, i = y[:3]
        e = i_ref - i
        v = c.current_ki * (e + z / c.current_ti)
        dx = [e, (m.inverter_gain * v - u) / m.inverter_time_constant,
              (u - m.resistance * i - m.torque_constant * w) / m.inductance]
        return np.concatenate((dx, y[:3]))

    return rhs


def test_step_force_is_the_step_mean_of_force_per_amp_times_current():
    """The step force equals K_e (2 pi/lead) x the mean current of the ODE solved by RK45."""
    rng = np.random.default_rng(7)
    x0, i_ref, w = _random_case(rng, 4)
    act = PMSMActuator(MOTOR, GAINS, n=4)
    act.set_state(x0)
    dt = 2e-4
    out = act.step(i_ref, w, dt)
    fpa = MOTOR.torque_constant * 2.0 * np.pi / MOTOR.screw_lead  # [N/A]
    for k in range(4):
        sol = solve_ivp(_winding_rhs(i_ref[k], w[k]), (0.0, dt),
                        np.concatenate((x0[k], np.zeros(3))), method="RK45", rtol=1e-11,
                        atol=1e-14)
        scale = np.max(np.abs(sol.y[:3]))
        mean_i, x_end = sol.y[5, -1] / dt, sol.y[:3, -1]
        assert out.force[k] == pytest.approx(fpa * mean_i, abs=ZOH_VS_RK45_TOL * fpa * scale)
        np.testing.assert_allclose(act.state[k], x_end, atol=ZOH_VS_RK45_TOL * scale, rtol=0)


def test_published_screw_values():
    """Reflected inertia is J (2 pi / lead)^2 = 74.2 kg and force per amp 387.7 N/A."""
    assert MOTOR.reflected_inertia == pytest.approx(74.219, abs=1e-3)
    assert MOTOR.force_per_amp == pytest.approx(387.67, abs=1e-2)
    assert MOTOR.screw_ratio == pytest.approx(2 * np.pi / 0.010)


def test_preload_is_an_equilibrium():
    """A preloaded actuator held at its current and speed stays where it is."""
    act = PMSMActuator(MOTOR, GAINS, n=3)
    i0, w0 = np.array([0.5, -1.0, 2.0]), np.array([0.0, 30.0, -12.0])
    act.preload(i0, w0)
    x0 = act.state
    for dt in (1e-5, 1e-3, 0.1):
        out = act.step(i0, w0, dt)
        np.testing.assert_allclose(act.state, x0, atol=EQUILIBRIUM_TOL)
        np.testing.assert_allclose(out.force, MOTOR.force_per_amp * i0, rtol=1e-12)


def test_current_loop_tracks_reference_despite_back_emf():
    """The current PI's integral rejects back-EMF: i -> i_ref for a held reference and speed."""
    act = PMSMActuator(MOTOR, GAINS, n=2)
    i_ref = np.array([1.5, -0.7])  # [A], e.g. a force-controlled branch: F* / force_per_amp
    for _ in range(1000):
        act.step(i_ref, np.array([100.0, -40.0]), 1e-3)
    np.testing.assert_allclose(act.current, i_ref, atol=DC_TRACKING_TOL)


def test_implicit_force_law_equals_committed_step():
    """f0 - (c + dt k) v_new equals the force of the step committed with v_new."""
    rng = np.random.default_rng(11)
    x0, i_ref, _ = _random_case(rng, 5)
    bv, bs = 600.0, 9000.0  # [A s/m], [A/m]: a speed and a position loop
    v_new = 0.01 * rng.normal(size=5)  # [m/s]
    dt = 1e-3
    act = PMSMActuator(MOTOR, GAINS, n=5)
    act.set_state(x0)
    f = act.prepare(i_ref, dt, current_per_velocity=bv, current_per_position=bs)
    out = act.commit(v_new)
    np.testing.assert_allclose(out.force, f.force(v_new), atol=AFFINE_TOL, rtol=0)
    np.testing.assert_allclose(f.armature, dt * (f.damping + dt * f.stiffness))
    ref = PMSMActuator(MOTOR, GAINS, n=5)
    ref.set_state(x0)
    explicit = ref.step(i_ref - (bv + dt * bs) * v_new, MOTOR.screw_ratio * v_new, dt)
    np.testing.assert_allclose(out.force, explicit.force, atol=AFFINE_TOL, rtol=0)
    np.testing.assert_allclose(act.state, ref.state, atol=AFFINE_TOL, rtol=0)


def test_back_emf_alone_damps():
    """With no current-reference feedback the implicit damping is the (positive) back-EMF share."""
    act = PMSMActuator(MOTOR, GAINS, n=1)
    f = act.prepare(0.0, 1e-3)
    assert f.damping[0] > 0.0
    assert f.stiffness[0] == 0.0


def test_screw_force_subtracts_reflected_inertia():
    """The screw force is F_em minus the reflected rotor inertia times the slider acceleration."""
    f = screw_force(np.array([100.0, -50.0]), np.array([2.0, 0.0]), MOTOR)
    np.testing.assert_allclose(f, [100.0 - 2.0 * MOTOR.reflected_inertia, -50.0])


@pytest.mark.parametrize(
    ("i_ref", "w", "dt"),
    [
        (np.zeros(2), np.zeros(3), 1e-3),  # one entry per actuator
        (np.zeros((3, 1)), np.zeros(3), 1e-3),
        (np.array([0.0, np.nan, 0.0]), np.zeros(3), 1e-3),
        (np.zeros(3), np.array([np.inf, 0.0, 0.0]), 1e-3),
        (np.zeros(3), np.zeros(3), 0.0),
        (np.zeros(3), np.zeros(3), float("nan")),
        ("abc", np.zeros(3), 1e-3),
    ],
)
def test_bad_inputs_raise_input_error(i_ref, w, dt):
    """Wrong shapes, NaN/inf and non-positive steps raise InputError."""
    act = PMSMActuator(MOTOR, GAINS, n=3)
    with pytest.raises(InputError):
        act.step(i_ref, w, dt)


def test_bad_construction_and_protocol_errors():
    """A non-positive actuator count, a bad state, or a commit without a pending step raise."""
    with pytest.raises(InputError):
        PMSMActuator(MOTOR, GAINS, n=0)
    act = PMSMActuator(MOTOR, GAINS, n=2)
    with pytest.raises(InputError):
        act.set_state(np.zeros((3, 3)))
    with pytest.raises(PusupuError):
        act.commit(np.zeros(2))
    with pytest.raises(InputError):
        screw_force(np.zeros(2), np.zeros(3), MOTOR)
