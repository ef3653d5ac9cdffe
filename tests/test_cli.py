"""The command line: check, identify, simulate, compare, smith, view (short runs)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pusupu.cli import main


def _json(capsys):
    return json.loads(capsys.readouterr().out)


def test_check_json_passes_with_its_keys(capsys):
    """`pusupu check --json` reports agreement below tolerance and exits 0."""
    assert main(["check", "--json", "--samples", "30"]) == 0
    data = _json(capsys)
    assert data["ok"] and data["max_rel_force_error"] < 1e-9
    assert data["max_closure_residual_m"] < 1e-10


def test_identify_json_errors_are_those_of_the_saved_models(capsys, tmp_path, robot):
    """`identify --json` reports per-set RMSEs that the saved models give on those sets' data."""
    from pusupu.force_data import identification_sets
    from pusupu.identification import BranchForceModels

    assert main(["identify", "--partitions", "2", "--json", "--out", str(tmp_path)]) == 0
    data = _json(capsys)
    models = BranchForceModels.load(tmp_path / "ts_models.npz")
    assert tuple(models.rule_base.partitions) == (2, 2, 2, 2, 2)
    sets = identification_sets(robot)
    for role in ("train", "validation", "test"):
        s = sets.role(role)
        err = models.predict(s.poses) - s.forces
        rmse = np.sqrt(np.mean(err * err, axis=0))
        np.testing.assert_allclose(data["rmse_N"]["ts"][role], rmse, rtol=1e-9)
        # The static baseline has no fit: its error is the rate/acceleration part of the force.
        assert np.all(np.asarray(data["rmse_N"]["static"][role]) > 0.0)
    assert (tmp_path / "fig9_identification.png").stat().st_size > 10_000


def test_simulate_json_metrics_are_those_of_the_saved_arrays(capsys, tmp_path):
    """`simulate --json` reports E and the slider error that the saved result's arrays give."""
    assert main(["simulate", "--controller", "force-pi", "--duration", "0.5", "--json",
                 "--no-progress", "--out", str(tmp_path)]) == 0
    data = _json(capsys)
    with np.load(tmp_path / "force-pi.npz", allow_pickle=False) as z:
        err = np.abs(z["forces_actual"] - z["forces_theory"])
        pos = np.abs(z["sliders"][:, :5] - z["slider_ref"][:, :5])
        t = z["t"]
    np.testing.assert_allclose(data["E"], err.mean(axis=0), rtol=1e-12)
    assert data["max_position_error_m"] == pytest.approx(float(pos.max()), rel=1e-12)
    assert t[-1] == pytest.approx(0.5)
    assert (tmp_path / "forces.png").stat().st_size > 10_000


def test_simulate_delay_holds_the_static_command_for_tau(capsys, tmp_path):
    """With `--delay 0.2` (hold) the command reaching branch 6 is the static one for 0.2 s."""
    assert main(["simulate", "--controller", "fuzzy-pi", "--duration", "0.5", "--delay", "0.2",
                 "--smith", "--json", "--no-progress", "--out", str(tmp_path)]) == 0
    _json(capsys)
    with np.load(tmp_path / "fuzzy-pi.npz", allow_pickle=False) as z:
        t, cmd, theory = z["t"], z["command6"], z["forces_theory"][:, 5]
    held = t < 0.2 - 1e-9
    # The delay line outputs F6* of the rest pose (the static min-norm force) until the first
    # command issued at t = 0 arrives 200 samples later.
    np.testing.assert_array_equal(cmd[held], np.full(held.sum(), theory[0]))
    assert np.ptp(cmd[~held]) > 0.0


def _table_rows(text: str) -> list[list[str]]:
    return [[c.strip() for c in line.strip().strip("|").split("|")]
            for line in text.splitlines() if line.startswith("| ") and line[2].isdigit()]


def test_compare_table_matches_independent_runs(capsys, robot):
    """`compare` prints E_T and E_P equal to two separate simulate() runs, and the signed gain."""
    from pusupu.simulation import SimulationSettings, simulate

    assert main(["compare", "--duration", "0.3", "--no-progress"]) == 0
    rows = _table_rows(capsys.readouterr().out)
    assert [r[0] for r in rows] == ["1", "2", "3", "4", "5", "6"]
    e = {c: np.abs(r.forces_actual - r.forces_theory).mean(axis=0)
         for c in ("fuzzy-pi", "force-pi")
         for r in [simulate(robot, SimulationSettings(controller=c, duration=0.3))]}
    for i, r in enumerate(rows):
        assert float(r[1]) == pytest.approx(e["fuzzy-pi"][i], abs=5e-4)
        assert float(r[2]) == pytest.approx(e["force-pi"][i], abs=5e-4)
        # The improvement of fuzzy-PI over force-PI, signed: (E_P - E_T) / E_P (paper Eq. (48)
        # is its magnitude).
        q = (e["force-pi"][i] - e["fuzzy-pi"][i]) / e["force-pi"][i]
        assert float(r[3]) == pytest.approx(100 * q, abs=0.06)


def test_invalid_option_is_an_error(capsys):
    """A bad option value exits with code 2 and names the option."""
    assert main(["simulate", "--dt", "-1", "--duration", "0.1", "--no-progress"]) == 2
    assert "dt" in capsys.readouterr().err


def test_view_exports_html(capsys, tmp_path):
    """`pusupu view --trajectory reference --html` writes a standalone page."""
    out = tmp_path / "a.html"
    assert main(["view", "--trajectory", "reference", "--html", str(out), "--fps", "5"]) == 0
    assert out.stat().st_size > 100_000 and "frames" in capsys.readouterr().out


def test_view_missing_result_is_a_clear_error(capsys, tmp_path):
    """A missing result file gives exit code 2 and names the file."""
    assert main(["view", str(tmp_path / "nope.npz"), "--html", str(tmp_path / "x.html")]) == 2
    assert "nope.npz" in capsys.readouterr().err


def _children(pid: int) -> list[str]:
    """Process ids whose parent is ``pid`` (from /proc, no procps needed)."""
    import os

    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(entry)
    return out


def _alive(pid: str) -> bool:
    """Whether a process exists and is not a zombie waiting to be reaped."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _listening_addresses(pid: str) -> list[str]:
    """Local addresses (hex IP:port as in /proc/net/tcp*) of the TCP sockets ``pid`` listens on."""
    import os

    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for table in ("tcp", "tcp6"):
        with open(f"/proc/{pid}/net/{table}") as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                if cols[3] == "0A" and cols[9] in inodes:  # 0A: LISTEN
                    out.append(cols[1])
    return out


def _start_view():
    import subprocess
    import sys

    # SIGINT's default handler whatever the shell that ran pytest set: `pytest &` in a script
    # starts every child with SIGINT ignored, and Python then keeps it ignored.
    run = ("import runpy, signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
           "runpy.run_module('pusupu.cli', run_name='__main__', alter_sys=True)")
    proc = subprocess.Popen([sys.executable, "-c", run, "view", "--trajectory", "reference",
                             "--fps", "5"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    line = proc.stdout.readline()
    assert "http://127.0.0.1:" in line, line
    children = _children(proc.pid)
    assert children, "the meshcat server subprocess should be running"
    return proc, children


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGINT", "SIGHUP", "SIGKILL"])
def test_view_server_listens_on_loopback_only_and_dies_with_pusupu(signame):
    """`pusupu view`'s server listens on 127.0.0.1 only and is gone after any ending signal."""
    import signal
    import time

    proc, children = _start_view()
    try:
        listening = [a for c in children for a in _listening_addresses(c)]
        # The web page and the ZeroMQ socket, both on 127.0.0.1 (0100007F), none on 0.0.0.0/::.
        assert len(listening) >= 2, listening
        assert all(a.split(":")[0] == "0100007F" for a in listening), listening
        proc.send_signal(getattr(signal, signame))
        proc.wait(timeout=20)
        deadline = time.time() + 10
        while time.time() < deadline and any(_alive(c) for c in children):
            time.sleep(0.1)
        assert not any(_alive(c) for c in children), f"server survived {signame}"
    finally:
        if proc.poll() is None:
            proc.kill()
        for c in children:
            if _alive(c):
                import os

                os.kill(int(c), signal.SIGKILL)
