"""The plant is a parameter of the one closed loop: Pinocchio, MuJoCo or any protocol object.

The MuJoCo plant runs the same loop (sensor model, Fig. 4 readings, friction, Smith, preview),
so its runs agree with the Pinocchio plant's to the cross-engine tolerances of
``pusupu check --engine mujoco`` (:class:`~pusupu.studies.cross_engine.CheckTolerances`) even
with the options the old MuJoCo loop copy lacked.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from pusupu.errors import InputError
from pusupu.simulation import SimulationSettings, build_scenario, simulate
from pusupu.simulation.engines import python, resolve_engine
from pusupu.simulation.engines.python import ClosedLoop
from pusupu.simulation.plants import MujocoLoopPlant, PinocchioPlant, Plant, make_plant
from pusupu.studies.cross_engine import CheckTolerances, loop_differences

TOL = CheckTolerances()

#: Sensor bias and low-pass, viscous and Coulomb slider friction, and the Fig. 4 reading (b):
#: the options the MuJoCo loop copy did not have.
REALISTIC = dict(controller="fuzzy-pi", reading="model-reference", sensor_bias=3.0,
                 sensor_bandwidth=50.0, friction_viscous=300.0, friction_coulomb=10.0,
                 friction_speed=0.05)


def _pair(robot, s: SimulationSettings):
    """The same settings on the Pinocchio plant and on the MuJoCo plant."""
    return simulate(robot, s), simulate(robot, dataclasses.replace(s, plant="mujoco"))


def test_both_plants_are_of_the_protocol(robot):
    """The Pinocchio and the MuJoCo plant satisfy the Plant protocol; make_plant picks by kind."""
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", duration=0.01))
    pin_plant, mj_plant = make_plant(sc), make_plant(sc, "mujoco")
    assert isinstance(pin_plant, PinocchioPlant) and isinstance(mj_plant, MujocoLoopPlant)
    assert isinstance(pin_plant, Plant) and isinstance(mj_plant, Plant)
    # Both start at the scenario's first pose, at rest, with the same sliders.
    assert np.allclose(pin_plant.sliders(), mj_plant.sliders(), atol=1e-12)
    assert np.allclose(pin_plant.pose(), mj_plant.pose(), atol=1e-12)
    assert np.abs(mj_plant.slider_velocities()).max() == 0.0
    with pytest.raises(InputError, match="plant: expected one of"):
        make_plant(sc, "adams")


def test_mujoco_agrees_with_realistic_options(robot):
    """Sensor bias + friction + reading (b) on MuJoCo agree with Pinocchio to the check's bounds.

    At dt = 0.5 ms (MuJoCo's closure time constant is then 1 ms, refsafe's floor of 2 dt).
    """
    ours, theirs = _pair(robot, SimulationSettings(duration=1.0, dt=5e-4, **REALISTIC))
    assert ours.completed and theirs.completed
    d = loop_differences(theirs, ours)
    assert d["slider"] < TOL.slider and d["position"] < TOL.position
    assert d["angle"] < TOL.angle and d["internal"] < TOL.internal
    assert d["internal_settled"] < TOL.internal_settled
    # The options act: the run differs from the same run without them by far more.
    plain = simulate(robot, SimulationSettings(duration=1.0, dt=5e-4, controller="fuzzy-pi"))
    assert loop_differences(plain, ours)["internal_settled"] > 100 * d["internal_settled"]


def test_mujoco_slider6_difference_is_its_closure_compliance(robot):
    """At 1 ms slider 6 (the one not position-servoed) differs by MuJoCo's soft closures' share.

    Halving dt halves MuJoCo's closure time constant (refsafe), so its loop gap and the
    slider-6 difference both shrink by about the same factor; sliders 1-5 stay far below it.
    """
    diffs, gaps = [], []
    for dt in (1e-3, 5e-4):
        ours, theirs = _pair(robot, SimulationSettings(duration=1.0, dt=dt, **REALISTIC))
        per_slider = np.abs(ours.sliders - theirs.sliders).max(axis=0)
        assert per_slider[:5].max() < 0.1 * per_slider[5]
        diffs.append(per_slider[5])
        gaps.append(float(theirs.closure_residual.max()))
    assert diffs[1] < 0.5 * diffs[0] and gaps[1] < 0.5 * gaps[0]
    assert diffs[0] / diffs[1] == pytest.approx(gaps[0] / gaps[1], rel=0.3)
    assert diffs[0] < gaps[0]


def test_any_object_of_the_protocol_is_a_plant(robot):
    """A user's plant (here one that wraps Pinocchio's and counts its steps) runs the one loop."""
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", duration=0.1))

    class Counting:
        name = "counting"

        def __init__(self, inner):
            self.inner, self.steps = inner, 0

        def __getattr__(self, attr):
            return getattr(self.inner, attr)

        def step(self, f0, damping=None, wrench=None):
            self.steps += 1
            self.inner.step(f0, damping, wrench)

    plant = Counting(make_plant(sc))
    out = python.run(sc, plant=plant)
    ref = python.run(sc)
    assert plant.steps == sc.n_steps
    for name in ("pose", "sliders", "forces", "currents", "closure"):
        assert np.array_equal(getattr(out, name), getattr(ref, name)), name


def test_closed_loop_leaves_the_scenario_as_built(robot):
    """A run with friction restores the scenario's armature: a second run gives the same."""
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", duration=0.1,
                                                  friction_coulomb=30.0))
    before = np.array(sc.plant.model.model.armature)
    first, second = python.run(sc), python.run(sc)
    assert np.array_equal(np.array(sc.plant.model.model.armature), before)
    assert np.array_equal(first.forces, second.forces)


def test_loop_stepped_by_hand_equals_run(robot):
    """ClosedLoop.step n times gives run()'s output."""
    sc = build_scenario(robot, SimulationSettings(controller="fuzzy-pi", duration=0.05))
    loop = ClosedLoop(sc)
    while loop.k < sc.n_steps:
        loop.step()
    a, b = loop.output(), python.run(sc)
    assert np.array_equal(a.forces, b.forces) and np.array_equal(a.pose, b.pose)


def test_engine_resolution_and_refusals(robot):
    """No engine: core for Pinocchio, python for MuJoCo; core with MuJoCo is a named error."""
    s = SimulationSettings(controller="force-pi", duration=0.01, plant="mujoco")
    assert resolve_engine(None, SimulationSettings()) == "core"
    assert resolve_engine(None, s) == "python"
    # The compiled engine runs every option of issue 27 on the Pinocchio plant, not on MuJoCo.
    for extra in (dict(controller="position"), dict(controller="internal-force"),
                  dict(saturation=True), dict(compliance=True), dict(wrench=(0, 0, -1.0, 0, 0, 0)),
                  dict(tool_mass=1.0)):
        assert resolve_engine(None, SimulationSettings(**extra)) == "core", extra
        assert resolve_engine(None, SimulationSettings(plant="mujoco", **extra)) == "python"
    assert resolve_engine("python", SimulationSettings()) == "python"
    with pytest.raises(InputError, match="engine 'core' does not run the 'mujoco' plant"):
        simulate(robot, s, engine="core")
    with pytest.raises(InputError, match="plant_settings"):
        simulate(robot, dataclasses.replace(s, plant="pinocchio"), engine="core",
                 plant_settings=object())
    from pusupu.simulation.engines import core

    with pytest.raises(InputError, match="Python engine"):
        core.run(build_scenario(robot, s))


def test_cli_runs_the_mujoco_plant(capsys):
    """`pusupu simulate --plant mujoco --json` runs; `--engine core` with it exits 2, named."""
    from pusupu.cli import main

    args = ["simulate", "--controller", "force-pi", "--duration", "0.05", "--no-progress"]
    assert main([*args, "--plant", "mujoco", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["settings"]["plant"] == "mujoco" and len(out["E"]) == 6
    assert main([*args, "--plant", "mujoco", "--engine", "core"]) == 2
    assert "engine 'core' does not run the 'mujoco' plant" in capsys.readouterr().err


def test_mujoco_runs_the_errored_plant_to_the_check_tolerances(robot):
    """A 0.3 mm assembly-error draw: MuJoCo and Pinocchio run the same errored mechanism."""
    s = SimulationSettings(controller="force-pi", duration=1.0, assembly_error=(0.3e-3, 1))
    ours, theirs = _pair(robot, s)
    d = loop_differences(theirs, ours)
    assert d["slider"] < TOL.slider and d["position"] < TOL.position
    assert d["angle"] < TOL.angle and d["internal"] < TOL.internal
    assert d["internal_settled"] < TOL.internal_settled
    nominal = simulate(robot, dataclasses.replace(s, assembly_error=None))
    assert np.abs(ours.sliders - nominal.sliders).max() > 1e3 * d["slider"]  # errors weigh
