"""The package's layers: data flows one way, and the generic T–S package knows no robot."""

from __future__ import annotations

import ast
from pathlib import Path

import pusupu

SRC = Path(pusupu.__file__).parent

#: Rank of each top-level module or sub-package; a module may import only equal or lower ranks.
RANKS = {
    "errors": 0, "options": 0, "validation": 0, "linalg": 0, "compiled": 0,
    "schema": 0, "io": 0, "canvas": 0, "_version": 0,
    # the robot description: parameters, assembly errors, geometry, kinematics, URDF, paths
    "description": 1, "wrench_file": 1,
    "dynamics": 2, "identification": 2,
    "force_data": 3, "force_models": 3, "actuators": 3, "controllers": 3, "workspace": 3,
    "peers": 3, "measured_data": 3, "physics_regressor": 3, "sensor_log": 3,
    "excitation": 3,
    "simulation": 4,
    "studies": 5, "sweep": 5, "visualization": 5,
    "report": 6, "bench": 6, "calibration": 6,
    "cli": 7,
}


def _part(path: Path) -> str:
    rel = path.relative_to(SRC)
    return rel.parts[0].removesuffix(".py")


def _imports(path: Path) -> set[str]:
    """Top-level pusupu parts a module imports (relative or absolute)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    pkg = path.relative_to(SRC).parts[:-1]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(pkg[:len(pkg) - node.level + 1])
                mod = base + (node.module.split(".") if node.module else [])
                if mod:
                    out.add(mod[0])
                else:  # from . import x (in the package root)
                    out.update(a.name for a in node.names)
            elif node.module and node.module.startswith("pusupu."):
                out.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            out.update(a.name.split(".")[1] for a in node.names if a.name.startswith("pusupu."))
    return out


def _root_imports(path: Path) -> set[str]:
    """Names a module takes from the package root itself (see :func:`_root_imports_in`)."""
    return _root_imports_in(path.read_text(encoding="utf-8"), path.relative_to(SRC).parts[:-1])


def _root_imports_in(text: str, pkg: tuple[str, ...]) -> set[str]:
    """Root imports in the text of a module of sub-package ``pkg``.

    ``import pusupu``, or names of the root's API (``from pusupu import load_robot``,
    ``from .. import __version__``); a submodule (``from .. import compiled``) is a part.
    """
    root_names = set(pusupu.__all__)
    out = set()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ImportFrom):
            relative_root = node.level == len(pkg) + 1 and not node.module
            if relative_root or (not node.level and node.module == "pusupu"):
                out.update(a.name for a in node.names if a.name in root_names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name == "pusupu")
    return out


def test_every_part_has_a_rank():
    """Every module and sub-package of pusupu is placed in a layer."""
    parts = {_part(p) for p in SRC.rglob("*.py")} - {"__init__"}
    assert parts <= set(RANKS), sorted(parts - set(RANKS))


def test_no_module_imports_a_layer_above_it():
    """Imports go down the layers only (pusupu/__init__'s lazy table aside)."""
    bad = []
    for path in SRC.rglob("*.py"):
        if path == SRC / "__init__.py":
            continue
        me = _part(path)
        for other in _imports(path) - {me}:
            if other in RANKS and RANKS[other] > RANKS[me]:
                bad.append(f"{path.relative_to(SRC)} imports {other}")
    assert not bad, bad


def test_identification_package_knows_no_robot():
    """The generic T–S package imports nothing of the robot, kinematics or dynamics."""
    for path in (SRC / "identification").rglob("*.py"):
        assert not _imports(path) & {"robot", "kinematics", "dynamics", "trajectory", "urdf"}, path


def test_only_the_top_imports_the_package_root():
    """Below the CLI no module imports the package root (it lazily re-exports every layer)."""
    top = max(RANKS.values())
    bad = [f"{path.relative_to(SRC)} imports {sorted(names)} from the package root"
           for path in SRC.rglob("*.py")
           if path != SRC / "__init__.py" and RANKS.get(_part(path), top) < top
           and (names := _root_imports(path))]
    assert not bad, bad


def test_root_imports_are_recognised():
    """The check sees the three spellings of a root import, and not a submodule import."""
    for text, found in (("from .. import __version__", {"__version__"}),
                        ("from pusupu import load_robot, compiled", {"load_robot"}),
                        ("import pusupu", {"pusupu"}), ("from .. import compiled", set()),
                        ("from . import kane", set())):
        assert _root_imports_in(text, ("dynamics",)) == found, text
    assert _root_imports_in("from . import __version__", ()) == {"__version__"}  # io.py's
