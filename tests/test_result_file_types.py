"""Result files: the types a file may hold (ints for floats, integer arrays, no samples)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pusupu.errors import InputError
from pusupu.simulation import SimulationResult, SimulationSettings
from pusupu.simulation.recording import Divergence


def _result(m: int) -> SimulationResult:
    z5, z6 = np.zeros((m, 5)), np.zeros((m, 6))
    return SimulationResult(t=np.arange(m) * 0.005, pose_desired=z5, pose_actual=z5,
                            slider_ref=z6, sliders=z6, forces_actual=z6, forces_theory=z6,
                            internal_direction=z6, command6=np.zeros(m), currents=z6,
                            closure_residual=np.zeros(m), settings=SimulationSettings())


def _resave(path, out, **changes):
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    meta = json.loads(str(data["meta"]))
    meta.update(changes.pop("meta", {}))
    data["meta"] = np.array(json.dumps(meta))
    data.update(changes)
    np.savez(out, **data)
    return out


def test_a_result_without_samples_round_trips(tmp_path):
    """M = 0 rows in every field is a valid (empty) result file."""
    back = SimulationResult.load(_result(0).save(tmp_path / "empty.npz"))
    assert back.t.shape == (0,) and back.forces_actual.shape == (0, 6)


def test_integer_numbers_are_read_as_the_declared_types(tmp_path):
    """A JSON int for a float entry is read as a float; integer arrays are real arrays."""
    path = _result(3).save(tmp_path / "r.npz")
    out = _resave(path, tmp_path / "ints.npz", meta={"wall_s": 2},
                  command6=np.array([1, 2, 3]))
    back = SimulationResult.load(out)
    assert back.wall_s == 2.0 and isinstance(back.wall_s, float)
    np.testing.assert_array_equal(back.command6, [1, 2, 3])


def test_pickled_arrays_and_settings_keys_are_named(tmp_path):
    """An object array is refused unread; the settings' missing key is named under 'settings'."""
    path = _result(3).save(tmp_path / "r.npz")
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    data["currents"] = np.array([{"x": 1}] * 3, dtype=object)
    np.savez(tmp_path / "obj.npz", **data)
    with pytest.raises(InputError, match=r"obj\.npz: cannot read simulation result"):
        SimulationResult.load(tmp_path / "obj.npz")
    meta = json.loads(str(data["meta"]))
    del meta["settings"]["dt"]
    out = _resave(path, tmp_path / "s.npz", meta={"settings": meta["settings"]})
    with pytest.raises(InputError, match=r"s\.npz: settings: settings keys: missing \['dt'\] "
                                         r"\(expected exactly the fields"):
        SimulationResult.load(out)


def test_a_divergence_reads_as_its_kind():
    """The engine-internal Divergence signal prints as its kind and keeps its fields."""
    d = Divergence(0.5, "force", 1200.0, 2, "")
    assert str(d) == "force" and (d.time, d.kind, d.value, d.branch) == (0.5, "force", 1200.0, 2)


def test_the_suffix_is_forced_to_lower_case_npz_and_the_metadata_is_one_line(tmp_path):
    """A result is always saved as NAME.npz, with its metadata on one line.

    save("run.NPZ") writes run.npz (the name load and the viewer expect); the metadata entry is
    one line of compact JSON, not an indented block.
    """
    path = _result(2).save(tmp_path / "run.NPZ")
    assert path.name == "run.npz" and path.is_file()
    with np.load(path) as z:
        text = str(z["meta"])
    assert "\n" not in text and json.loads(text)["format"] == "pusupu.SimulationResult/1"


def test_a_scalar_time_field_is_named_not_indexed(tmp_path):
    """A file whose t is a 0-d array is refused naming 't' and its shape (), not an IndexError."""
    path = _result(3).save(tmp_path / "r.npz")
    out = _resave(path, tmp_path / "t0.npz", t=np.array(0.0))
    with pytest.raises(InputError, match=r"t0\.npz: field 't': expected shape \('M',\) with "
                                         r"M = len\(t\), got \(\) \(t has shape \(\)\)$"):
        SimulationResult.load(out)
