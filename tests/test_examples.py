"""Each script of examples/ runs as a user would run it (``--quick``) and prints true numbers."""

from __future__ import annotations

import dataclasses
import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pusupu

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SHIPPED_TOML = Path(pusupu.__file__).parent / "data" / "robot.toml"
#: Half a unit of the last printed decimal: 2 decimals (u*, masses, times), 3 (F6).
ROUND_2 = 0.5e-2 + 1e-9
ROUND_3 = 0.5e-3 + 1e-9
#: Kane vs Pinocchio on the reference trajectory [N] (measured 4e-13 N, tests/test_kane*.py).
KANE_PIN_TOL_N = 1e-9
#: The extra platform mass of examples/my_robot.toml [kg].
TOOL_KG = 10.0
#: What an example may take with --quick on a busy 2-core machine [s] (a hang, not a timing).
RUN_TIMEOUT_S = 300


def run_example(name: str) -> str:
    """The stdout of ``python examples/<name> --quick``, run from elsewhere."""
    done = subprocess.run([sys.executable, str(EXAMPLES / name), "--quick"], cwd=EXAMPLES.parent
                          / "tests", capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    return done.stdout


def numbers(line: str) -> np.ndarray:
    """Every number of a printed line, in order."""
    return np.array([float(x) for x in re.findall(r"[-+]?\d+\.?\d*(?:e[-+]?\d+)?", line)])


def line_of(out: str, start: str) -> str:
    """The printed line that starts with ``start``."""
    (line,) = [ln for ln in out.splitlines() if ln.startswith(start)]
    return line[len(start):]


def test_every_example_is_tested():
    """Each script of examples/ has a test here (a new example cannot go untested)."""
    tested = {"quick_start.py", "own_parameters.py", "own_trajectory.py", "custom_feedback.py",
              "mujoco_side_by_side.py"}
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_examples_use_only_the_public_api():
    """The scripts import pusupu itself, no private module (MuJoCo is a plant setting)."""
    for path in EXAMPLES.glob("*.py"):
        imports = re.findall(r"^\s*(?:from|import) (pusupu[\w.]*)", path.read_text(), re.M)
        assert set(imports) <= {"pusupu"}, (path.name, imports)


def test_quick_start_prints_the_kane_forces():
    """quick_start.py: u* at t = 0 is Kane's, Pinocchio agrees, the run's E are finite."""
    out = run_example("quick_start.py")
    robot = pusupu.load_robot()
    traj = pusupu.reference_trajectory(robot)
    u0 = pusupu.KaneModel(robot).inverse_dynamics(traj.pose[:1], traj.vel[:1], traj.acc[:1])
    np.testing.assert_allclose(numbers(line_of(out, "u* at t = 0 [N]:")), u0.forces[0],
                               rtol=0, atol=ROUND_2)
    assert numbers(line_of(out, "Kane vs Pinocchio:"))[0] < KANE_PIN_TOL_N
    e = numbers(line_of(out, "E per branch [N]:"))
    assert e.shape == (6,) and np.all(e > 0)


def test_own_parameters_loads_the_heavier_copy():
    """own_parameters.py: my_robot.toml is the shipped file but 10 kg, and the script says so."""
    shipped = pusupu.load_params()
    mine = pusupu.load_params(EXAMPLES / "my_robot.toml")
    heavier = dataclasses.replace(shipped.inertia,
                                  platform_mass=shipped.inertia.platform_mass + TOOL_KG)
    assert mine.inertia == heavier
    assert [getattr(mine, f) for f in ("geometry", "motor", "controller")] == [
        getattr(shipped, f) for f in ("geometry", "motor", "controller")]
    out = run_example("own_parameters.py")
    masses = numbers(line_of(out, "moving mass:"))
    expected = [pusupu.load_robot().total_mass, pusupu.load_robot(EXAMPLES / "my_robot.toml")
                .total_mass]
    np.testing.assert_allclose(masses, expected, rtol=0, atol=ROUND_2)
    assert masses[1] - masses[0] == pytest.approx(TOOL_KG, abs=2 * ROUND_2)
    held = [numbers(line_of(out, f"u* holding home, {n} [N]:")) for n in ("shipped", "mine")]
    assert np.all(held[1] > held[0])  # every slider carries part of the tool
    for start in ("E per branch, models know the tool [N]:", "E per branch, models do not [N]:"):
        e = numbers(line_of(out, start))
        assert e.shape == (6,) and np.all(np.isfinite(e))


def test_own_trajectory_follows_the_file():
    """own_trajectory.py: the file's points, top and duration, and a run along it."""
    robot = pusupu.load_robot()
    traj = pusupu.load_trajectory(EXAMPLES / "my_trajectory.toml", robot)
    out = run_example("own_trajectory.py")
    n, duration = numbers(line_of(out, f"'{traj.name}': {traj.kind},"))
    assert n == len(traj.t) and duration == pytest.approx(traj.t[-1], abs=ROUND_2)
    top = numbers(line_of(out, "highest platform z [m]:"))[0]
    assert top == pytest.approx(traj.poses[:, 2].max(), abs=1e-4)
    simulated, *e = numbers(line_of(out, "simulated"))
    assert simulated == pytest.approx(0.5, abs=ROUND_2) and len(e) == 6 and min(e) > 0


def test_custom_feedback_prints_its_model():
    """custom_feedback.py: its F6 at home is Kane's static force; both runs complete."""
    robot = pusupu.load_robot()
    rest = np.zeros((1, 5))
    f6 = pusupu.KaneModel(robot).inverse_dynamics(robot.home_pose[None], rest, rest).forces[0, 5]
    out = run_example("custom_feedback.py")
    assert numbers(line_of(out, "static model at home: F6 ="))[0] == pytest.approx(
        f6, abs=ROUND_3)
    for name in ("T-S (default)", "static Kane"):
        e6, peak = numbers(line_of(out, f"{name}: E6 ="))
        assert e6 > 0 and np.isfinite(peak)


@pytest.mark.skipif(importlib.util.find_spec("mujoco") is None, reason="needs the mujoco extra")
def test_mujoco_side_by_side_agrees_with_the_project_plant():
    """mujoco_side_by_side.py: its Pinocchio run is ours; MuJoCo's sliders stay within bound."""
    from pusupu.studies.cross_engine import CheckTolerances

    out = run_example("mujoco_side_by_side.py")
    settings = pusupu.SimulationSettings(controller="force-pi", duration=0.3)
    ours = pusupu.run_metrics(pusupu.simulate(pusupu.load_robot(), settings))
    np.testing.assert_allclose(numbers(line_of(out, "E per branch, Pinocchio plant [N]:")),
                               ours.E, rtol=0, atol=0.5e-4 + 1e-9)
    assert numbers(line_of(out, "largest slider difference:"))[0] < CheckTolerances().slider
