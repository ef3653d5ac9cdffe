"""Degenerate inputs are named errors, and no NaN or Infinity reaches a JSON output."""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

import pusupu.simulation.scenario as scenario
import pusupu.validation as validation
from pusupu.bench.run import run_all
from pusupu.cli import main
from pusupu.description.trajectory import desired_trajectory
from pusupu.errors import DivergenceError, InputError, SettingError
from pusupu.io import dumps, loads
from pusupu.simulation import SimulationSettings, build_scenario, compare, run_metrics, simulate
from pusupu.studies.smith import ModelCheck, SmithStudy, robustness


@pytest.fixture(scope="module")
def short_run(robot):
    """A 0.1 s force-PI run."""
    return simulate(robot, SimulationSettings(controller="force-pi", duration=0.1))


@pytest.mark.parametrize(("kw", "word"), [
    ({"duration": 1e-4}, "shorter than one recording period"),
    ({"duration": 4e-3}, "shorter than one recording period"),
    ({"dt": 1e-2, "record_dt": 1e-2, "duration": 4e-3}, "shorter than one recording period"),
])
def test_a_run_shorter_than_one_record_is_an_error(kw, word):
    """A duration below one step or one recording period is refused (it reported E = 0)."""
    with pytest.raises(SettingError, match=word) as info:
        SimulationSettings(**kw)
    assert info.value.field == "duration"


def test_step_count_is_checked_against_memory_before_allocating(robot, monkeypatch):
    """A run too long for the memory is refused, naming its step count, before any array."""
    with pytest.raises(SettingError, match=r"duration: 7000000001 control steps .*GB"):
        build_scenario(robot, SimulationSettings(dt=1e-9, record_dt=1e-9, duration=7.0))
    monkeypatch.setattr(validation, "available_memory", lambda: 10**6)  # 1 MB left
    with pytest.raises(SettingError, match="more than the 0.001 GB available"):
        scenario.step_count(1.0, SimulationSettings())
    with pytest.raises(SettingError, match="n_samples: 1000 trajectory samples"):
        desired_trajectory(robot, "reference", 1000)
    monkeypatch.setattr(validation, "available_memory", lambda: None)  # unknown: not checked
    assert scenario.step_count(1.0, SimulationSettings()) == 1000


def test_metrics_of_an_empty_or_nan_result_are_errors(short_run):
    """run_metrics refuses a result without samples or with NaN signals, naming them."""
    empty = dataclasses.replace(short_run, **{f: getattr(short_run, f)[:0] for f in (
        "t", "pose_desired", "pose_actual", "slider_ref", "sliders", "forces_actual",
        "forces_theory", "internal_direction", "command6", "currents", "closure_residual")})
    with pytest.raises(InputError, match="no recorded samples"):
        run_metrics(empty)
    forces = short_run.forces_actual.copy()
    forces[3, 2] = np.nan
    with pytest.raises(InputError, match=r"forces_actual: non-finite value nan at sample 3"):
        run_metrics(dataclasses.replace(short_run, forces_actual=forces))


def test_undefined_improvement_is_null_in_json(short_run):
    """Q_P with E_P = 0 (a perfect force-PI run) is undefined: NaN in memory, null in JSON."""
    perfect = dataclasses.replace(short_run, forces_actual=short_run.forces_theory.copy())
    table = compare(short_run, perfect)
    assert np.isnan(table.Q_P).all() and np.isnan(table.signed_improvement).all()
    data = loads(dumps(table.to_dict()))
    assert data["Q_P"] == [None] * 6 and data["E_P"] == [0.0] * 6


def test_unstable_robustness_points_are_null_not_nan(robot):
    """An unstable Smith robustness point writes E = null (documented), and parses strictly."""
    base = SimulationSettings(duration=0.1, max_force_n=100.0)  # below the ~185 N forces
    points = robustness(robot, "force-pi", 0.1, (1.0,), (1.0,), base=base)
    assert not points[0].stable and np.isnan(points[0].E).all()
    check = ModelCheck(t=np.zeros(2), simulated=np.zeros(2), model=np.zeros(2), amplitude=20.0,
                       rms_error=0.01, max_error=0.02, final_ratio=1.0)
    data = loads(dumps(SmithStudy(delay=0.1, scenarios={}, robustness=points,
                                  model_check=check).to_dict()))
    assert data["robustness"][0]["E"] is None
    assert data["robustness"][0]["peak_internal_force_N"] is None


def test_unknown_benchmark_is_an_error(capsys):
    """`bench --only` with an unknown name exits 2 naming it (it ran nothing and exited 0)."""
    assert main(["bench", "--only", "dynamic"]) == 2
    assert "'dynamic'" in capsys.readouterr().err
    with pytest.raises(InputError, match=r"unknown benchmark module\(s\) \['x'\]"):
        run_all(only=("x",))
    with pytest.raises(InputError):
        run_all(only=())


def test_bench_without_the_sweep_extra_reports_it_unavailable(capsys, monkeypatch):
    """`bench --only sweep` without dask.distributed reports sweep_available = 0, exit 0.

    A plain install has no sweep extra; the benchmark raised ModuleNotFoundError mid-timing.
    """
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    assert main(["bench", "--quick", "--only", "sweep", "--json"]) == 0
    assert loads(capsys.readouterr().out) == {"sweep_available": 0.0, "quick": True}


#: Every command with --json (short variants; reproduce and sweep are in their own files).
JSON_COMMANDS = [
    ["info"], ["check", "--samples", "20"],
    ["simulate", "--duration", "0.1", "--no-progress"],
    ["simulate", "--controller", "feedforward", "--trajectory", "hold", "--duration", "0.1",
     "--no-progress"],
    ["compare", "--duration", "0.1", "--no-progress"],
    ["smith", "--duration", "0.1", "--no-progress"],
    ["identify", "--partitions", "2"],
    ["bench", "--quick", "--only", "dynamics"],
]


@pytest.mark.parametrize("argv", JSON_COMMANDS, ids=lambda a: " ".join(a[:3]))
def test_every_json_output_is_strict_json(capsys, argv):
    """Each --json output parses with a parser that rejects NaN and Infinity."""
    assert main([*argv, "--json"]) == 0
    data = loads(capsys.readouterr().out)
    assert isinstance(data, dict) and data


def test_a_diverged_simulate_publishes_its_partial_result(capsys, tmp_path, monkeypatch,
                                                         short_run):
    """A diverging `simulate --out`: exit 2, its partial result and a strict results.json."""
    import pusupu.simulation as simulation

    def diverge(*args, **kwargs):
        raise DivergenceError("slider force of branch 6 reached 1e5 N", time=0.05,
                              quantity="force[6]", partial=short_run)

    monkeypatch.setattr(simulation, "simulate", diverge)
    out = tmp_path / "partial"
    assert main(["simulate", "--controller", "force-pi", "--duration", "0.1", "--no-progress",
                 "--out", str(out)]) == 2
    assert "partial result saved" in capsys.readouterr().err
    saved = loads((out / "results.json").read_text())
    assert "branch 6" in saved["error"] and saved["manifest"]["completed"]
    assert set(saved["manifest"]["files"]) == {"force-pi_partial.npz"}


@pytest.mark.parametrize("raw", [b"\xff\xfe\x00[g", b"\x00\x01\x02binary", b"x = \xe9t\xe9\n"])
def test_binary_or_non_utf8_input_files_are_named(capsys, tmp_path, raw):
    """A binary or non-UTF-8 parameter or SPEC file: exit 2 and one line naming the file."""
    path = tmp_path / "in.toml"
    path.write_bytes(raw)
    for argv in (["info", "--params", str(path)], ["sweep", str(path)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert str(path) in err and ("UTF-8" in err or "NUL" in err) and "Traceback" not in err


def test_closed_stdout_is_exit_141_without_a_traceback():
    """`pusupu info --json | head -0`: stdout closed early is exit 141, no traceback."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "pusupu.cli", "info", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader went away before anything was written
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141 and "Traceback" not in err, err
