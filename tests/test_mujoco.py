"""MuJoCo as an independent engine: bodies, tree dynamics, closed-loop ID, and the servo plant."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from conftest import random_states

from pusupu.description.robot import TREE_JOINTS, Robot
from pusupu.description.urdf import write_description
from pusupu.dynamics import KaneModel, PlatformWrench
from pusupu.errors import EngineMismatchError, InputError, ParameterError
from pusupu.peers.mujoco import (  # MuJoCo is in the test extra: never skip these in CI
    MujocoPlant,
    MujocoSettings,
    compare_bodies,
)
from pusupu.simulation import SimulationSettings, build_scenario, simulate
from pusupu.simulation.engines.python import ClosedLoop
from pusupu.simulation.plants import MujocoLoopPlant, make_plant
from pusupu.studies.cross_engine import CheckTolerances, loop_differences

#: Mass matrix [kg, kg m, kg m^2] and bias forces [N, N m] against Pinocchio's tree (measured
#: 1.4e-14 and 2.3e-13).
TREE_TOL = 1e-8
#: Closure Jacobian against Pinocchio's at closed states (measured 6e-16).
JACOBIAN_TOL = 1e-12
#: Inverse dynamics: u* against Kane, closure forces against Pinocchio [N] (measured 1.2e-12 N).
FORCE_TOL = 1e-7
#: The closed-loop bounds (measured on the 1 s force-PI run: sliders 2.0e-8 m, position
#: 5.2e-7 m, angles 2.9e-7 rad, internal force 0.078 N at t = 0.01 s and 8.0e-5 N after
#: 0.1 s; bounds 1e-7 m, 2e-6 m, 1e-6 rad, 0.3 N, 5e-4 N; see CheckTolerances).
LOOP = CheckTolerances()
#: MuJoCo's stiff closures stay below this gap under load [m] (measured 4.2e-7 m).
STIFF_CLOSURE = 1e-6


def _variant(robot, **inertia) -> Robot:
    p = robot.params
    return Robot.from_params(dataclasses.replace(p, inertia=dataclasses.replace(p.inertia,
                                                                                **inertia)))


@pytest.fixture(scope="module")
def plant(robot):
    return MujocoPlant(robot)


@pytest.fixture(scope="module")
def mechanism(robot):
    """The mechanism alone (no rotor armature): what Kane and PinocchioModel(robot) model."""
    return MujocoPlant(robot, MujocoSettings(rotor_inertia=False))


@pytest.fixture(scope="module")
def runs(robot):
    s = SimulationSettings(controller="force-pi", duration=1.0)
    return _on_mujoco(robot, s), simulate(robot, s)


def _on_mujoco(robot, s: SimulationSettings, mujoco_settings=None):
    """The same run with MuJoCo as the plant (the one loop, the Python engine)."""
    return simulate(robot, dataclasses.replace(s, plant="mujoco"), plant_settings=mujoco_settings)


def _pin_order(x, indices):
    out = np.empty_like(x)
    out[:, indices] = x
    return out


def test_bodies_match_pinocchio_and_the_parameters(robot, plant):
    """Each MuJoCo body has Pinocchio's mass, CoM and inertia, and the parameters' masses."""
    b = plant.bodies
    assert b.bodies == len(TREE_JOINTS) and max(b.mass, b.com, b.inertia) < 1e-12
    p = robot.params.inertia
    expected = {"m_u1": p.cross_mass, "m_u2": p.middle_upper_mass, "m_slide": p.middle_lower_mass,
                "m_u4": p.cross_mass, "m_u5": p.platform_mass}
    for i in range(1, 7):
        expected |= {f"slider_{i}": p.slider_mass, f"ua_{i}": p.cross_mass,
                     f"ub_{i}": p.link_mass}
    for joint, mass in expected.items():
        assert plant.body_inertia(joint)[0] == mass
    assert np.isclose(plant.body_inertia("ub_1")[2][2, 2], p.rod_axial_inertia, rtol=1e-9)
    assert np.allclose(plant.slider_armature, robot.params.motor.reflected_inertia)


def test_body_mismatch_names_the_body(robot, plant):
    """A MuJoCo model of another robot fails the body check, naming the body and quantity."""
    heavier = MujocoPlant(_variant(robot, platform_mass=robot.params.inertia.platform_mass + 1))
    with pytest.raises(EngineMismatchError, match="'platform'") as info:
        compare_bodies(heavier, plant.pinocchio)
    assert info.value.body == "platform" and info.value.quantity == "mass"


@pytest.mark.parametrize(("change", "message"), [
    ({"rod_axial_inertia": 0.0}, "positive eigenvalues"),
    ({"cross_mass": 0.0, "cross_inertia": 0.0}, "mjMINVAL"),
])
def test_slender_rods_and_massless_crosses_are_refused(robot, tmp_path, change, message):
    """MuJoCo refuses the paper's idealisation (rods without axial inertia, massless crosses)."""
    other = _variant(robot, **change)
    urdf, _ = write_description(other, tmp_path)
    with pytest.raises(ParameterError, match=message):
        MujocoPlant(other, urdf_path=urdf)


def test_mass_matrix_and_bias_equal_pinocchio(robot, plant):
    """MuJoCo's mass matrix (armature included) and bias forces are Pinocchio's tree's."""
    rng = np.random.default_rng(41)
    pose, vel, _ = random_states(robot, 40, seed=41)
    q, v, _ = robot.tree_state(pose, vel)
    q = q + rng.normal(scale=0.05, size=q.shape)  # off the closures: any tree state
    v = v + rng.normal(scale=0.2, size=v.shape)
    M, bias, _, _, _ = plant.tree_quantities(q, v)
    pm = plant.pinocchio
    tv = pm.tree_v_indices
    qp, vp = _pin_order(q, pm.tree_q_indices), _pin_order(v, tv)
    assert np.max(np.abs(M - pm.mass_matrix(qp)[:, tv][:, :, tv])) < TREE_TOL
    assert np.max(np.abs(bias - pm.bias_forces(qp, vp)[:, tv])) < TREE_TOL
    assert np.abs(bias).max() > 10.0  # gravity and velocity terms are really compared


def test_closure_jacobian_equals_pinocchio(robot, plant):
    """The connect equalities' Jacobian is Pinocchio's tip-minus-hinge closure Jacobian."""
    pose, _, _ = random_states(robot, 20, seed=42)
    q, _, _ = robot.tree_state(pose)
    Jc = plant.tree_quantities(q)[2]
    pm = plant.pinocchio
    ref = pm.closure_jacobian(_pin_order(q, pm.tree_q_indices))[:, :, pm.tree_v_indices]
    assert np.max(np.abs(Jc - ref)) < JACOBIAN_TOL


@pytest.mark.parametrize("kind", ["reference", "validation", "random"])
def test_inverse_dynamics_equals_kane(robot, reference, validation, mechanism, kind):
    """The rigid closed-loop ID from MuJoCo's M, bias and J_c gives Kane's u*, n, G and F'."""
    if kind == "random":
        pose, vel, acc = random_states(robot, 200, seed=43)
        rng = np.random.default_rng(43)
        w = PlatformWrench(force=rng.normal(size=(200, 3)) * 50.0,
                           moment=rng.normal(size=(200, 3)) * 10.0)
    else:
        tr = reference if kind == "reference" else validation
        pose, vel, acc, w = tr.pose, tr.vel, tr.acc, None
    got = mechanism.inverse_dynamics(pose, vel, acc, w)
    kane = KaneModel(robot).inverse_dynamics(pose, vel, acc, w)
    pin_id = mechanism.pinocchio.inverse_dynamics(pose, vel, acc, w)
    assert np.max(np.abs(got.forces - kane.forces)) < FORCE_TOL
    assert np.max(np.abs(got.internal_direction - kane.internal_direction)) < 1e-9
    assert np.max(np.abs(got.G - kane.G)) < 1e-12
    assert np.max(np.abs(got.rhs - kane.rhs)) < FORCE_TOL
    assert np.max(np.abs(got.closure_forces - pin_id.closure_forces)) < FORCE_TOL


def test_inverse_dynamics_equals_kane_with_heavy_crosses_and_spinning_rods(robot):
    """An engine nobody here wrote confirms Kane's cross and rod-spin terms at large values."""
    heavy = _variant(robot, rod_axial_inertia=1e-2, cross_mass=0.5, cross_inertia=2e-4)
    pose, vel, acc = random_states(robot, 100, seed=44)
    got = MujocoPlant(heavy, MujocoSettings(rotor_inertia=False)).inverse_dynamics(pose, vel,
                                                                                   acc)
    kane = KaneModel(heavy).inverse_dynamics(pose, vel, acc)
    shipped = KaneModel(robot).inverse_dynamics(pose, vel, acc)
    assert np.max(np.abs(got.forces - kane.forces)) < FORCE_TOL
    assert np.max(np.abs(kane.forces - shipped.forces)) > 1e3 * FORCE_TOL  # terms that weigh


def test_closed_loop_run_agrees_with_the_project_plant(runs):
    """The project's servos on MuJoCo (stiff closures) and on Pinocchio agree over 1 s."""
    theirs, ours = runs
    assert theirs.completed and ours.completed and theirs.t[-1] == pytest.approx(1.0)
    d = loop_differences(theirs, ours)
    assert d["slider"] < LOOP.slider and d["position"] < LOOP.position
    assert d["angle"] < LOOP.angle and d["internal"] < LOOP.internal
    assert d["internal_settled"] < LOOP.internal_settled
    # The run really moves the sliders and loads the loops: the agreement is not at rest.
    assert np.ptp(ours.sliders, axis=0).max() > 1e-3
    assert np.abs(ours.forces_actual).min() > 50.0
    assert np.max(theirs.closure_residual) < STIFF_CLOSURE


def test_default_solref_opens_the_loops(robot, runs):
    """MuJoCo's default closure softness (solref 0.02 1) lets the loops open by ~0.4 mm."""
    soft = MujocoSettings(solref=(0.02, 1.0), solimp=(0.9, 0.95, 0.001))
    run = _on_mujoco(robot, SimulationSettings(controller="force-pi", duration=0.2), soft)
    assert 1e-4 < np.max(run.closure_residual) < 1e-3
    assert np.max(runs[0].closure_residual) < 1e-2 * np.max(run.closure_residual)


def test_refsafe_floor_on_the_time_constant():
    """With refsafe MuJoCo acts on max(solref time constant, 2 dt)."""
    assert MujocoSettings().effective_timeconst == pytest.approx(0.002)
    assert MujocoSettings(refsafe=False).effective_timeconst == pytest.approx(0.0005)
    assert MujocoSettings(solref=(0.02, 1.0)).effective_timeconst == pytest.approx(0.02)


def test_servo_loop_keeps_the_plant_state(robot):
    """Stepping the loop advances MuJoCo's state and the recorded sliders follow the reference."""
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", duration=0.05,
                                                  plant="mujoco"))
    loop = ClosedLoop(sc)
    assert isinstance(loop.plant, MujocoLoopPlant)
    q0, _ = loop.plant.mujoco.tree_state()
    for _ in range(sc.n_steps):
        loop.step()
    out = loop.output()
    assert loop.k == sc.n_steps == 50 and out.t.size == sc.n_records
    assert not np.array_equal(loop.plant.mujoco.tree_state()[0], q0)
    assert np.max(np.abs(out.sliders[:, :5] - sc.slider_ref_all[::sc.record_every, :5])) < 1e-4


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"solref": (0.0, 1.0)}, "solref"),
    ({"solimp": (0.99, 1.5, 0.001)}, "solimp"),
    ({"timestep": -1e-3}, "timestep"),
    ({"solver_iterations": 0}, "solver_iterations"),
])
def test_bad_settings_name_the_field(kwargs, field):
    """Invalid MuJoCo settings raise InputError naming the field."""
    with pytest.raises(InputError, match=field):
        MujocoSettings(**kwargs)


@pytest.mark.parametrize("kwargs", [
    {"controller": "fuzzy-pi"},
    {"controller": "force-pi", "delay": 0.05, "smith": True, "delay_preview": True},
])
def test_any_scenario_runs_on_the_mujoco_plant(robot, kwargs):
    """The fuzzy-PI and the delayed Smith-predicted loop run on MuJoCo as on the project plant."""
    s = SimulationSettings(duration=0.3, **kwargs)
    theirs, ours = _on_mujoco(robot, s), simulate(robot, s)
    d = loop_differences(theirs, ours)
    assert d["slider"] < LOOP.slider and d["position"] < LOOP.position
    assert d["angle"] < LOOP.angle and d["internal"] < LOOP.internal
    assert np.max(np.abs(theirs.command6 - ours.command6)) < LOOP.internal


def test_timestep_must_be_the_control_period(robot):
    """A MuJoCo step other than the scenario's dt is refused, naming both."""
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", duration=0.01))
    with pytest.raises(InputError, match="timestep"):
        make_plant(sc, "mujoco", MujocoSettings(timestep=2e-3))


def test_check_command_json(capsys):
    """`pusupu check --engine mujoco --json` prints the figures with ok true."""
    from pusupu.cli import main

    assert main(["check", "--engine", "mujoco", "--json", "--samples", "20"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] is True and out["mujoco_version"]
    assert out["id_force_error"] < FORCE_TOL and out["loop_slider_error"] < LOOP.slider
    assert out["id_samples"] == 1400 + 20
