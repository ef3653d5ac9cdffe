"""An external wrench and a tool mass on the platform act in the closed loop, on both plants."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pusupu.dynamics import KaneModel, PlatformWrench
from pusupu.errors import InputError, SettingError
from pusupu.simulation import SimulationSettings, simulate
from pusupu.wrench_file import read_wrench

WRENCH = (20.0, -10.0, -50.0, 2.0, -1.0, 3.0)  # [N] at O_B, [N m] about O_B, frame A


def _generalized(robot, result, k: int) -> np.ndarray:
    """J_H^T F of the recorded slider forces at sample k: the internal part cancels."""
    return robot.jacobian(result.pose_actual[k]).T @ result.forces_actual[k]


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
def test_held_platform_carries_the_wrench_as_kane_says(robot, plant):
    """At rest under a constant wrench J^T F equals Kane's J^T u* of the loaded pose."""
    s = SimulationSettings(controller="force-pi", trajectory="hold", duration=1.0,
                           wrench=WRENCH, plant=plant)
    res = simulate(robot, s)
    k = -1
    pose = res.pose_actual[k]
    kane = KaneModel(robot).inverse_dynamics(
        pose, np.zeros(5), np.zeros(5),
        PlatformWrench(np.array(WRENCH[:3]), np.array(WRENCH[3:])))
    want = robot.jacobian(pose).T @ kane.forces[0]
    unloaded = robot.jacobian(pose).T @ KaneModel(robot).inverse_dynamics(
        pose, np.zeros(5), np.zeros(5)).forces[0]
    got = _generalized(robot, res, k)
    assert np.abs(want - unloaded).max() > 10.0  # the wrench weighs
    assert np.abs(got - want).max() < 1e-3 * np.abs(want - unloaded).max()


def test_tool_mass_is_its_weight_at_rest(robot):
    """A 5 kg tool at O_B at rest is the wrench (0, 0, -5 g) at O_B, on either plant."""
    g = robot.params.inertia.gravity
    base = dict(controller="force-pi", trajectory="hold", duration=1.0)
    tool = simulate(robot, SimulationSettings(tool_mass=5.0, **base))
    weight = simulate(robot, SimulationSettings(wrench=(0, 0, -5.0 * g, 0, 0, 0), **base))
    mj = simulate(robot, SimulationSettings(tool_mass=5.0, plant="mujoco", **base))
    for other in (weight, mj):
        assert np.abs(_generalized(robot, tool, -1) - _generalized(robot, other, -1)).max() < 1e-3


def test_tool_mass_adds_inertia_on_the_move(robot):
    """On the moving path the tool's inertia weighs: tool != its weight alone, on both plants."""
    g = robot.params.inertia.gravity
    base = dict(controller="force-pi", duration=1.0, dt=5e-4)
    tool = simulate(robot, SimulationSettings(tool_mass=5.0, **base))
    weight = simulate(robot, SimulationSettings(wrench=(0, 0, -5.0 * g, 0, 0, 0), **base))
    mj = simulate(robot, SimulationSettings(tool_mass=5.0, plant="mujoco", **base))
    inertial = np.abs(tool.forces_actual - weight.forces_actual).max()
    assert inertial > 0.01
    settled = tool.t >= 0.1
    assert np.abs(tool.forces_actual - mj.forces_actual)[settled].max() < 0.1 * inertial


def test_wrench_file_profile_is_interpolated_and_added(robot, tmp_path):
    """A CSV step in fz is interpolated linearly and adds to the constant wrench."""
    f = tmp_path / "load.csv"
    f.write_text("t,fx,fy,fz,mx,my,mz\n0,0,0,0,0,0,0\n0.5,0,0,0,0,0,0\n0.6,0,0,-40,0,0,0\n")
    prof = read_wrench(f)
    assert prof.evaluate(np.array([0.0, 0.55, 2.0]))[:, 2] == pytest.approx([0.0, -20.0, -40.0])
    base = dict(controller="force-pi", trajectory="hold", duration=1.0)
    by_file = simulate(robot, SimulationSettings(wrench_file=str(f), **base))
    constant = simulate(robot, SimulationSettings(wrench=(0, 0, -40.0, 0, 0, 0), **base))
    early = by_file.t <= 0.5
    for engine in ("core", "python"):  # the file's zeros change nothing, in either engine
        loaded = simulate(robot, SimulationSettings(wrench_file=str(f), **base), engine=engine)
        free = simulate(robot, SimulationSettings(**base), engine=engine)
        assert np.array_equal(loaded.forces_actual[early], free.forces_actual[early]), engine
    # 0.4 s after the step the transient has decayed to 1e-4 of the 40 N load.
    diff = _generalized(robot, by_file, -1) - _generalized(robot, constant, -1)
    assert np.abs(diff).max() < 1e-4 * 40.0


@pytest.mark.parametrize(("text", "match"), [
    ("t,fx,fy,fz,mx,my\n0,0,0,0,0,0\n", "missing"),
    ("t,fx,fy,fz,mx,my,mz\n0,0,0,0,0,0,0\n1,0,0,x,0,0,0\n", "row 3, column 'fz'"),
    ("t,fx,fy,fz,mx,my,mz\n0,0,0,0,0,0,0\n0,0,0,0,0,0,0\n", "must increase"),
    ("t,fx,fy,fz,mx,my,mz\n0.1,0,0,0,0,0,0\n", "start at 0"),
    ("t,fx,fy,fz,mx,my,mz\n0,0,0,nan,0,0,0\n", "column 'fz', sample 1"),
])
def test_bad_wrench_files_are_named(tmp_path, text, match):
    """A wrench file with a wrong column, a bad value or bad times names it."""
    f = tmp_path / "w.csv"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        read_wrench(f)


def test_bad_wrench_settings_are_named():
    """A wrench of the wrong length or a negative tool mass is a SettingError naming it."""
    with pytest.raises(SettingError, match="wrench"):
        SimulationSettings(wrench=(1.0, 2.0))
    with pytest.raises(SettingError, match="tool_mass"):
        SimulationSettings(tool_mass=-1.0)


def test_tool_mass_leaves_the_model_robot_alone(robot):
    """The tool is the plant's: the scenario's theory forces do not change with it."""
    from pusupu.simulation import build_scenario

    a = build_scenario(robot, SimulationSettings(duration=0.1))
    b = build_scenario(robot, dataclasses.replace(SimulationSettings(duration=0.1),
                                                  tool_mass=5.0))
    assert np.array_equal(a.forces_theory, b.forces_theory)
    assert b.plant.tool_mass == 5.0
