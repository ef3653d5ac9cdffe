"""Outputs: atomic files, strict JSON, staged folders with a run manifest, guarded paths."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from pusupu import io
from pusupu.cli import main
from pusupu.description.urdf import robot_fingerprint
from pusupu.errors import OutputError
from pusupu.io import OutputFolder, atomic_open, atomic_write_text, dumps, loads, read_manifest
from pusupu.simulation import SimulationSettings, simulate
from pusupu.visualization import StaleResultError, load_result

#: Simulated time of the command-line runs here [s] (the outputs matter, not the dynamics).
SHORT = "0.1"


def _entries(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def _hidden_siblings(folder: Path) -> list[str]:
    return [p.name for p in folder.parent.iterdir() if p.name.startswith(f".{folder.name}.")]


@pytest.fixture(scope="module")
def result_file(tmp_path_factory, robot):
    """A 0.1 s force-PI result saved on its own (no manifest in its folder)."""
    res = simulate(robot, SimulationSettings(controller="force-pi", duration=0.1))
    return res.save(tmp_path_factory.mktemp("result") / "run.npz")


# --------------------------------------------------------------------------- atomic files
def test_atomic_write_replaces_whole_file_or_leaves_the_old_one(tmp_path):
    """An exception while writing leaves the previous file intact and no temporary file."""
    target = atomic_write_text(tmp_path / "a.txt", "old")
    with pytest.raises(KeyboardInterrupt), atomic_open(target, "w") as f:
        f.write("new, half")
        raise KeyboardInterrupt
    assert target.read_text() == "old" and _entries(tmp_path) == {"a.txt"}
    atomic_write_text(target, "new")
    assert target.read_text() == "new" and _entries(tmp_path) == {"a.txt"}
    assert (target.stat().st_mode & 0o777) == 0o666 & ~io._UMASK  # not mkstemp's 0600


def test_atomic_write_names_a_file_where_a_folder_is_expected(tmp_path):
    """Writing below an existing file, or onto a folder, is an OutputError naming the path."""
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match="is a file"):
        atomic_write_text(tmp_path / "f" / "a.txt", "y")
    with pytest.raises(OutputError, match="is a folder"):
        atomic_write_text(tmp_path, "y")


def test_strict_json_has_no_nan_or_infinity():
    """dumps() writes null for NaN and inf; loads() refuses the NaN/Infinity tokens."""
    import numpy as np

    text = dumps({"a": float("nan"), "b": [np.inf, -np.inf, np.float32(1.5)], "c": np.arange(2),
                  "d": (np.bool_(True), np.int64(3))})
    assert loads(text) == {"a": None, "b": [None, None, 1.5], "c": [0, 1], "d": [True, 3]}
    for token in ("NaN", "Infinity", "-Infinity"):
        with pytest.raises(ValueError, match="not JSON"):
            loads(f'{{"x": {token}}}')


def test_no_module_writes_json_around_the_strict_encoder():
    """Every JSON writer in the package goes through pusupu.io (or refuses NaN itself)."""
    src = Path(io.__file__).parent
    offenders = []
    for path in src.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        for line in text.splitlines():
            if ("json.dump(" in line or "json.dumps(" in line) and path.name != "io.py" \
                    and "allow_nan=False" not in line:
                offenders.append(f"{path.relative_to(src)}: {line.strip()}")
    assert not offenders, offenders


# --------------------------------------------------------------------------- output folders
def _run(final: Path, files: dict[str, str], force: bool = False) -> OutputFolder:
    with OutputFolder(final, "test", force=force, planned=list(files)) as folder:
        for name, text in files.items():
            (folder.path / name).write_text(text)
        folder.publish({"value": 1}, "fp")
    return folder


def test_folder_is_published_with_its_manifest(tmp_path):
    """A published folder holds the files and a results.json whose manifest hashes them."""
    final = tmp_path / "out"
    folder = _run(final, {"a.txt": "A", "b.txt": "B"})
    m = read_manifest(final)
    assert m is not None and m.completed and m.run_id == folder.run_id
    assert m.robot_fingerprint == "fp" and set(m.files) == {"a.txt", "b.txt"}
    assert all(io.sha256(final / n) == h for n, h in m.files.items())
    assert _entries(final) == {"a.txt", "b.txt", "results.json"}
    assert not _hidden_siblings(final)


def test_a_folder_of_an_earlier_run_is_replaced_as_a_whole(tmp_path):
    """A second run into a folder of only an earlier run's files leaves only its own files."""
    final = tmp_path / "out"
    _run(final, {"a.txt": "A", "old.txt": "O"})
    second = _run(final, {"a.txt": "A2"})
    assert _entries(final) == {"a.txt", "results.json"}
    assert (final / "a.txt").read_text() == "A2"
    assert read_manifest(final).run_id == second.run_id and not _hidden_siblings(final)


def test_an_interrupted_run_leaves_the_previous_folder_untouched(tmp_path):
    """Ctrl-C before publishing: the earlier run's folder is byte for byte as it was."""
    final = tmp_path / "out"
    _run(final, {"a.txt": "A"})
    before = _snapshot(final)
    with pytest.raises(KeyboardInterrupt), OutputFolder(final, "test") as folder:
        (folder.path / "a.txt").write_text("half of a new run")
        raise KeyboardInterrupt
    assert _snapshot(final) == before and not _hidden_siblings(final)


def test_files_pusupu_did_not_write_are_kept_or_refused(tmp_path):
    """A user's own file is kept; one with a name the run writes is refused without force."""
    final = tmp_path / "out"
    final.mkdir()
    (final / "notes.txt").write_text("mine")
    (final / "a.txt").write_text("my own a")
    with pytest.raises(OutputError, match=r"\['a.txt'\].*--force"):
        OutputFolder(final, "test", planned=["a.txt"])
    assert (final / "a.txt").read_text() == "my own a" and not _hidden_siblings(final)
    _run(final, {"b.txt": "B"})  # no clash: both user files kept
    assert _entries(final) == {"notes.txt", "a.txt", "b.txt", "results.json"}
    _run(final, {"a.txt": "A"}, force=True)  # replaces the user's a.txt, drops the old b.txt
    assert _entries(final) == {"notes.txt", "a.txt", "results.json"}
    assert (final / "a.txt").read_text() == "A" and (final / "notes.txt").read_text() == "mine"


def test_interrupted_merge_leaves_a_manifest_that_says_incomplete(tmp_path, monkeypatch):
    """Stopped while replacing an old run's files beside a user's: the manifest says so."""
    final = tmp_path / "out"
    final.mkdir()
    (final / "notes.txt").write_text("mine")
    first = _run(final, {"a.txt": "A", "b.txt": "B"})
    moved = []

    def rename(src, dst):
        if moved:
            raise KeyboardInterrupt
        moved.append(dst)
        os.replace(src, dst)

    monkeypatch.setattr(OutputFolder, "_rename", staticmethod(rename))
    with pytest.raises(KeyboardInterrupt):
        _run(final, {"a.txt": "A2", "b.txt": "B2"})
    data = json.loads((final / "results.json").read_text())
    assert data["manifest"]["completed"] is False
    assert data["manifest"]["run_id"] == first.run_id and "superseded_by" in data["manifest"]
    assert read_manifest(final).completed is False


def test_output_folder_refuses_a_file_an_input_and_its_own_parent_file(tmp_path):
    """A file where the folder should be, a folder equal to an input, a file parent: named."""
    f = tmp_path / "f.toml"
    f.write_text("x")
    with pytest.raises(OutputError, match="is a file; a folder is expected"):
        OutputFolder(f, "test")
    with pytest.raises(OutputError, match="is also an input"):
        OutputFolder(f, "test", inputs=[f])
    with pytest.raises(OutputError, match="is a file"):
        OutputFolder(f / "sub", "test")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_unwritable_folder_is_named(tmp_path):
    """A folder without write permission is refused before any work."""
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(OutputError, match="not writable"):
            OutputFolder(ro / "out", "test")
    finally:
        ro.chmod(0o700)


# --------------------------------------------------------------------------- commands
#: Every command that writes, with the option that names its output.
WRITERS = [
    (["simulate", "--duration", SHORT, "--no-progress"], "--out"),
    (["compare", "--duration", SHORT, "--no-progress"], "--out"),
    (["smith", "--duration", SHORT, "--no-progress"], "--out"),
    (["identify", "--partitions", "2"], "--out"),
    (["reproduce", "--quick"], "--out"),
    (["workspace", "--cells", "4", "--slice-cells", "3"], "--out"),
    (["view", "--trajectory", "reference", "--fps", "2"], "--html"),
]


@pytest.mark.parametrize(("argv", "flag"), WRITERS)
def test_every_writer_names_a_bad_output_path_before_computing(capsys, tmp_path, argv, flag):
    """A file where a folder is expected (or the reverse), below a file: exit 2, named."""
    blocker = tmp_path / "blocker"
    blocker.write_text("not a folder")
    wrong = tmp_path if flag == "--html" else blocker  # --html wants a file
    assert main([*argv, flag, str(wrong)]) == 2
    err = capsys.readouterr().err
    assert str(wrong) in err and ("is a file" in err or "is a folder" in err), err
    assert main([*argv, flag, str(blocker / "x")]) == 2
    assert "is a file" in capsys.readouterr().err
    assert blocker.read_text() == "not a folder"


#: A folder nobody may write, even root (procfs refuses new entries).
UNWRITABLE = Path("/proc/sys")


@pytest.mark.skipif(not UNWRITABLE.is_dir() or os.access(UNWRITABLE, os.W_OK),
                    reason="needs Linux /proc/sys")
@pytest.mark.parametrize(("argv", "flag"), WRITERS)
def test_every_writer_names_an_unwritable_place_before_computing(capsys, argv, flag):
    """An output below an unwritable folder: exit 2 and an error naming it, before any run."""
    target = UNWRITABLE / ("pusupu.html" if flag == "--html" else "pusupu-out")
    assert main([*argv, flag, str(target)]) == 2
    err = capsys.readouterr().err
    assert "not writable" in err and str(UNWRITABLE) in err, err


def test_simulate_out_writes_results_json_with_a_manifest(capsys, tmp_path):
    """`simulate --out` writes the result, figures and results.json with a complete manifest."""
    out = tmp_path / "run"
    assert main(["simulate", "--controller", "force-pi", "--duration", SHORT, "--no-progress",
                 "--json", "--out", str(out)]) == 0
    printed = loads(capsys.readouterr().out)
    saved = loads((out / "results.json").read_text())
    m = saved["manifest"]
    assert m["completed"] and m["command"] == "simulate"
    assert set(m["files"]) == {"force-pi.npz", "forces.png", "force_error.png", "sliders.png"}
    assert saved["E"] == printed["E"] and printed["result_file"] == str(out / "force-pi.npz")
    assert not _hidden_siblings(out)


def test_view_refuses_to_overwrite_its_input_or_a_users_file(capsys, tmp_path, result_file):
    """`view r.npz --html r.npz` is refused; a user's page needs --force; ours is replaced."""
    copy = tmp_path / "r.npz"
    shutil.copy(result_file, copy)
    before = copy.read_bytes()
    assert main(["view", str(copy), "--html", str(copy), "--fps", "2"]) == 2
    assert "is also an input" in capsys.readouterr().err and copy.read_bytes() == before
    page = tmp_path / "index.html"
    page.write_text("<html>my page</html>")
    assert main(["view", str(copy), "--html", str(page), "--fps", "2"]) == 2
    assert "not written by pusupu" in capsys.readouterr().err
    assert page.read_text() == "<html>my page</html>"
    assert main(["view", str(copy), "--html", str(page), "--fps", "2", "--force"]) == 0
    assert main(["view", str(copy), "--html", str(page), "--fps", "2"]) == 0  # now ours


def test_viewer_checks_the_run_manifest(robot, tmp_path, capsys):
    """The viewer draws a run's own file, and refuses a stray or changed one in its folder."""
    out = tmp_path / "run"
    assert main(["simulate", "--controller", "force-pi", "--duration", SHORT, "--no-progress",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    assert load_result(out / "force-pi.npz", robot).t.size > 2
    shutil.copy(out / "force-pi.npz", out / "stray.npz")
    with pytest.raises(StaleResultError, match="not a file of run"):
        load_result(out / "stray.npz", robot)
    assert load_result(out / "stray.npz", robot, check_manifest=False).t.size > 2
    assert main(["view", str(out / "stray.npz"), "--html", str(tmp_path / "v.html")]) == 2
    assert "--force" in capsys.readouterr().err
    with open(out / "force-pi.npz", "ab") as f:
        f.write(b"\0")
    with pytest.raises(StaleResultError, match="changed since run"):
        load_result(out / "force-pi.npz", robot)


def test_manifest_records_the_robot_fingerprint(robot, tmp_path):
    """The manifest's fingerprint is the robot's (what the viewer and report compare)."""
    out = tmp_path / "ident"
    assert main(["identify", "--partitions", "2", "--out", str(out)]) == 0
    assert read_manifest(out).robot_fingerprint == robot_fingerprint(robot)
    assert set(read_manifest(out).files) == {"ts_models.npz", "fig9_identification.png",
                                             "fig9_identification_test.png"}
