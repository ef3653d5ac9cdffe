"""Tests of the exact delay line, the Smith predictor (Fig. 8b) and its robustness helper."""

import math

import control
import numpy as np
import pytest

from pusupu.controllers import (
    DelayLine,
    DiscreteStateSpace,
    PIController,
    PIGains,
    PISettings,
    SmithPredictor,
    smith_robustness,
)
from pusupu.controllers.base import Controller
from pusupu.controllers.force import ForceController, ForceGains
from pusupu.controllers.smith_predictor import (
    closed_loop,
    simulate_loop,
    spectral_radius,
    step_metrics,
)
from pusupu.errors import DivergenceError, InputError

DT = 1e-3  # [s] control period
TAU = 0.2  # [s] plant delay, 200 samples
N_TAU = 200
KP, KI = 0.05, 1.2  # paper Table 4, branch-6 force PI
SHIFT_TOL = 1e-12  # absolute on O(1) outputs: "machine precision" (observed: exactly 0)
CONTROL_TOL = 1e-9  # vs python-control, absolute on O(1) outputs
SS_TOL = 1e-9  # closed_loop() model vs simulation, absolute

#: name -> continuous (num, den). The gain-10 plants make the delay-free loop fast enough
#: for a 0.2 s delay to destabilise the bare PI; the gain-1 plants are the realistic C G.
PLANTS = {
    "first-order K=10 T=0.05 s": ([10.0], [0.05, 1.0]),
    "first-order K=1 T=0.05 s": ([1.0], [0.05, 1.0]),
    "second-order K=10 wn=20 rad/s zeta=0.7": ([10.0 * 400.0], [1.0, 28.0, 400.0]),
    "second-order K=1 wn=20 rad/s zeta=0.7": ([400.0], [1.0, 28.0, 400.0]),
}
ILLUSTRATIVE = "first-order K=10 T=0.05 s"


def plant_model(name: str) -> DiscreteStateSpace:
    """The named plant sampled exactly (ZOH) at DT."""
    return DiscreteStateSpace.from_transfer_function(*PLANTS[name], DT)


def paper_pi(integration: str = "backward_euler") -> PIController:
    """The paper's PI (K_P = 0.05, K_I = 1.2) at DT."""
    return PIController(PIGains(KP, KI), DT, PISettings(integration=integration))


def random_steps(n: int, seed: int) -> np.ndarray:
    """Seeded piecewise-constant reference, 0 until 0.1 s then a new level every 0.5 s."""
    rng = np.random.default_rng(seed)
    levels = rng.uniform(-1.0, 1.0, size=n // 500 + 1)
    ref = levels[np.arange(n) // 500]
    ref[:100] = 0.0
    return ref


# --- DelayLine -----------------------------------------------------------------------------


def test_zero_delay_is_identity_object():
    """A zero delay returns the very object pushed (floats and arrays)."""
    line = DelayLine(0.0, DT)
    value = np.array([1.0, 2.0])
    assert line.push(value) is value
    scalar = 3.25
    assert line.push(scalar) is scalar
    assert line.samples == 0


def test_delay_line_shifts_vectors_by_n_samples():
    """push(x_k) returns x_{k-n}, with the initial value for k < n."""
    rng = np.random.default_rng(1)
    x = rng.normal(size=(50, 3))
    line = DelayLine(5 * DT, DT, initial=[1.0, 2.0, 3.0])
    out = np.array([line.push(v) for v in x])
    np.testing.assert_array_equal(out[5:], x[:-5])
    np.testing.assert_array_equal(out[:5], np.tile([1.0, 2.0, 3.0], (5, 1)))
    line.reset()
    np.testing.assert_array_equal(line.push(x[0]), [1.0, 2.0, 3.0])


def test_delay_line_default_initial_is_zero_scalar():
    """Scalar pushes return floats; the first n are 0.0."""
    line = DelayLine(TAU, DT)  # 0.2 / 0.001 = 200.00000000000003 is accepted as 200
    assert line.samples == N_TAU
    outs = [line.push(float(k + 1)) for k in range(N_TAU + 3)]
    assert outs[:N_TAU] == [0.0] * N_TAU
    assert outs[N_TAU:] == [1.0, 2.0, 3.0]
    assert isinstance(outs[-1], float)


def test_delay_not_multiple_of_dt_raises_or_rounds():
    """A fractional delay raises by default; rounding='nearest' picks the nearest sample."""
    with pytest.raises(InputError, match="not a whole number"):
        DelayLine(2.4 * DT, DT)
    assert DelayLine(2.4 * DT, DT, rounding="nearest").samples == 2
    assert DelayLine(2.6 * DT, DT, rounding="nearest").samples == 3
    assert math.isclose(DelayLine(2.6 * DT, DT, rounding="nearest").delay, 3 * DT)
    assert DelayLine(0.4 * DT, DT, rounding="nearest").samples == 0


def test_negative_delay_and_bad_rounding_raise():
    """A negative or NaN delay, dt <= 0 and an unknown rounding mode raise InputError."""
    for args, kwargs in [((-DT, DT), {}), ((math.nan, DT), {}), ((DT, 0.0), {}),
                         ((DT, DT), {"rounding": "floor"})]:
        with pytest.raises(InputError):
            DelayLine(*args, **kwargs)


def test_nan_push_names_sample_and_line_length():
    """A NaN sample raises InputError naming its sample index and the line's length."""
    line = DelayLine(3 * DT, DT)
    for k in range(4):
        line.push(float(k))
    with pytest.raises(InputError, match=r"n = 3 samples.*sample 4"):
        line.push(math.nan)
    with pytest.raises(InputError):
        DelayLine(0.0, DT).push(np.array([0.0, math.nan]))


def test_delay_line_rejects_shape_change():
    """Samples of a new shape raise InputError."""
    line = DelayLine(2 * DT, DT)
    line.push(np.zeros(2))
    with pytest.raises(InputError):
        line.push(np.zeros(3))


# --- Smith predictor: the perfect-model property ------------------------------------------------


@pytest.mark.parametrize("integration", ["backward_euler", "trapezoidal"])
@pytest.mark.parametrize("name", PLANTS)
def test_perfect_model_output_is_delay_free_output_shifted(name, integration):
    """With G^ = G and tau^ = tau the Smith loop's y is the delay-free loop's y shifted by tau."""
    plant = plant_model(name)
    ref = random_steps(3000, seed=47)
    free = simulate_loop(paper_pi(integration), plant, ref)
    smith = SmithPredictor(paper_pi(integration), plant, TAU)
    # The reference is fed undelayed; shifting y is what C G e^{-tau s} / (1 + C G) means.
    out = simulate_loop(smith, plant, ref, plant_delay=TAU)
    np.testing.assert_allclose(out.output[N_TAU:], free.output[:-N_TAU], rtol=0, atol=SHIFT_TOL)
    np.testing.assert_array_equal(out.output[:N_TAU], 0.0)
    np.testing.assert_allclose(out.command, free.command, rtol=0, atol=SHIFT_TOL)


@pytest.mark.parametrize("integration", ["backward_euler", "trapezoidal"])
@pytest.mark.parametrize("name", PLANTS)
def test_delay_free_loop_matches_python_control(name, integration):
    """simulate_loop with the PI equals python-control's feedback(C G, 1) response."""
    num, den = PLANTS[name]
    g_z = control.sample_system(control.tf(num, den), DT, "zoh")
    if integration == "backward_euler":  # K_P + K_I dt z / (z - 1)
        c_z = control.tf([KP + KI * DT, -KP], [1.0, -1.0], DT)
    else:  # K_P + K_I dt / 2 (z + 1) / (z - 1)
        c_z = control.tf([KP + KI * DT / 2, KI * DT / 2 - KP], [1.0, -1.0], DT)
    ref = random_steps(3000, seed=48)
    expected = control.forced_response(control.feedback(c_z * g_z, 1), T=np.arange(3000) * DT,
                                       U=ref).outputs
    ours = simulate_loop(paper_pi(integration), plant_model(name), ref).output
    np.testing.assert_allclose(ours, expected, rtol=0, atol=CONTROL_TOL)


def test_delayed_bare_loop_and_spectral_radius_match_python_control():
    """A 20-sample plant delay: the bare-PI response and closed-loop poles match python-control."""
    name, n = ILLUSTRATIVE, 20
    g_z = control.sample_system(control.tf(*PLANTS[name]), DT, "zoh")
    shift = control.ss(np.eye(n, k=-1), np.eye(n, 1), np.eye(1, n, n - 1), [[0.0]], DT)  # z^-n
    c_z = control.tf([KP + KI * DT, -KP], [1.0, -1.0], DT)
    loop = control.feedback(control.ss(c_z) * control.ss(g_z) * shift, 1)
    ref = random_steps(2000, seed=49)
    expected = control.forced_response(loop, T=np.arange(2000) * DT, U=ref).outputs
    ours = simulate_loop(paper_pi(), plant_model(name), ref, plant_delay=n * DT)
    np.testing.assert_allclose(ours.output, expected, rtol=0, atol=CONTROL_TOL)
    cl = closed_loop(plant_model(name), paper_pi().to_state_space(), n)
    assert math.isclose(spectral_radius(cl), np.max(np.abs(loop.poles())), rel_tol=1e-9)


def test_closed_loop_model_matches_smith_simulation_under_mismatch():
    """closed_loop() with a mismatched model reproduces the SmithPredictor simulation."""
    plant = plant_model("second-order K=10 wn=20 rad/s zeta=0.7")
    model, n_model = plant.scaled(0.8), 230  # gain -20 %, delay +15 %
    ref = random_steps(2500, seed=50)
    smith = SmithPredictor(paper_pi("trapezoidal"), model, n_model * DT)
    sim = simulate_loop(smith, plant, ref, plant_delay=TAU).output
    cl = closed_loop(plant, paper_pi("trapezoidal").to_state_space(), N_TAU, model, n_model)
    x, y = np.zeros(cl.n_states), np.zeros(ref.size)
    for k, r in enumerate(ref):
        y[k] = (cl.c @ x)[0]
        x = cl.a @ x + cl.b @ [r]
    np.testing.assert_allclose(sim, y, rtol=0, atol=SS_TOL)


@pytest.mark.parametrize(("n_plant", "n_model"), [(1, 1), (2, 1), (1, 2), (3, 3)])
def test_closed_loop_model_matches_smith_simulation_at_short_registers(n_plant, n_model):
    """closed_loop() equals the simulated SmithPredictor for one- to three-sample delays.

    There the u and yhat registers are one or a few samples long, the edge cases of the
    register bookkeeping (the 200-sample case is the test above).
    """
    plant = plant_model("first-order K=10 T=0.05 s")
    model = plant.scaled(0.9)
    ref = random_steps(400, seed=51)
    smith = SmithPredictor(paper_pi(), model, n_model * DT)
    sim = simulate_loop(smith, plant, ref, plant_delay=n_plant * DT).output
    cl = closed_loop(plant, paper_pi().to_state_space(), n_plant, model, n_model)
    x, y = np.zeros(cl.n_states), np.zeros(ref.size)
    for k, r in enumerate(ref):
        y[k] = (cl.c @ x)[0]
        x = cl.a @ x + cl.b @ [r]
    np.testing.assert_allclose(sim, y, rtol=0, atol=SS_TOL)


class _Recorder(Controller):
    """Returns u_k = k + 1 and records the feedback it is given."""

    def __init__(self, dt: float):
        self.dt = dt
        self.reset()

    def reset(self) -> None:
        self.feedback: list[float] = []

    def step(self, reference, measurement, *extra):
        self.feedback.append(float(measurement))
        return float(len(self.feedback))


def test_causality_model_output_uses_inputs_up_to_previous_sample():
    """With G^ = z^-1 (y^_k = u_{k-1}) and 3-sample model delay, y_fb,k = u_{k-1} - u_{k-4}."""
    model = DiscreteStateSpace([[0.0]], [[1.0]], [[1.0]], [[0.0]], DT)
    rec = _Recorder(DT)
    smith = SmithPredictor(rec, model, 3 * DT)
    u = [smith.step(0.0, 0.0) for _ in range(10)]
    u_prev = lambda j: u[j] if j >= 0 else 0.0  # noqa: E731
    expected = [u_prev(k - 1) - u_prev(k - 4) for k in range(10)]
    assert rec.feedback == expected


def test_zero_model_delay_passes_measurement_unchanged():
    """With tau^ = 0 the controller sees the measurement itself (no model influence)."""
    plant = plant_model(ILLUSTRATIVE)
    ref = random_steps(1000, seed=51)
    bare = simulate_loop(paper_pi(), plant, ref, plant_delay=0.02)
    wrapped = simulate_loop(SmithPredictor(paper_pi(), plant.scaled(3.0), 0.0), plant, ref,
                            plant_delay=0.02)
    np.testing.assert_array_equal(wrapped.output, bare.output)


@pytest.mark.parametrize(("delay", "steps"), [(0.0, 20), (3 * DT, 1)])
def test_smith_passes_the_feedforward_to_its_primary_controller(delay, steps):
    """A previewed feed-forward given to the predictor reaches the primary force PI.

    A ForceController stepped beside it with the same feedback gives the same commands:
    the measurement itself for a zero model delay (every step), and on the first step of a
    delayed one (model at rest, its delay line at zero). With ff != r a dropped ff would feed
    r forward instead, 30 N or more away.
    """
    smith = SmithPredictor(ForceController(ForceGains(KP, KI), DT),
                           plant_model("first-order K=1 T=0.05 s"), delay)
    twin = ForceController(ForceGains(KP, KI), DT)
    rng = np.random.default_rng(52)
    for k in range(steps):
        r, y, ff = 180.0 + k, 178.0 + rng.normal(), 150.0 - k
        assert smith.step(r, y, ff) == pytest.approx(twin.step(r, y, ff), abs=1e-12)


def test_smith_names_a_measurement_of_the_wrong_shape():
    """A two-channel measurement for a one-output model is refused, naming both shapes."""
    smith = SmithPredictor(paper_pi(), plant_model("first-order K=1 T=0.05 s"), TAU)
    with pytest.raises(InputError, match=r"model has 1 outputs, got a measurement of shape "
                                         r"\(2,\)"):
        smith.step(1.0, np.zeros(2))


def test_model_and_plant_errors_name_which_model():
    """The refusals name the Smith model or the plant and both sampling periods."""
    slow = DiscreteStateSpace.from_transfer_function([1.0], [0.05, 1.0], 2 * DT)
    with pytest.raises(InputError, match=r"^the Smith model is sampled at dt = 0\.002 s but "
                                         r"the controller at 0\.001 s; resample the model at "
                                         r"the control period$"):
        SmithPredictor(paper_pi(), slow, TAU)
    biproper = DiscreteStateSpace([[0.5]], [[1.0]], [[1.0]], [[0.1]], DT)
    with pytest.raises(InputError, match=r"^the Smith model has a nonzero D matrix: its "
                       r"output at sample k would depend on the command being computed \(an "
                       r"algebraic loop through the controller\); use a strictly proper model "
                       r"\(ZOH of a strictly proper G\)$"):
        SmithPredictor(paper_pi(), biproper, TAU)
    with pytest.raises(InputError, match=r"^the plant is sampled at dt = 0\.002 s but the "
                                         r"controller at 0\.001 s"):
        simulate_loop(paper_pi(), slow, np.ones(10))


def test_smith_model_delay_rounding_is_the_one_given():
    """A 2.6-sample model delay is 3 samples with rounding="nearest"; "exact" refuses it."""
    model = plant_model("first-order K=1 T=0.05 s")
    smith = SmithPredictor(paper_pi(), model, 2.6 * DT, rounding="nearest")
    assert smith.model_delay_samples == 3 and smith.model_delay == pytest.approx(3 * DT)
    with pytest.raises(InputError):
        SmithPredictor(paper_pi(), model, 2.6 * DT)


class _SumOfErrors(Controller):
    """u_k = 0.1 * sum(r_k - y_k): two errors to one command."""

    def __init__(self, dt: float):
        self.dt = dt

    def reset(self) -> None:
        pass

    def step(self, reference, measurement, *extra):
        return 0.1 * float(np.sum(np.asarray(reference) - np.asarray(measurement)))


#: One input, two outputs (y = (x, x / 2)), x_{k+1} = 0.9 x_k + u_k.
TWO_OUTPUTS = DiscreteStateSpace([[0.9]], [[1.0]], [[1.0], [0.5]], [[0.0], [0.0]], DT)


def test_loop_command_shape_follows_the_plant_inputs():
    """The recorded command is (N,) for one input and one output, (N, 1) for one input.

    The second case under a two-output reference; its commands are the controller's, by hand.
    """
    siso = simulate_loop(paper_pi(), plant_model("first-order K=1 T=0.05 s"), np.ones(5))
    assert siso.command.shape == (5,) and siso.output.shape == (5,)
    mimo = simulate_loop(_SumOfErrors(DT), TWO_OUTPUTS, np.ones((4, 2)))
    assert mimo.command.shape == (4, 1) and mimo.output.shape == (4, 2)
    x, expected = 0.0, []
    for _ in range(4):
        u = 0.1 * ((1.0 - x) + (1.0 - 0.5 * x))
        expected.append(u)
        x = 0.9 * x + u
    np.testing.assert_allclose(mimo.command[:, 0], expected, rtol=0, atol=1e-15)


def test_loop_reference_shape_and_plant_are_checked_by_name():
    """Refusals name their cause; a plant delay's "nearest" rounding reaches the line.

    A reference that does not fit the plant's outputs (1-D or too wide), a biproper plant.
    """
    with pytest.raises(InputError, match=r"reference must be of shape \(N,\) or \(N, 2\), "
                                         r"got \(4,\)"):
        simulate_loop(_SumOfErrors(DT), TWO_OUTPUTS, np.ones(4))
    with pytest.raises(InputError, match=r"got \(4, 3\)"):
        simulate_loop(_SumOfErrors(DT), TWO_OUTPUTS, np.ones((4, 3)))
    biproper = DiscreteStateSpace([[0.5]], [[1.0]], [[1.0]], [[0.1]], DT)
    with pytest.raises(InputError, match=r"^the plant has a nonzero D matrix"):
        simulate_loop(paper_pi(), biproper, np.ones(4))
    plant = plant_model("first-order K=1 T=0.05 s")
    late = simulate_loop(paper_pi(), plant, np.ones(8), plant_delay=2.6 * DT,
                         rounding="nearest")
    assert np.all(late.output[:4] == 0.0) and late.output[4] > 0.0  # u_0 acts at k = 3 + 1
    with pytest.raises(InputError):
        simulate_loop(paper_pi(), plant, np.ones(8), plant_delay=2.6 * DT)


class _Constant(Controller):
    """u_k = value; records the type of every measurement it is given."""

    def __init__(self, dt: float, value):
        self.dt, self.value = dt, value
        self.reset()

    def reset(self) -> None:
        self.measurements: list = []

    def step(self, reference, measurement, *extra):
        self.measurements.append(measurement)
        return self.value


#: y_k = u_{k-1}: a pure one-sample lag, so a constant command 1.0 gives y = 1.0 exactly.
LAG = DiscreteStateSpace([[0.0]], [[1.0]], [[1.0]], [[0.0]], DT)


def test_loop_output_on_its_bound_is_accepted_and_beyond_it_diverges():
    """|y| <= bound is accepted; beyond it the loop stops, naming what and when.

    y = 1.0 exactly at a bound of 1.0 runs on; a bound of 0.5 stops the loop at sample 1
    with the output quantity, its time and the response so far.
    """
    ok = simulate_loop(_Constant(DT, 1.0), LAG, np.zeros(4), divergence_bound=1.0)
    np.testing.assert_array_equal(ok.output, [0.0, 1.0, 1.0, 1.0])
    with pytest.raises(DivergenceError, match=r"left the bound 0\.5 at sample 1") as info:
        simulate_loop(_Constant(DT, 1.0), LAG, np.zeros(4), divergence_bound=0.5)
    err = info.value
    assert err.quantity == "output" and err.time == pytest.approx(DT)
    assert err.partial.output.shape == (1,) and err.partial.command.tolist() == [1.0]


def test_a_single_output_loop_hands_its_controller_a_scalar():
    """With a 1-D reference the controller's measurement is y_k[0], a scalar, not (1,)."""
    ctrl = _Constant(DT, 1.0)
    simulate_loop(ctrl, LAG, np.zeros(3))
    assert [np.ndim(y) for y in ctrl.measurements] == [0, 0, 0]
    assert [float(y) for y in ctrl.measurements] == [0.0, 1.0, 1.0]


def test_a_command_of_the_wrong_size_is_named():
    """Two command values for a one-input plant: the count, the sample and the plant's inputs."""
    with pytest.raises(InputError, match=r"^controller returned 2 values at sample 0, the "
                                         r"plant takes 1 inputs$"):
        simulate_loop(_Constant(DT, [1.0, 2.0]), LAG, np.zeros(3))


def test_sampling_periods_must_agree_to_1e_12_relative():
    """A model sampled 1e-7 relative off the control period is refused; 1e-13 off is equal.

    An absolute tolerance of 1e-12 / dt would take the first.
    """
    off = DiscreteStateSpace([[0.0]], [[1.0]], [[1.0]], [[0.0]], DT * (1 + 1e-7))
    with pytest.raises(InputError, match="resample"):
        SmithPredictor(paper_pi(), off, TAU)
    same = DiscreteStateSpace([[0.0]], [[1.0]], [[1.0]], [[0.0]], DT * (1 + 1e-13))
    assert SmithPredictor(paper_pi(), same, TAU).model is same


def test_smith_rejects_biproper_model_and_other_dt():
    """A model with D != 0 or another sampling period raises InputError."""
    with pytest.raises(InputError, match="algebraic loop"):
        SmithPredictor(paper_pi(), DiscreteStateSpace([[0.5]], [[1.0]], [[1.0]], [[0.1]], DT), TAU)
    with pytest.raises(InputError, match="resample"):
        SmithPredictor(paper_pi(), DiscreteStateSpace.from_transfer_function([1.0], [0.05, 1.0],
                                                                             2 * DT), TAU)


def test_smith_works_on_vector_channels():
    """Two decoupled channels through one Smith predictor equal two scalar Smith loops."""
    p1, p2 = plant_model(ILLUSTRATIVE), plant_model("first-order K=1 T=0.05 s")
    both = DiscreteStateSpace(np.diag([p1.a[0, 0], p2.a[0, 0]]), np.diag([p1.b[0, 0], p2.b[0, 0]]),
                              np.diag([p1.c[0, 0], p2.c[0, 0]]), np.zeros((2, 2)), DT)
    ref = np.stack([random_steps(1500, 52), random_steps(1500, 53)], axis=1)
    vec = simulate_loop(SmithPredictor(paper_pi(), both, TAU), both, ref, plant_delay=TAU)
    for j, plant in enumerate((p1, p2)):
        one = simulate_loop(SmithPredictor(paper_pi(), plant, TAU), plant, ref[:, j],
                            plant_delay=TAU)
        np.testing.assert_allclose(vec.output[:, j], one.output, rtol=0, atol=SHIFT_TOL)


# --- With vs without predictor; robustness --------------------------------------------------


def test_predictor_fixes_loop_the_delay_destabilises():
    """Bare PI on the delayed gain-10 plant is unstable (rho > 1, diverges); Smith is stable."""
    plant = plant_model(ILLUSTRATIVE)
    ref = np.ones(10_000)
    bare_rho = spectral_radius(closed_loop(plant, paper_pi().to_state_space(), N_TAU))
    assert bare_rho > 1.0  # measured 1.0015
    with pytest.raises(DivergenceError):
        simulate_loop(paper_pi(), plant, ref, plant_delay=TAU, divergence_bound=1e3)
    smith = step_metrics(simulate_loop(SmithPredictor(paper_pi(), plant, TAU), plant, ref,
                                       plant_delay=TAU))
    free = step_metrics(simulate_loop(paper_pi(), plant, ref))
    assert smith.overshoot < 1e-4  # delay-free loop: 6e-6
    assert math.isclose(smith.iae, free.iae + TAU, rel_tol=1e-6)  # 0.0833 + 0.2 s dead time
    assert smith.final_error < 1e-9


def test_predictor_on_gain_one_plant_costs_only_the_dead_time():
    """On the realistic gain-1 plant the bare loop is stable; Smith IAE = delay-free IAE + tau."""
    plant = plant_model("first-order K=1 T=0.05 s")
    ref = np.ones(15_000)
    bare = step_metrics(simulate_loop(paper_pi(), plant, ref, plant_delay=TAU))
    smith = step_metrics(simulate_loop(SmithPredictor(paper_pi(), plant, TAU), plant, ref,
                                       plant_delay=TAU))
    free = step_metrics(simulate_loop(paper_pi(), plant, ref))
    assert bare.overshoot == 0.0 and smith.overshoot == 0.0
    assert math.isclose(smith.iae, free.iae + TAU, rel_tol=1e-6)
    # PI on a non-overshooting loop: IAE = 1 / (K_I K) whether or not the delay is there.
    assert math.isclose(bare.iae, 1.0 / KI, rel_tol=1e-4)


@pytest.fixture(scope="module")
def robustness_rows():
    """Robustness grid on the illustrative plant (3 delay ratios x 2 gain ratios)."""
    return smith_robustness(plant_model(ILLUSTRATIVE), TAU, paper_pi(),
                            model_delay_ratios=(0.8, 1.0, 2.0), model_gain_ratios=(0.75, 1.0),
                            duration=10.0)


def test_robustness_nominal_row_is_perfect_model_case(robustness_rows):
    """Ratio 1 / gain 1 reproduces the perfect-model metrics; its rho is max(rho_free, rho_G)."""
    plant = plant_model(ILLUSTRATIVE)
    nominal = next(r for r in robustness_rows if r.model_delay_ratio == 1.0
                   and r.model_gain_ratio == 1.0)
    ref = np.ones(10_000)
    perfect = step_metrics(simulate_loop(SmithPredictor(paper_pi(), plant, TAU), plant, ref,
                                         plant_delay=TAU))
    assert nominal.overshoot == perfect.overshoot and nominal.iae == perfect.iae
    free_rho = spectral_radius(closed_loop(plant, paper_pi().to_state_space(), 0))
    assert math.isclose(nominal.spectral_radius,
                        max(free_rho, spectral_radius(plant)), rel_tol=1e-9)
    assert nominal.stable and math.isclose(nominal.model_delay, TAU)


def test_robustness_mismatch_degrades(robustness_rows):
    """Model gain -25 % and delay -20 % overshoot; a doubled model delay destabilises."""
    rows = {(r.model_delay_ratio, r.model_gain_ratio): r for r in robustness_rows}
    bare, nominal = robustness_rows[0], rows[(1.0, 1.0)]
    assert not bare.predictor and not bare.stable and bare.iae == math.inf
    assert rows[(1.0, 0.75)].overshoot > nominal.overshoot + 0.10  # measured 18 %
    assert rows[(0.8, 1.0)].overshoot > nominal.overshoot + 0.10  # measured 15 %
    assert rows[(0.8, 1.0)].iae > nominal.iae
    assert not rows[(2.0, 1.0)].stable and rows[(2.0, 1.0)].iae == math.inf
    assert all(r.stable for k, r in rows.items() if k[0] not in (None, 2.0))


def test_the_delay_study_on_the_minimal_plant_is_the_pinocchio_plants():
    """The reproduction's delay stage runs on the minimal plant (DELAY_STAGE_PLANT).

    The held-line study there gives Figs. 13-14's errors and internal force of the reference.
    """
    from pusupu import load_robot
    from pusupu.simulation import SimulationSettings
    from pusupu.studies.reproduction import DELAY_STAGE_PLANT
    from pusupu.studies.smith import delay_study

    assert DELAY_STAGE_PLANT == "minimal"
    robot = load_robot()
    studies = {plant: delay_study(robot, base=SimulationSettings(duration=3.0, plant=plant))
               for plant in ("pinocchio", "minimal")}
    ref, got = studies["pinocchio"], studies["minimal"]
    assert got.labels == ref.labels
    for a, b in zip(ref.metrics, got.metrics, strict=True):
        np.testing.assert_allclose(b.E, a.E, atol=0.02)
        assert b.peak_internal_force == pytest.approx(a.peak_internal_force, rel=1e-3)
    # A real difference: the plants are not the same code path.
    assert any(not np.array_equal(a.E, b.E) for a, b in zip(ref.metrics, got.metrics, strict=True))
