"""Assembly errors: the errored plant's geometry, its models, its input and its first pose."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from conftest import random_states

from pusupu.description.assembly import AssemblyErrors, parse_assembly_error
from pusupu.description.params import default_parameter_file, load_params
from pusupu.description.robot import Robot
from pusupu.description.urdf import closures_text, robot_fingerprint, urdf_text
from pusupu.dynamics import KaneModel, PinocchioModel
from pusupu.dynamics.kane import ENGINES
from pusupu.errors import AssemblyError, ParameterError, SettingError
from pusupu.peers.mujoco import MujocoPlant
from pusupu.simulation import SimulationSettings, build_scenario, simulate

#: The issue's error size: +-0.3 mm on every component [m].
SIZE = 3e-4
#: Kane against Pinocchio, relative to max |u*| (the cross-validation bound).
AGREE_TOL = 1e-9
#: Closure residual of a state built from the kinematics [m].
CLOSURE_TOL = 1e-12
#: Newton's tolerance in the five-slider forward kinematics [m], with round-off room.
FK_TOL = 1e-11
ARRAYS = ("rail_xy", "hinge_local", "link_lengths", "rail_z_offset", "u_joint_rotations",
          "jacobian_scale")


@pytest.fixture(scope="module")
def errored(robot) -> Robot:
    """The default robot built with seeded +-0.3 mm errors."""
    return robot.with_assembly_errors(
        AssemblyErrors.random(SIZE, 1, robot.params.geometry.rail_radius))


def test_zero_errors_are_the_nominal_robot_bit_for_bit(robot):
    """All-zero errors give exactly the nominal arrays, URDF, closures and Kane forces."""
    zero = robot.with_assembly_errors(AssemblyErrors())
    for name in ARRAYS:
        assert np.array_equal(getattr(zero, name), getattr(robot, name)), name
    assert urdf_text(zero) == urdf_text(robot) and closures_text(zero) == closures_text(robot)
    pose, vel, acc = random_states(robot, 40, 11)
    for engine in ENGINES:
        a = KaneModel(robot, engine=engine).inverse_dynamics(pose, vel, acc)
        b = KaneModel(zero, engine=engine).inverse_dynamics(pose, vel, acc)
        assert np.array_equal(a.forces, b.forces) and np.array_equal(a.rhs, b.rhs)
    assert zero.assembly_errors.is_zero and robot.nominal() is robot


def test_random_draw_is_seeded_and_inside_its_band(robot):
    """The same seed draws the same errors; every component is inside +-size (azimuth size/R)."""
    R = robot.params.geometry.rail_radius
    a, b = AssemblyErrors.random(SIZE, 4, R), AssemblyErrors.random(SIZE, 4, R)
    assert a == b and a != AssemblyErrors.random(SIZE, 5, R)
    d = a.to_dict()
    lengths = np.concatenate([np.ravel(d[k]) for k in d if k != "rail_azimuth"])
    assert np.max(np.abs(lengths)) <= SIZE and np.max(np.abs(d["rail_azimuth"])) <= SIZE / R
    assert np.max(np.abs(lengths)) > 0.5 * SIZE  # a band is drawn, not a point
    assert AssemblyErrors.random(0.0, 4, R).is_zero


def test_errors_move_the_geometry_as_stated(robot):
    """Each field moves its own array; the middle base moves all rails the opposite way."""
    g = robot.params.geometry
    e = AssemblyErrors(rail_azimuth=(1e-3,) + (0.0,) * 5, rail_radius=(0.0, 2e-4) + (0.0,) * 4,
                       slider_zero=(0.0, 0.0, 1e-4, 0.0, 0.0, 0.0),
                       u_joint=((0.0, 0.0, 0.0),) * 3 + ((1e-4, -2e-4, 3e-4),)
                       + ((0.0, 0.0, 0.0),) * 2,
                       hinge=((0.0, 0.0, 0.0),) * 4 + ((0.0, 1e-4, 0.0),) + ((0.0, 0.0, 0.0),),
                       link_length=(0.0,) * 5 + (-1e-4,), middle_base=(1e-4, 0.0, -1e-4))
    r = robot.with_assembly_errors(e)
    phi0 = math.radians(g.rail_azimuths_deg[0]) + 1e-3
    shift = np.array([1e-4, 0.0])
    assert np.allclose(r.rail_xy[0], g.rail_radius * np.array([math.cos(phi0), math.sin(phi0)])
                       - shift, atol=1e-15)
    assert math.isclose(np.linalg.norm(r.rail_xy[1] + shift), g.rail_radius + 2e-4,
                        rel_tol=1e-12)
    assert np.allclose(r.rail_xy[3] - robot.rail_xy[3], np.array([1e-4, -2e-4]) - shift,
                       atol=1e-15)
    assert np.allclose(r.rail_z_offset, [1e-4, 1e-4, 2e-4, 4e-4, 1e-4, 1e-4], atol=1e-15)
    moved = np.zeros((6, 3))
    moved[4, 1] = 1e-4
    assert np.allclose(r.hinge_local - robot.hinge_local, moved, atol=1e-15)
    assert np.allclose(r.link_lengths, g.link_length - np.array([0, 0, 0, 0, 0, 1e-4]),
                       atol=1e-15)
    assert robot_fingerprint(r) != robot_fingerprint(robot)


def test_errored_kinematics_round_trip(errored):
    """IK then FK of the errored robot returns the pose; its five-slider FK agrees."""
    pose, _, _ = random_states(errored, 30, 2)
    s = errored.inverse_kinematics(pose)
    assert np.max(np.abs(errored.forward_kinematics(s, guess=pose + 1e-3) - pose)) < 1e-10
    five = errored.assembled_pose(s[0, :5], pose[0] + 1e-3)
    assert np.max(np.abs(five - pose[0])) < 1e-10


def test_errored_urdf_closes_where_the_kinematics_says(errored):
    """The errored URDF and closures are closed at the errored kinematics' tree state."""
    pm = PinocchioModel(errored)
    pose, vel, acc = random_states(errored, 50, 3)
    q, v, a = pm.full_state(pose, vel, acc)
    assert max(pm.closure_residuals(q, v, a).max_norms()) < CLOSURE_TOL
    # The slider joint is the coordinate; the U-joint centre stands rail_z_offset above it.
    assert np.array_equal(q[:, pm.tree_q_indices][:, [5 + 3 * k for k in range(6)]],
                          errored.inverse_kinematics(pose))


@pytest.mark.parametrize("engine", ENGINES)
def test_errored_kane_matches_errored_pinocchio(errored, robot, engine):
    """Kane on the errored geometry gives Pinocchio's forces on the errored URDF (1e-9 rel.)."""
    pose, vel, acc = random_states(errored, 100, 7)
    ours = KaneModel(errored, engine=engine).inverse_dynamics(pose, vel, acc).forces
    ref = PinocchioModel(errored).inverse_dynamics(pose, vel, acc).forces
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(ours - ref)) / scale < AGREE_TOL
    # ... and the nominal model is measurably wrong on that plant (the test has teeth).
    nominal = KaneModel(robot, engine=engine).inverse_dynamics(pose, vel, acc).forces
    assert np.max(np.abs(nominal - ref)) / scale > 1e3 * AGREE_TOL


def test_compiled_kane_matches_numpy_on_errored_geometry(errored):
    """The compiled Kane takes the per-leg arrays: it equals the numpy reference to 1e-12."""
    pose, vel, acc = random_states(errored, 60, 8)
    a = KaneModel(errored, engine="core").inverse_dynamics(pose, vel, acc)
    b = KaneModel(errored, engine="numpy").inverse_dynamics(pose, vel, acc)
    assert np.max(np.abs(a.forces - b.forces)) <= 1e-12 * np.max(np.abs(b.forces))
    s_core = KaneModel(errored, engine="core").slider_motion(pose, vel, acc)
    s_np = KaneModel(errored, engine="numpy").slider_motion(pose, vel, acc)
    for x, y in zip(s_core, s_np, strict=True):
        assert np.max(np.abs(x - y)) < 1e-14


def test_mujoco_compiles_the_errored_mechanism(errored):
    """MuJoCo's plant of the errored robot is closed at the errored kinematics' state."""
    plant = MujocoPlant(errored)
    pose, vel, _ = random_states(errored, 1, 9)
    q, v, _ = errored.tree_state(pose, vel)
    plant.set_state(q[0], v[0])
    mujoco.mj_forward(plant.model, plant.data)
    assert plant.closure_gap() < 1e-9
    assert np.max(np.abs(plant.sliders() - errored.inverse_kinematics(pose[0]))) < 1e-15


def test_errored_plant_starts_at_the_nominal_slider_references(robot, errored):
    """build_scenario puts the errored plant's sliders 1-5 at the model's references, closed."""
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", duration=0.05),
                        plant_robot=errored)
    pm = sc.plant.model
    assert np.max(np.abs(sc.plant.q0[sc.plant.slider_q[:5]] - sc.slider_ref[0])) < FK_TOL
    assert pm.closure_residuals(sc.plant.q0).max_norms()[0] < CLOSURE_TOL
    assert np.array_equal(sc.plant.v0, np.zeros_like(sc.plant.v0))
    assert pm.robot is errored and sc.robot_fingerprint == robot_fingerprint(robot)


def test_assembly_error_setting_draws_the_plant(robot, errored):
    """settings.assembly_error = (size, seed) builds the plant of AssemblyErrors.random."""
    s = SimulationSettings(controller="force-pi", duration=0.05, assembly_error=(SIZE, 1))
    assert build_scenario(robot, s).plant.model.robot.assembly_errors == errored.assembly_errors
    assert SimulationSettings.from_dict(s.to_dict()) == s


def test_zero_error_plant_runs_as_the_nominal_one(robot):
    """simulate() with a zero-error plant robot gives the nominal run bit for bit."""
    s = SimulationSettings(controller="force-pi", duration=0.1)
    a = simulate(robot, s)
    b = simulate(robot, s, plant_robot=robot.with_assembly_errors(AssemblyErrors()))
    for name in ("pose_actual", "sliders", "forces_actual", "currents", "closure_residual"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@pytest.mark.parametrize("engine", ["core", "python"])
def test_force_pi_run_on_an_errored_plant_completes(robot, errored, engine):
    """A closed-loop force-PI run with +-0.3 mm errors completes with its closures held."""
    s = SimulationSettings(controller="force-pi", duration=0.5)
    res = simulate(robot, s, plant_robot=errored, engine=engine)
    nominal = simulate(robot, s, engine=engine)
    assert res.completed and res.closure_residual.max() < 1e-6
    assert not np.array_equal(res.forces_actual, nominal.forces_actual)
    # The plant is measured through its middle branch: within a few error sizes of the path.
    assert np.max(np.abs(res.pose_actual[:, :3] - res.pose_desired[:, :3])) < 5 * SIZE


def test_mujoco_runs_the_same_errored_plant(robot, errored):
    """MuJoCo's errored plant follows Pinocchio's far closer than either follows the nominal."""
    s = SimulationSettings(controller="force-pi", duration=0.3)
    mj = simulate(robot, dataclasses.replace(s, plant="mujoco"), plant_robot=errored)
    pin_run = simulate(robot, s, plant_robot=errored)
    nominal = simulate(robot, s)
    assert mj.completed
    gap = np.max(np.abs(mj.sliders - pin_run.sliders))
    assert gap < 1e-3 * np.max(np.abs(pin_run.sliders - nominal.sliders))


def test_unreachable_leg_is_named_with_its_shortfall(robot):
    """A link too short to reach its hinge at home raises AssemblyError naming leg and mm."""
    e = AssemblyErrors(link_length=(0.0, 0.0, -0.2, 0.0, 0.0, 0.0))
    with pytest.raises(AssemblyError) as info:
        robot.with_assembly_errors(e)
    assert info.value.legs == (3,) and info.value.margin < 0
    assert "leg 3 by" in str(info.value) and "mm" in str(info.value)
    assert isinstance(info.value, ParameterError) and info.value.field == "assembly_errors"
    # Nothing lost: the robot it was asked of is untouched and still builds its errors.
    assert robot.params.assembly_errors is None and robot.link_lengths[2] == \
        robot.params.geometry.link_length


def test_plant_that_cannot_assemble_at_the_first_pose_is_named(robot):
    """A plant reaching home but not the first pose's slider references names the leg."""
    g = robot.params.geometry
    mot = robot.motion(robot.home_pose)
    reach = g.link_length - np.hypot(*(mot.B[0, 2, :2] - robot.rail_xy[2]))
    # Leg 3 a little short of its reach at home cannot be put at the nominal slider height.
    e = AssemblyErrors(link_length=(0.0, 0.0, -(reach - 0.5 * g.min_reach_margin), 0.0, 0.0,
                                    0.0))
    short = robot.with_assembly_errors(e)
    with pytest.raises(AssemblyError) as info:
        build_scenario(robot, SimulationSettings(trajectory="hold", duration=0.05),
                       plant_robot=short)
    assert 3 in info.value.legs and "leg" in str(info.value)


def _toml(tmp_path, table: str):
    p = tmp_path / "robot.toml"
    p.write_text(default_parameter_file().read_text() + "\n[assembly_errors]\n" + table)
    return p


def test_toml_section_is_read(tmp_path, robot):
    """[assembly_errors] in the parameter file gives the robot those errors (omitted: zero)."""
    p = _toml(tmp_path, "link_length = [1e-4, 0, 0, 0, 0, -2e-4]\n"
                        "hinge = [[0, 0, 1e-4], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], "
                        "[0, 0, 0]]\n")
    params = load_params(p)
    assert params.assembly_errors == AssemblyErrors(
        link_length=(1e-4, 0.0, 0.0, 0.0, 0.0, -2e-4),
        hinge=((0.0, 0.0, 1e-4),) + ((0.0, 0.0, 0.0),) * 5)
    r = Robot.from_params(params)
    assert np.allclose(r.link_lengths - robot.link_lengths, [1e-4, 0, 0, 0, 0, -2e-4],
                       atol=1e-16)
    assert dataclasses.replace(params, assembly_errors=None, source=None) == \
        dataclasses.replace(robot.params, source=None)


@pytest.mark.parametrize("table, field, words", [
    ("link_length = [0, 0, 0, 0, 0]\n", "assembly_errors.link_length", "expected 6"),
    ("slider_zero = [0, 0, nan, 0, 0, 0]\n", "assembly_errors.slider_zero", "leg 3"),
    ("rail_radius = [0, 0, 0, 0, inf, 0]\n", "assembly_errors.rail_radius", "leg 5"),
    ("rail_azimuth = [0, 0, 0, 0, 0, 'x']\n", "assembly_errors.rail_azimuth", "leg 6"),
    ("u_joint = [[0, 0, 0], [0, 0, 0], [0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]\n",
     "assembly_errors.u_joint[leg 3]", "expected 3"),
    ("middle_base = [0, 0, nan]\n", "assembly_errors.middle_base", "z"),
    ("link = [0, 0, 0, 0, 0, 0]\n", "assembly_errors", "unknown"),
])
def test_bad_toml_section_names_field_and_leg(tmp_path, table, field, words):
    """Wrong lengths, non-finite values, non-numbers and unknown fields are named."""
    with pytest.raises(ParameterError) as info:
        load_params(_toml(tmp_path, table))
    assert info.value.field == field and words in str(info.value)


@pytest.mark.parametrize("text, expected", [
    ("0.3", (float("0.3") * 1e-3, 0)), ("0.3,7", (float("0.3") * 1e-3, 7)),
    (" 1 , 2 ", (1e-3, 2)), ("0", (0.0, 0)),
])
def test_cli_form_is_parsed(text, expected):
    """SIZE_MM[,SEED] gives (size [m], seed), a valid assembly_error setting."""
    assert parse_assembly_error(text) == expected
    assert SimulationSettings(assembly_error=expected).assembly_error == expected


@pytest.mark.parametrize("text", ["", "x", "-0.3", "nan", "0.3,-1", "0.3,1.5", "0.3,1,2"])
def test_cli_form_refuses_bad_values(text):
    """A non-number, negative or non-finite size, a bad seed or extra parts: SettingError."""
    with pytest.raises(SettingError) as info:
        parse_assembly_error(text)
    assert info.value.field == "assembly_error"


def test_settings_written_before_the_field_read_as_no_errors():
    """A settings table without assembly_error (an older result file) reads as None."""
    d = SimulationSettings().to_dict()
    del d["assembly_error"]
    assert SimulationSettings.from_dict(d) == SimulationSettings()
