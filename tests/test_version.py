"""One version: pyproject.toml's, read back from the installed metadata everywhere."""

from __future__ import annotations

import sys
from importlib.metadata import version
from pathlib import Path

import pusupu
from pusupu import io
from pusupu.cli import main

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def test_version_is_pyprojects():
    """__version__ is the metadata's, which is pyproject's (else: re-run pip install -e .)."""
    declared = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))["project"]["version"]
    assert pusupu.__version__ == version("pusupu") == declared


def test_cli_and_manifests_report_the_same_version(capsys, tmp_path):
    """``pusupu --version`` and a run manifest carry the package's version."""
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"pusupu {pusupu.__version__}"
    with io.OutputFolder(tmp_path / "out", "test") as folder:
        folder.publish({}, "fingerprint")
    assert io.read_manifest(tmp_path / "out").version == pusupu.__version__
