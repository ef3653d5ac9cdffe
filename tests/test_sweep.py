"""Robustness sweeps on dask.distributed: SPEC checks, cluster vs serial, worker loss, resume."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from pusupu.cli import main
from pusupu.description.params import load_params
from pusupu.errors import InputError
from pusupu.identification import DEFAULT_PARTITIONS
from pusupu.io import loads
from pusupu.sweep import (
    PointStore,
    SpecError,
    expand_points,
    load_spec,
    local_cluster,
    parse_spec,
    plot_sweep,
    read_table,
    run_point,
    run_sweep,
)
from pusupu.sweep.spec import TIMING_METRICS

distributed = pytest.importorskip("distributed")
pytest.importorskip("pandas")

#: In-process numpy may use multi-threaded OpenBLAS; Dask workers run it single-threaded
#: (OMP/OPENBLAS_NUM_THREADS=1), which changes the T-S least-squares fit in the last digits.
SERIAL_RTOL = 1e-9
#: Bound on any one cluster run in these tests [s]: a hang fails instead of blocking CI.
SWEEP_TIMEOUT_S = 90.0
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: 2 controllers x 2 delays x 2 force bounds = 8 short runs; the 100 N bound is below the
#: ~185 N branch forces, so half of the points diverge at the first step.
SMALL_SPEC = """
[sweep]
name = "small"
controller = ["fuzzy-pi", "force-pi"]
metrics = ["E", "peak_internal_force", "max_position_error"]

[fixed]
duration = 0.3
smith = true

[parameters.delay]
values = [0.1, 0.2]

[parameters.max_force_n]
values = [2.0e4, 100.0]

[plot]
metric = "E6"
x = "delay"
y = "max_force_n"
"""


def write_spec(path, text: str):
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def client():
    """A 2-process LocalCluster shared by the cluster tests (nannies restart dead workers)."""
    import logging

    from distributed import Client

    cluster = local_cluster(2, silence_logs=logging.CRITICAL)
    c = Client(cluster)
    try:
        yield c
    finally:
        c.close()
        cluster.close()


def test_cluster_table_equals_serial_runs(tmp_path):
    """A 2-worker LocalCluster sweep gives a complete table equal to running the points serially."""
    spec_path = write_spec(tmp_path / "small.toml", SMALL_SPEC)
    res = run_sweep(spec_path, workers=2, progress=False, timeout=SWEEP_TIMEOUT_S)
    frame = read_table(res.table_path)
    points = expand_points(load_spec(spec_path))
    assert res.n_points == len(frame) == len(points) == 8
    assert res.submitted == 8 and res.reused == 0 and res.failed == 0
    assert list(frame["point"]) == list(range(8))
    assert frame["worker"].str.startswith("tcp://").all()
    metrics = list(res.spec.metrics)
    assert metrics[:6] == [f"E{i}" for i in range(1, 7)]
    for p, (_, row) in zip(points, frame.iterrows(), strict=True):
        serial = run_point(p)
        assert row["key"] == p.key
        assert row["delay"] == dict(p.values)["delay"]
        assert bool(row["stable"]) == serial.stable == (dict(p.values)["max_force_n"] > 1e3)
        if serial.stable:
            np.testing.assert_allclose([row[m] for m in metrics],
                                       [serial.metrics[m] for m in metrics], rtol=SERIAL_RTOL)
        else:  # recorded with its error; the sweep went on
            assert row["error_type"] == serial.error_type == "DivergenceError"
            assert row["error"] == serial.error and "force" in row["diverged_quantity"]
            assert all(math.isnan(row[m]) for m in metrics)
    assert res.unstable == 4
    assert [p.name for p in res.plot_paths] == ["E6_vs_delay_max_force_n.png"]
    assert res.plot_paths[0].read_bytes()[:8] == PNG_SIGNATURE


def test_point_result_does_not_depend_on_the_worker(client, tmp_path):
    """The same point run on each of two worker processes gives bit-identical metrics."""
    spec = parse_spec({"sweep": {"controller": "fuzzy-pi"},
                       "fixed": {"duration": 0.2, "delay": 0.1, "smith": True},
                       "parameters": {"smith_gain_ratio": {"values": [0.9]}}})
    (point,) = expand_points(spec)
    workers = sorted(client.scheduler_info()["workers"])
    assert len(workers) == 2
    futs = [client.submit(run_point, point, workers=[w], allow_other_workers=False, pure=False)
            for w in workers]
    a, b = client.gather(futs)
    assert a.worker != b.worker and a.pid != b.pid
    assert a.stable
    assert {k: v for k, v in a.metrics.items() if k not in TIMING_METRICS} == {
        k: v for k, v in b.metrics.items() if k not in TIMING_METRICS}


def test_sweep_completes_when_a_worker_is_killed(client, tmp_path):
    """SIGKILL of a worker process mid-sweep: Dask reschedules and every point completes."""
    spec_path = write_spec(tmp_path / "kill.toml", """
        [sweep]
        controller = "force-pi"
        [fixed]
        duration = 2.0
        [parameters.force_ki]
        start = 0.8
        stop = 1.5
        num = 8
    """)
    killed: list[tuple[str, int, tuple]] = []
    store = PointStore(tmp_path / "kill-sweep" / "points")

    def kill_one(result):
        assert store.path(result.key).exists()  # stored before anything else happens
        if killed:
            return
        busy = {w: ks for w, ks in client.processing().items() if ks and w != result.worker}
        if busy:  # a worker with a point in flight
            victim = sorted(busy)[0]
            pid = client.run(os.getpid, workers=[victim])[victim]
            os.kill(pid, signal.SIGKILL)
            killed.append((victim, pid, tuple(busy[victim])))

    res = run_sweep(spec_path, client=client, progress=False, timeout=SWEEP_TIMEOUT_S,
                    on_result=kill_one)
    assert killed and killed[0][2], "no worker was killed with a point in flight"
    assert res.failed == 0 and res.n_points == 8 and res.submitted == 8
    assert res.frame["stable"].all() and len(store.keys()) == 8
    in_flight = {k.removeprefix("pusupu-point-") for k in killed[0][2]}
    assert in_flight <= set(res.frame["key"])  # rescheduled and finished elsewhere
    client.wait_for_workers(2, timeout=60)  # the nanny restarted it
    assert killed[0][1] not in client.run(os.getpid).values()


def test_resume_computes_only_missing_points(client, tmp_path, capsys):
    """A rerun submits nothing; a SPEC with one more grid value computes only the new points."""
    spec = """
        [sweep]
        controller = ["force-pi", "feedforward"]
        [fixed]
        duration = 0.2
        [parameters.delay]
        values = [0.0, 0.1{extra}]
    """
    path = write_spec(tmp_path / "resume.toml", spec.format(extra=""))
    out = tmp_path / "out"
    first = run_sweep(path, client=client, out=out, progress=False, timeout=SWEEP_TIMEOUT_S)
    assert (first.submitted, first.reused) == (4, 0)
    # Second run through the command-line entry: nothing to compute, so no cluster either.
    assert main(["sweep", str(path), "--out", str(out), "--quiet", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["submitted"] == 0 and summary["reused"] == 4 and summary["points"] == 4
    again = read_table(out / "sweep.parquet")
    cols = ["key", "E6", "peak_internal_force"]
    assert again[cols].equals(first.frame[cols])
    write_spec(path, spec.format(extra=", 0.2"))
    third = run_sweep(path, client=client, out=out, progress=False, timeout=SWEEP_TIMEOUT_S)
    assert (third.submitted, third.reused, third.n_points) == (2, 4, 6)
    assert sorted(third.frame["delay"].unique()) == [0.0, 0.1, 0.2]
    assert len(PointStore(out / "points").keys()) == 6


@pytest.mark.parametrize(("body", "message"), [
    ("[parameters.mass]\nvalues = [1.0]", r"\[parameters\.mass\]: unknown parameter"),
    ("[parameters.delay]\nvalues = []", r"\[parameters\.delay\]: empty grid"),
    ("[parameters.delay]\nstart = 0.2\nstop = 0.1\nnum = 3",
     r"\[parameters\.delay\]: bad range: start = 0.2 > stop = 0.1"),
    ("[parameters.delay]\nstart = 0.1\nstop = 0.2\nnum = 0", r"\[parameters\.delay\]: bad range"),
    ("[parameters.delay]\nvalues = [-0.1]", r"\[parameters\.delay\]: value -0\.1"),
    ("[parameters.link_mass_scale]\ndistribution = \"uniform\"\nlow = 1.1\nhigh = 0.9",
     r"\[parameters\.link_mass_scale\]: bad range"),
    ("[parameters.delay]\ndistribution = \"cauchy\"\nlow = 0.0\nhigh = 0.2",
     r"\[parameters\.delay\]: distribution"),
    ("[sweep]\nmetrics = [\"E\", \"overshoot\"]", r"\[sweep\] metrics: unknown metric 'overshoot'"),
    ("[sweep]\ncontroller = [\"fuzzy-pi\", \"lqr\"]", r"\[sweep\] controller: value 'lqr'"),
    ("[sweep]\nsamples = 4", r"\[sweep\] samples: no parameter is drawn at random"),
    ("[fixed]\nsmith = \"yes\"", r"\[fixed\] smith: expected true or false"),
    ("[fixed]\nsmith = true\n[parameters.delay]\nvalues = [0.0, 0.2]",
     r"point \{delay=0\.0\}: smith: true needs a delay > 0"),
    ("[parameters.delay]\nvalues = [0.1]\n[plot]\nmetric = \"E6\"\nx = \"dt\"",
     r"\[plot\] x: 'dt' is not a varied parameter"),
    ("[colours]\nx = 1", r"\[colours\]: unknown table"),
    ("[sweep]\nevaluate = \"stiffness\"", r"\[sweep\] evaluate: expected one of"),
    ("[sweep]\nevaluate = \"workspace\"\ncontroller = \"fuzzy-pi\"",
     r"\[sweep\] controller: a workspace sweep runs no controller"),
    ("[sweep]\nevaluate = \"workspace\"\n[parameters.delay]\nvalues = [0.1]",
     r"\[parameters\.delay\]: unknown parameter"),
    ("[sweep]\nevaluate = \"workspace\"\n[parameters.rail_offset_deg]\nvalues = [10.0, 70.0]",
     r"\[parameters\.rail_offset_deg\]: value 70\.0: expected a number .*< 60"),
    ("[sweep]\nevaluate = \"workspace\"\nmetrics = [\"E6\"]",
     r"\[sweep\] metrics: unknown metric 'E6'; expected names of a workspace point"),
])
def test_bad_spec_raises_naming_the_key(tmp_path, body, message):
    """A bad SPEC raises an InputError subclass whose message names the file and the key."""
    path = write_spec(tmp_path / "SPEC.toml", body)
    with pytest.raises(SpecError, match=message) as info:
        expand_points(load_spec(path))
    assert isinstance(info.value, InputError)
    assert str(info.value).startswith(str(path))


def test_random_draws_are_seeded_bounded_and_prefix_stable():
    """Draws depend only on (seed, parameter), stay in their bounds, and more samples keep them."""
    def spec(samples: int, seed: int = 7, extra: bool = False):
        params = {"link_mass_scale": {"distribution": "uniform", "low": 0.9, "high": 1.1},
                  "platform_mass_scale": {"distribution": "normal", "mean": 1.0, "std": 0.1,
                                          "low": 0.95, "high": 1.2}}
        if extra:
            params["smith_gain_ratio"] = {"distribution": "uniform", "low": 0.5, "high": 1.5}
        return parse_spec({"sweep": {"samples": samples, "seed": seed, "controller":
                                     ["force-pi", "feedforward"]}, "parameters": params})

    def draws(s):
        return [dict(p.values) for p in expand_points(s)]

    a, b = draws(spec(5)), draws(spec(5))
    assert a == b and len(a) == 10
    assert a[:5] == [{**d, "controller": "force-pi"} for d in a[5:]]  # shared by the grid
    assert all(0.9 <= d["link_mass_scale"] <= 1.1 and 0.95 <= d["platform_mass_scale"] <= 1.2
               for d in a)
    longer = draws(spec(8))
    assert longer[:5] == a[:5]
    with_extra = draws(spec(5, extra=True))
    assert [d["link_mass_scale"] for d in with_extra] == [d["link_mass_scale"] for d in a]
    assert draws(spec(5, seed=8))[0] != a[0]


def test_key_hashes_every_setting():
    """Keys are equal for equal settings (0 == 0.0, defaults spelled out) and differ otherwise."""
    def keys(fixed: dict, values: list):
        s = parse_spec({"fixed": fixed, "parameters": {"delay": {"values": values}}})
        return [p.key for p in expand_points(s)]

    base = keys({"duration": 0.3}, [0, 0.1])
    assert base == keys({"duration": 0.3, "dt": 1e-3, "smith": False}, [0.0, 0.1])
    assert base[0] != base[1]
    assert keys({"duration": 0.3, "dt": 5e-4}, [0, 0.1])[0] != base[0]
    assert keys({"duration": 0.3, "force_kp": 0.06}, [0, 0.1])[0] != base[0]
    assert keys({"duration": 0.3, "link_mass_scale": 1.0}, [0, 0.1]) == base


def test_ts_partition_changes_only_the_fuzzy_pi_feedback():
    """ts_partition refits the fuzzy-PI's T-S model of F6; the force-PI run does not use it."""
    s = parse_spec({"sweep": {"controller": ["fuzzy-pi", "force-pi"]},
                    "fixed": {"duration": 0.2},
                    "parameters": {"ts_partition": {"values": [2, 3]}}})
    (fz2, fz3, fp2, fp3) = (run_point(p) for p in expand_points(s))
    assert fz2.stable and fz3.stable
    assert fz2.metrics["E6"] != fz3.metrics["E6"]
    assert fp2.metrics["E6"] == fp3.metrics["E6"]
    default = expand_points(parse_spec({"sweep": {"controller": "fuzzy-pi"},
                                        "fixed": {"duration": 0.2}}))[0]
    assert default.variation.ts_partitions == tuple(DEFAULT_PARTITIONS)  # in the key


def test_mass_scale_changes_the_simulated_robot():
    """link/platform_mass_scale scale m_L and m_d of the point's robot; gains replace Table 4's."""
    s = parse_spec({"fixed": {"platform_mass_scale": 1.1, "force_ki": 2.0},
                    "parameters": {"link_mass_scale": {"values": [0.5]}}})
    (p,) = expand_points(s)
    model, plant = p.robots()
    nominal = p.params.inertia
    assert plant.params.inertia.link_mass == pytest.approx(0.5 * nominal.link_mass)
    assert plant.params.inertia.platform_mass == pytest.approx(1.1 * nominal.platform_mass)
    assert plant.params.controller.force_ki == 2.0
    assert p.variation.mass_error_model in ("everywhere", "plant")
    if p.variation.mass_error_model == "everywhere":
        assert model is plant


def test_plot_png_is_written_and_not_blank(tmp_path):
    """Heat map and line plots of a sweep table are PNGs with real content (many colours)."""
    import pandas as pd
    from matplotlib.image import imread

    spec = parse_spec({"sweep": {"controller": ["fuzzy-pi", "force-pi"]},
                       "parameters": {"delay": {"values": [0.05, 0.1, 0.2]},
                                      "smith_delay_ratio": {"start": 0.8, "stop": 1.2,
                                                            "num": 3}},
                       "plot": [{"metric": "E6", "x": "delay", "y": "smith_delay_ratio"},
                                {"metric": "peak_internal_force", "x": "delay"}]})
    rows = [{"controller": dict(p.values)["controller"], **dict(p.values),
             "E6": 1.0 + p.index, "peak_internal_force": 2.0 * p.index,
             "stable": p.index != 3} for p in expand_points(spec)]
    frame = pd.DataFrame(rows)
    for plot in spec.plots:
        path = plot_sweep(frame, plot, spec, tmp_path)
        assert path.read_bytes()[:8] == PNG_SIGNATURE
        img = imread(path)[..., :3]
        colours = np.unique((img.reshape(-1, 3) * 255).astype(np.uint8), axis=0)
        assert img.std() > 0.05 and len(colours) > 50


def test_importing_the_package_does_not_import_dask():
    """``import pusupu.sweep`` loads neither dask, pandas nor matplotlib."""
    code = ("import sys, pusupu, pusupu.sweep; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & "
            "{'dask', 'distributed', 'pandas', 'matplotlib', 'pyarrow'}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"


#: Six 30 s force-PI runs (about 0.5 s each in the compiled core on an idle machine): long
#: enough that the interrupt lands with some points stored and some not, also when the
#: machine is loaded and the test sees the first point late (1 s runs took 15 ms each, and
#: under load all six were often stored before the interrupt arrived).
INTERRUPT_SPEC = """
[sweep]
controller = "force-pi"
[fixed]
duration = 30.0
[parameters.force_ki]
start = 0.8
stop = 1.3
num = 6
"""


def _session_alive(sid: int) -> list[int]:
    """Processes of session ``sid`` still alive (not zombies), from /proc."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == sid and fields[0] != "Z":
            out.append(int(entry))
    return out


def test_ctrl_c_prints_one_line_exits_130_and_resumes(client, tmp_path):
    """Ctrl-C (SIGINT to the whole process group): one line, exit 130, nothing left running."""
    import time

    spec_path = write_spec(tmp_path / "int.toml", INTERRUPT_SPEC)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "pusupu.cli", "sweep", str(spec_path),
                             "--workers", "2", "--quiet", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # its own group, as a terminal's job
    try:
        deadline = time.time() + SWEEP_TIMEOUT_S
        while time.time() < deadline and len(list((out / "points").glob("*.json"))
                                             if (out / "points").is_dir() else []) < 1:
            time.sleep(0.1)
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
        stdout, stderr = proc.communicate(timeout=SWEEP_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    stored = len(list((out / "points").glob("*.json")))
    assert f"interrupted: {stored} of 6 points stored" in lines[0]
    assert f"resume with: pusupu sweep {spec_path} --out {out} --workers 2" in lines[0]
    assert "Traceback" not in stderr and "leaked" not in stderr
    deadline = time.time() + 10
    while time.time() < deadline and _session_alive(proc.pid):
        time.sleep(0.1)
    assert not _session_alive(proc.pid), "worker processes outlived the sweep"
    resumed = run_sweep(spec_path, client=client, out=out, progress=False,
                        timeout=SWEEP_TIMEOUT_S)
    assert resumed.reused == stored and resumed.submitted == 6 - stored
    assert resumed.frame["stable"].all()


def test_scheduler_address_errors_are_named(tmp_path, monkeypatch):
    """A malformed address fails before anything runs; an unreachable one after the timeout."""
    import pusupu.sweep.runner as runner

    spec_path = write_spec(tmp_path / "s.toml", "[fixed]\nduration = 0.1\n")
    for bad in ("localhost:8786", "tcp://host", "tcp://host:0", "http://h:1"):
        with pytest.raises(runner.SchedulerError, match=r"scheduler .*such as"):
            run_sweep(spec_path, scheduler=bad, progress=False)
    monkeypatch.setattr(runner, "CONNECT_TIMEOUT_S", 0.5)
    with pytest.raises(runner.SchedulerError, match=r"'tcp://127.0.0.1:1': no scheduler "
                                                    r"answered within 0.5 s"):
        run_sweep(spec_path, scheduler="tcp://127.0.0.1:1", progress=False)
    assert not (tmp_path / "s-sweep").exists()  # nothing written


@pytest.mark.parametrize(("content", "field"), [
    (b"", "Expecting value"), (b"{\"format\": \"pusupu.sweep.point/1\"", "Expecting"),
    (b"\xff\xfe", "not UTF-8"), (b"[1, 2]", "expected a JSON object"),
    (b"NaN", "not JSON"),
])
def test_corrupt_point_file_is_a_named_error(tmp_path, content, field):
    """An unreadable point file raises CorruptPointError naming the file and what is wrong."""
    from pusupu.sweep.store import CorruptPointError

    store = PointStore(tmp_path / "points")
    store.directory.mkdir()
    store.path("k").write_bytes(content)
    with pytest.raises(CorruptPointError, match=field) as info:
        store.get("k")
    assert str(info.value).startswith(str(store.path("k")))


def test_corrupt_points_are_moved_aside_and_recomputed(client, tmp_path):
    """A sweep over a store with corrupt files warns naming them and recomputes those points."""
    from pusupu.sweep.store import CorruptPointError, CorruptPointWarning

    spec_path = write_spec(tmp_path / "c.toml", """
        [sweep]
        controller = ["force-pi", "feedforward"]
        [fixed]
        duration = 0.1
    """)
    out = tmp_path / "out"
    first = run_sweep(spec_path, client=client, out=out, progress=False,
                      timeout=SWEEP_TIMEOUT_S)
    store = PointStore(out / "points")
    k1, k2 = sorted(store.keys())
    good = json.loads(store.path(k1).read_text())
    store.path(k1).write_text(json.dumps({**good, "stable": "yes"}))
    store.path(k2).write_text(store.path(k2).read_text()[:40])  # truncated
    with pytest.raises(CorruptPointError, match="stable: expected"):
        store.get(k1)
    with pytest.warns(CorruptPointWarning, match=r"corrupt sweep point file") as record:
        again = run_sweep(spec_path, client=client, out=out, progress=False,
                          timeout=SWEEP_TIMEOUT_S)
    assert len(record) == 2 and again.submitted == 2 and again.reused == 0
    assert (store.directory / f"{k1}.json.corrupt").exists()
    cols = ["key", "E6"]
    assert again.frame[cols].equals(first.frame[cols])


def test_sweep_output_folder_is_checked_before_running(tmp_path):
    """A file as --out, a file as the point store, other files of the sweep's names: named."""
    from pusupu.errors import OutputError

    spec_path = write_spec(tmp_path / "spec.toml", "[fixed]\nduration = 0.1\n")
    blocker = write_spec(tmp_path / "blocker", "x")
    with pytest.raises(OutputError, match="is a file; a folder is expected"):
        run_sweep(spec_path, out=blocker, progress=False)
    with pytest.raises(OutputError, match="is also an input"):
        run_sweep(spec_path, out=tmp_path, progress=False)  # spec.toml would be replaced
    if os.path.isdir("/proc/sys") and not os.access("/proc/sys", os.W_OK):
        with pytest.raises(OutputError, match="not writable"):
            run_sweep(spec_path, out="/proc/sys/pusupu-sweep", progress=False)
    other = tmp_path / "other"
    other.mkdir()
    (other / "sweep.parquet").write_text("mine")
    with pytest.raises(OutputError, match=r"\['sweep.parquet'\].*--force"):
        run_sweep(spec_path, out=other, progress=False)
    (other / "points").write_text("a file")
    with pytest.raises(OutputError, match="point store"):
        run_sweep(spec_path, out=other, progress=False, force=True)
    assert (other / "sweep.parquet").read_text() == "mine"


def test_sweep_json_summary_is_strict_json(client, tmp_path, capsys):
    """`pusupu sweep --json` (unstable points included) parses as strict JSON."""
    spec_path = write_spec(tmp_path / "j.toml", """
        [sweep]
        controller = "force-pi"
        [fixed]
        duration = 0.1
        [parameters.max_force_n]
        values = [2.0e4, 100.0]
    """)
    out = tmp_path / "out"
    run_sweep(spec_path, client=client, out=out, progress=False, timeout=SWEEP_TIMEOUT_S)
    assert main(["sweep", str(spec_path), "--out", str(out), "--quiet", "--json"]) == 0
    summary = loads(capsys.readouterr().out)
    assert summary["unstable"] == 1 and summary["points"] == 2
    for path in (out / "points").glob("*.json"):
        loads(path.read_bytes())  # the point files too, NaN metrics as null


def test_local_cluster_http_server_is_on_loopback():
    """The local cluster's scheduler HTTP server (dashboard) listens on 127.0.0.1 only."""
    import logging

    from distributed import Client

    for dashboard in (True, False):
        cluster = local_cluster(1, dashboard=dashboard, silence_logs=logging.CRITICAL)
        try:
            with Client(cluster):
                pass
            inodes = {os.readlink(f"/proc/self/fd/{fd}")[8:-1] for fd in os.listdir("/proc/self/fd")
                      if os.path.exists(f"/proc/self/fd/{fd}")
                      and os.readlink(f"/proc/self/fd/{fd}").startswith("socket:[")}
            listening = []
            for table in ("tcp", "tcp6"):
                with open(f"/proc/self/net/{table}") as f:
                    listening += [cols[1] for cols in (line.split() for line in f.readlines()[1:])
                                  if cols[3] == "0A" and cols[9] in inodes]
            assert listening and all(a.split(":")[0] == "0100007F" for a in listening), listening
        finally:
            cluster.close()


WORKSPACE_SPEC = """
[sweep]
name = "designs"
evaluate = "workspace"
metrics = ["volume_L", "cond_max", "home_cond"]

[fixed]
cells = 8

[parameters.rail_radius]
values = [0.30, 0.35]

[parameters.hinge_offset_deg]
values = [20.0, 50.0]

[plot]
metric = "volume_L"
x = "rail_radius"
y = "hinge_offset_deg"
"""


def test_workspace_sweep_on_the_cluster_equals_serial_and_resumes(client, tmp_path):
    """A workspace SPEC evaluates one design per point on the cluster as run_point does; resumes."""
    path = write_spec(tmp_path / "designs.toml", WORKSPACE_SPEC)
    out = tmp_path / "out"
    res = run_sweep(path, client=client, out=out, progress=False, timeout=SWEEP_TIMEOUT_S)
    assert (res.n_points, res.failed, res.unstable) == (4, 0, 0)
    assert "controller" not in res.frame.columns
    for p in expand_points(load_spec(path)):
        serial = run_point(p)
        row = res.frame[res.frame["point"] == p.index].iloc[0]
        for m in ("volume_L", "cond_max", "home_cond"):
            assert row[m] == pytest.approx(serial.metrics[m], rel=SERIAL_RTOL), (p.label(), m)
    assert res.plot_paths[0].read_bytes()[:8] == PNG_SIGNATURE
    again = run_sweep(path, client=client, out=out, progress=False, timeout=SWEEP_TIMEOUT_S)
    assert (again.submitted, again.reused) == (0, 4)


def test_workspace_keys_hash_the_design_not_its_spelling():
    """One design spelled two ways is one key; geometry, limits, grid and accel change it."""
    def keys(fixed: dict, values: list, params=None) -> list[str]:
        s = parse_spec({"sweep": {"evaluate": "workspace"}, "fixed": fixed,
                        "parameters": {"rail_radius": {"values": values}}})
        return [p.key for p in expand_points(s, params)]

    base = keys({"cells": 8}, [0.35, 0.30])
    assert base[0] != base[1]
    nominal = {"cells": 8, "rail_offset_deg": 10.0, "hinge_offset_deg": 20.0}
    assert keys(nominal, [0.35, 0.30]) == base  # the shipped azimuths, spelled out
    assert keys({}, [0.35]) == keys({"cells": 20}, [0.35])  # the default grid, spelled out
    for change in ({"cells": 9}, {"accel": 2.0}, {"max_condition": 40.0},
                   {"hinge_offset_deg": 25.0}, {"platform_radius": 0.15}):
        assert keys({"cells": 8, **change}, [0.35])[0] != base[0], change
    params = load_params()
    gains = dataclasses.replace(params, controller=dataclasses.replace(params.controller,
                                                                        force_kp=0.1))
    assert keys({"cells": 8}, [0.35], gains)[0] == base[0]  # no workspace number uses them
    heavier = dataclasses.replace(params, inertia=dataclasses.replace(params.inertia,
                                                                       platform_mass=40.0))
    assert keys({"cells": 8}, [0.35], heavier)[0] != base[0]  # the forces do


def test_unreachable_design_is_a_result_not_an_error():
    """A design whose home pose is out of reach is a row with stable = False and the reason."""
    s = parse_spec({"sweep": {"evaluate": "workspace"}, "fixed": {"cells": 6},
                    "parameters": {"rail_radius": {"values": [0.6]}}})
    (p,) = expand_points(s)
    r = run_point(p)
    assert not r.stable and r.error_type == "ParameterError" and "reach" in r.error
    assert all(math.isnan(v) for v in r.metrics.values())

