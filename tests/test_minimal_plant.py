"""The minimal-coordinate plant: its terms are the tree's projected, its runs the reference's.

The plant (:class:`~pusupu.simulation.plants.MinimalPlant`) takes its mass matrix and bias
from Kane's equations; Pinocchio's tree (``crba``, ``rnea``) projected on the closures' null
space is an independent computation of the same objects. The closed-loop runs are compared with
the Pinocchio plant's (the reference) and the energy balance is checked against Pinocchio's
energy of the same states.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from plant_robots import weak_misfit

from pusupu.description.kinematics import middle_pose
from pusupu.description.robot import Robot
from pusupu.errors import DivergenceError, InputError, SettingError
from pusupu.simulation import SimulationSettings, build_scenario, simulate
from pusupu.simulation.engines import python, resolve_engine
from pusupu.simulation.plants import MinimalPlant, PinocchioPlant, Plant, make_plant
from pusupu.studies.plant_agreement import heavier_plant, plant_agreement

#: A 0.3 mm assembly error (seed 1), as in tests/test_core_engine.py.
ERROR = (0.3e-3, 1)
#: A platform wrench [N at O_B, N m about O_B, frame A].
WRENCH = (20.0, -10.0, -50.0, 2.0, -1.0, 3.0)
#: Agreement of the projected tree terms with Kane's, relative to their largest entry: both
#: are exact, so round-off of sums of ~1e2-sized products (measured 2e-15 on M, 4e-15 on b).
TERMS_RTOL = 1e-12
#: RK4's energy residual relative to the run's peak kinetic energy: round-off of energies
#: summed over 300 steps (measured 8.8e-13 at dt = 1 ms).
RK4_ENERGY_RTOL = 1e-9
#: The held-input runs: their length [s], the period at which f0 changes [s] and the dts [s].
HELD_RUN_S = 0.2
BLOCK_S = 4e-3
HELD_DTS = (5e-4, 2.5e-4, 1.25e-4, 6.25e-5)


def _spec(robot, **kw):
    s = SimulationSettings(controller="force-pi", duration=0.01, **kw)
    return build_scenario(robot, s, plant_robot=heavier_plant(robot))


def _tree_terms(pm, x, xd):
    """N^T M_tree N and N^T (M_tree a0 + rnea(q, v, 0)) at the tree state of (x, xd)."""
    q, v, a0 = (z[0] for z in pm.full_state(x[None], xd[None]))
    N = pm.null_space_basis(x[None])[0]
    M = pin.crba(pm.model, pm.data, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = M @ a0 + pin.rnea(pm.model, pm.data, q, v, np.zeros_like(v))
    return N.T @ M @ N, N.T @ h


def test_terms_are_the_projected_tree_terms(robot):
    """M and the bias (armature, tool mass, errored heavier plant) equal Pinocchio's projected."""
    sc = _spec(robot, assembly_error=ERROR, tool_mass=3.0)
    spec = sc.plant
    plant = MinimalPlant(spec, sc.actuators.velocity_gain, sc.dt)
    rng = np.random.default_rng(7)
    for _ in range(3):
        plant.x = plant.x + rng.uniform(-1, 1, 5) * np.array([0.01, 0.01, 0.01, 0.05, 0.05])
        plant.xd = rng.uniform(-1, 1, 5) * np.array([0.05, 0.05, 0.05, 0.3, 0.3])
        plant._evaluate()
        arm = spec.armature[spec.slider_v]  # the model's slider armature: rotor + dt G
        M_ref, h_ref = _tree_terms(spec.model, plant.x, plant.xd)
        M, h = plant.mass_matrix(arm), plant.bias(arm)
        assert np.abs(M - M_ref).max() <= TERMS_RTOL * np.abs(M_ref).max()
        assert np.abs(h - h_ref).max() <= TERMS_RTOL * np.abs(h_ref).max()


def test_pose_reading_is_the_pinocchio_plants(robot):
    """The middle branch's encoders read the pose on an errored plant (what pose() returns)."""
    sc = _spec(robot, assembly_error=ERROR)
    pm = sc.plant.model
    plant = MinimalPlant(sc.plant, sc.actuators.velocity_gain, sc.dt)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = plant.x + rng.uniform(-1, 1, 5) * np.array([0.02, 0.02, 0.02, 0.1, 0.1])
        q = pm.full_state(x[None])[0][0]
        assert np.abs(middle_pose(q[sc.plant.middle_q]) - x).max() < 1e-15


def test_minimal_plant_is_a_plant(robot):
    """make_plant builds it; it starts where the Pinocchio plant does; both engines run it."""
    sc = _spec(robot, assembly_error=ERROR)
    plant, ref = make_plant(sc, "minimal"), make_plant(sc)
    assert isinstance(plant, MinimalPlant) and isinstance(plant, Plant)
    assert isinstance(ref, PinocchioPlant)
    assert np.abs(plant.sliders() - ref.sliders()).max() < 1e-15
    assert np.abs(plant.pose() - ref.pose()).max() < 1e-15
    assert np.abs(plant.slider_velocities()).max() == 0.0
    assert plant.closure_gap() == 0.0 and plant.finite()
    with pytest.raises(InputError, match="takes no plant settings"):
        make_plant(sc, "minimal", settings=object())
    s = SimulationSettings(plant="minimal")
    assert resolve_engine(None, s) == "core"  # the compiled engine has it too
    assert resolve_engine("python", s) == "python"


def test_compiled_and_numpy_terms_agree(robot):
    """The plant on the compiled Kane terms runs as its numpy twin (friction, wrench, tool)."""
    sc = build_scenario(robot, SimulationSettings(
        controller="fuzzy-pi", duration=0.2, assembly_error=ERROR, wrench=WRENCH, tool_mass=2.0,
        friction_viscous=300.0, friction_coulomb=10.0, friction_speed=0.05))
    g = sc.actuators.velocity_gain
    a = python.run(sc, plant=MinimalPlant(sc.plant, g, sc.dt, kane="core"))
    b = python.run(sc, plant=MinimalPlant(sc.plant, g, sc.dt, kane="numpy"))
    assert a.divergence is None and b.divergence is None
    # Kane's two engines agree to 1e-12 relative; the stable loop does not grow it (measured
    # 1.7e-16 m on the sliders and 6e-11 N on ~300 N forces).
    assert np.abs(a.sliders - b.sliders).max() < 1e-13
    assert np.abs(a.forces - b.forces).max() < 1e-8


#: Options of the short agreement runs at dt = 1 ms (0.5 s): each exercises one path of the
#: step (saturated G, the transmission's slider gain, friction's slope, the wrench, tool mass).
OPTIONS = {
    "force-pi": dict(controller="force-pi"),
    "internal-force, error": dict(controller="internal-force", assembly_error=ERROR),
    "compliance": dict(controller="force-pi", compliance=True),
    "saturation": dict(controller="position", saturation=True),
    "saturation, compliance, friction": dict(controller="position", saturation=True,
                                             compliance=True, friction_coulomb=10.0),
    "friction": dict(controller="fuzzy-pi", friction_viscous=300.0, friction_coulomb=10.0,
                     friction_speed=0.05),
    "wrench, tool mass": dict(controller="force-pi", wrench=WRENCH, tool_mass=5.0,
                              assembly_error=ERROR),
}
#: Cases on the weak, misfit plant (its drives saturate).
WEAK = {"saturation", "saturation, compliance, friction"}


@pytest.mark.parametrize("case", OPTIONS)
def test_agrees_with_pinocchio_plant(robot, case):
    """At dt = 1 ms every option runs on the minimal plant as on the reference plant.

    Both plants are first order in dt; at 1 ms their sliders differ by < 1e-8 m and their
    screw forces by < 0.05 N (measured worst of these cases 3.6e-9 m and 0.026 N, both with
    saturation; 3.5e-9 m and 3.1e-3 N without it).
    """
    s = SimulationSettings(duration=0.5, **OPTIONS[case])
    plant = weak_misfit(robot) if case in WEAK else None
    ref = simulate(robot, s, engine="python", plant_robot=plant)
    ours = simulate(robot, dataclasses.replace(s, plant="minimal"), plant_robot=plant)
    assert ref.completed and ours.completed, ours.error
    if case in WEAK:  # the saturated path ran, and on both plants alike
        assert sum(ours.saturated_steps) > 0
        assert ours.saturated_steps == ref.saturated_steps
    assert np.abs(ours.sliders - ref.sliders).max() < 1e-8
    assert np.abs(ours.forces_actual - ref.forces_actual).max() < 5e-2
    assert np.abs(ours.closure_residual).max() == 0.0


def _energy_run(robot, dt: float, duration: float = 0.3, integrator: str = "euler"):
    """Free-running minimal plant (no servo damping) under varying slider forces.

    The forces are held over each step, so their work over it is exactly f . (s+ - s).

    Returns the energy residual max |E_k - E_0 - W_k| [J] (E from Pinocchio's crba and
    potential at the tree state of (x, xd), W the forces' work) and the peak kinetic energy.
    """
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", dt=dt, duration=0.01),
                        plant_robot=heavier_plant(robot))
    spec = sc.plant
    arm = spec.armature.copy()
    arm[spec.slider_v] = spec.rotor_inertia          # the physical armature, no dt G
    plant = MinimalPlant(dataclasses.replace(spec, armature=arm), np.zeros(6), dt,
                         integrator=integrator)
    pm = spec.model
    pm.set_armature(spec.rotor_inertia)
    f_static = sc.initial_forces
    n = int(round(duration / dt))

    def energy() -> float:
        q, v, _ = pm.full_state(plant.x[None], plant.xd[None])
        return float(sum(pm.mechanical_energy(q[0], v[0])))

    e0, work, worst, peak = energy(), 0.0, 0.0, 0.0
    phase = np.arange(6) * 1.1
    for k in range(n):
        t = k * dt
        f = f_static + 40.0 * np.sin(2 * np.pi * 3.0 * t + phase)
        s0 = plant.sliders()
        plant.step(f)
        work += float(f @ (plant.sliders() - s0))    # constant force over the step
        e = energy()
        worst = max(worst, abs(e - e0 - work))
        peak = max(peak, pm.mechanical_energy(*(z[0] for z in pm.full_state(
            plant.x[None], plant.xd[None])[:2]))[0])
    return worst, peak


def test_power_balance_first_order(robot):
    """Slider power = dE/dt: the energy residual of the run halves with dt (first order)."""
    r = [_energy_run(robot, dt) for dt in (1e-3, 5e-4, 2.5e-4)]
    worst = [w for w, _ in r]
    orders = np.log2(np.array(worst[:-1]) / np.array(worst[1:]))
    assert np.all((orders > 0.8) & (orders < 1.3)), (worst, orders)
    assert worst[-1] < 1e-2 * r[-1][1]


def test_rk4_power_balance(robot):
    """RK4 balances the sliders' work to round-off, where Euler's residual is ~1e-2 J at 1 ms."""
    rk4, peak = _energy_run(robot, 1e-3, integrator="rk4")
    euler, _ = _energy_run(robot, 1e-3)
    assert rk4 < RK4_ENERGY_RTOL * peak
    assert rk4 < 1e-6 * euler, (rk4, euler)


def _held_input_run(robot, integrator: str, dt: float) -> np.ndarray:
    """The final state (x, x') (10,) of a free-running damped plant under a held input.

    The servos' damping G, slider friction and a platform wrench act within the step (RK4
    evaluates them at each stage); the slider forces f0 change every ``BLOCK_S``, a multiple
    of every dt, so every dt integrates the same ODE.
    """
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", duration=0.01,
                                                  friction_viscous=20.0, friction_coulomb=5.0),
                        plant_robot=heavier_plant(robot))
    spec, gain = sc.plant, sc.actuators.velocity_gain
    arm = spec.armature.copy()
    arm[spec.slider_v] = spec.rotor_inertia + dt * gain  # Euler's implicit dt G at this dt
    plant = MinimalPlant(dataclasses.replace(spec, armature=arm), gain, dt,
                         integrator=integrator)
    per = int(round(BLOCK_S / dt))
    phase = np.arange(6) * 1.1
    for k in range(int(round(HELD_RUN_S / dt))):
        t_block = (k // per) * BLOCK_S
        f0 = (sc.initial_forces + 2000.0 * np.cos(phase)  # [N]
              + 400.0 * np.sin(2 * np.pi * 5.0 * t_block + phase))
        plant.step(f0, None, np.asarray(WRENCH))
    assert plant.finite()
    return np.concatenate([plant.x, plant.xd])


@pytest.mark.parametrize(("integrator", "low", "high"), [("euler", 0.8, 1.3), ("rk4", 3.5, 5.0)])
def test_self_convergence_order(robot, integrator, low, high):
    """Halving dt: Euler's self-convergence error halves, RK4's falls ~16x (4th order)."""
    states = [_held_input_run(robot, integrator, dt) for dt in HELD_DTS]
    errors = np.array([np.abs(a - b).max() for a, b in zip(states[:-1], states[1:], strict=True)])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all((orders > low) & (orders < high)), (errors, orders)


def test_rk4_stability_limit(robot):
    """RK4 is stable below the servo damping's limit dt* = 2.785 / lambda_max, not above.

    lambda_max is the largest rate of the damping M^-1 J^T G J at the start pose (the
    physical armature) and 2.785 the real-axis bound of RK4's stability polynomial; the closed
    loop runs at 0.9 dt* and diverges at 1.1 dt*.
    """
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", duration=0.01))
    plant = MinimalPlant(sc.plant, sc.actuators.velocity_gain, sc.dt, integrator="rk4")
    J, gain = plant._J, sc.actuators.velocity_gain
    rates = np.linalg.eigvals(np.linalg.solve(plant.mass_matrix(), J.T @ (gain[:, None] * J)))
    # RK4's R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 is 1 again where 1 + z/2 + z^2/6 + z^3/24 = 0.
    roots = np.roots([1 / 24, 1 / 6, 1 / 2, 1])
    bound = -roots[np.abs(roots.imag) < 1e-12].real[0]
    limit = bound / rates.real.max()
    assert 1e-3 < limit < 2e-3  # the default dt is inside it
    for factor, stable in ((0.9, True), (1.1, False)):
        dt = factor * limit
        s = SimulationSettings(controller="force-pi", plant="minimal", plant_integrator="rk4",
                               dt=dt, record_dt=dt, duration=1000 * dt)
        if stable:
            assert simulate(robot, s, engine="core").completed
        else:
            with pytest.raises(DivergenceError):
                simulate(robot, s, engine="core")


def test_integrator_refused_off_the_minimal_plant():
    """plant_integrator other than euler is refused by name on another plant and with springs."""
    for plant in ("pinocchio", "mujoco"):
        with pytest.raises(SettingError, match="plant_integrator") as exc:
            SimulationSettings(plant=plant, plant_integrator="rk4")
        assert exc.value.field == "plant_integrator"
    with pytest.raises(SettingError, match="compliance"):
        SimulationSettings(plant="minimal", plant_integrator="rk4", compliance=True)
    with pytest.raises(SettingError, match="plant_integrator"):
        SimulationSettings(plant="minimal", plant_integrator="rk2")
    assert SimulationSettings().plant_integrator == "euler"


def test_integrator_refused_by_the_plant(robot):
    """MinimalPlant names an unknown integrator."""
    sc = _spec(robot)
    with pytest.raises(InputError, match="integrator"):
        MinimalPlant(sc.plant, sc.actuators.velocity_gain, sc.dt, integrator="rk2")


def test_euler_step_is_unchanged(robot):
    """The default step is semi-implicit Euler of the plant's own terms, bit for bit.

    x'' = (M + J^T A J + m E)^-1 (J^T (f0 - G s') - bias(A) + J_P^T w) with A = rotor + dt G,
    then x'+ = x' + dt x'', x+ = x + dt x'+: recomputed here from the public terms.
    """
    sc = _spec(robot, tool_mass=0.5)
    spec, gain = sc.plant, sc.actuators.velocity_gain
    plant = MinimalPlant(spec, gain, sc.dt)
    assert plant.integrator == "euler"
    f0 = sc.initial_forces + 30.0
    for _ in range(3):
        x, xd, sd, arm = plant.x, plant.xd, plant.slider_velocities(), spec.armature[spec.slider_v]
        rhs = plant._J.T @ (f0 - gain * sd) - plant.bias(arm) + plant._wrench_forces(
            np.asarray(WRENCH))
        c = np.linalg.cholesky(plant.mass_matrix(arm))
        xdd = np.linalg.solve(c.T, np.linalg.solve(c, rhs))
        plant.step(f0, None, np.asarray(WRENCH))
        assert np.array_equal(plant.xd, xd + sc.dt * xdd)
        assert np.array_equal(plant.x, x + sc.dt * (xd + sc.dt * xdd))


def test_settings_without_the_integrator_read_as_euler():
    """A settings table written before plant_integrator existed reads as the default Euler."""
    data = SimulationSettings(plant="minimal").to_dict()
    del data["plant_integrator"]
    assert SimulationSettings.from_dict(data) == SimulationSettings(plant="minimal")


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_workspace_exit_stops_with_the_state_divergence(robot, integrator):
    """A leg leaving its reach mid-run stops both engines with "state", the samples kept.

    The Python plant also says why; both stop at the same step (RK4: at a stage of it).
    """
    s = SimulationSettings(controller="force-pi", duration=0.5, plant="minimal",
                           wrench=(2.0e5, 0.0, 0.0, 0.0, 0.0, 0.0), saturation=True,
                           max_force_n=1e12, max_current_a=1e12, plant_integrator=integrator)
    stops = {}
    for engine in ("python", "core"):
        with pytest.raises(DivergenceError, match="non-finite state") as exc:
            simulate(robot, s, engine=engine)
        assert exc.value.quantity == "state"
        res = exc.value.partial
        assert not res.completed and 0.0 < res.t[-1] < 0.5
        assert np.isfinite(res.sliders).all()
        stops[engine] = (str(exc.value), res.t.size)
    assert "no real solution" in stops["python"][0]
    assert stops["python"][1] == stops["core"][1]
    assert stops["core"][0] in stops["python"][0]  # the same time, without the reason


def test_failure_is_named(robot):
    """A pose above the fixed frame makes the state NaN and says why."""
    sc = _spec(robot)
    plant = MinimalPlant(sc.plant, sc.actuators.velocity_gain, sc.dt)
    plant.x = plant.x * np.array([1, 1, -1, 1, 1])
    plant._evaluate()
    assert not plant.finite() and "below the fixed frame" in plant.failure
    assert np.isnan(plant.sliders()).all()
    plant.step(sc.initial_forces)  # a failed plant stays failed
    assert not plant.finite()


@pytest.fixture(scope="module")
def agreement(robot):
    """The docs' study: both controllers, delay + Smith, errored heavier plant, 7 s."""
    return plant_agreement(robot)


@pytest.mark.slow
def test_agreement_converges_at_first_order(agreement):
    """Minimal vs Pinocchio plant: the slider difference halves with dt (first order)."""
    for ctl in agreement.controllers:
        rows = agreement.rows_of(ctl)
        assert [r.dt for r in rows] == list(agreement.dts)
        orders = agreement.orders(ctl, "slider_m")
        assert np.all((orders > 0.8) & (orders < 1.3)), orders
        # The forces converge at least as fast.
        assert np.all(agreement.orders(ctl, "force_n") > 0.8)


@pytest.mark.slow
def test_agreement_at_the_finest_step(agreement):
    """At dt = 0.125 ms over 7 s: sliders within 1e-6 m, screw forces within 1e-3 N."""
    assert min(agreement.dts) == 1.25e-4 and agreement.duration == 7.0
    for ctl in agreement.controllers:
        finest = agreement.rows_of(ctl)[-1]
        assert finest.completed
        assert finest.slider_m < 1e-6 and finest.force_n < 1e-3


def test_heavier_plant(robot):
    """The study's plant carries a 1.2x platform and nothing else changes."""
    heavy = heavier_plant(robot)
    assert isinstance(heavy, Robot)
    p, q = robot.params.inertia, heavy.params.inertia
    assert q.platform_mass == pytest.approx(1.2 * p.platform_mass)
    assert dataclasses.replace(q, platform_mass=p.platform_mass) == p
