"""A .npz whose member header numpy cannot parse is a named InputError, for every loader."""

from __future__ import annotations

import zipfile

import pytest

from pusupu.errors import PusupuError

#: An unterminated header: numpy's literal parser raises tokenize.TokenError on it.
BAD_HEADER = "{'descr': '<U5', 'fortran_order': False, 'shape': (1,"


def _bad_npz(path, member: str):
    """A zip holding one .npy member whose header dict is cut short (valid CRC)."""
    h = BAD_HEADER.encode("latin1")
    h = h + b" " * (64 - (10 + len(h) + 1) % 64) + b"\n"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr(member, b"\x93NUMPY\x01\x00" + len(h).to_bytes(2, "little") + h + b"abc")
    return path


def test_simulation_result(tmp_path):
    """SimulationResult.load names the file."""
    from pusupu.simulation import SimulationResult

    path = _bad_npz(tmp_path / "r.npz", "meta.npy")
    with pytest.raises(PusupuError, match="r.npz"):
        SimulationResult.load(path)


def test_viewer_result_file(tmp_path):
    """The viewer's result reader names the file."""
    from pusupu.description.robot import load_robot
    from pusupu.visualization.result_file import load_result

    path = _bad_npz(tmp_path / "r.npz", "t.npy")
    with pytest.raises(PusupuError, match="r.npz"):
        load_result(path, load_robot(), check_robot=False, check_manifest=False)


def test_saved_models(tmp_path):
    """A saved T-S model file names the file."""
    from pusupu.identification import BranchForceModels

    path = _bad_npz(tmp_path / "m.npz", "meta.npy")
    with pytest.raises(PusupuError, match="m.npz"):
        BranchForceModels.load(path)
