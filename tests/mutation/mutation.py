"""Drive mutmut over pusupu's module groups and score them (tests/mutation/run.sh).

Each group mutates a few modules and runs only the tests that exercise them, in its own work
folder ``build/mutation/GROUP/`` (a generated ``pyproject.toml`` with the group's ``[tool.mutmut]``
table, and links to ``src/``, ``tests/`` and ``urdf/``); mutmut writes the mutated copy of
``src/`` to ``build/mutation/GROUP/mutants/`` and, from its first (statistics) run, calls for each
mutant only the selected tests that reach the mutated function.

Score of a group: detected / (all - equivalent), where detected = killed by a test or stopped
by the time limit, and equivalent = the survivors listed in ``tests/mutation/equivalent.toml``
under a class argued in docs/testing.md. A listed mutant that is no longer a survivor, or a
name that no longer exists (the source moved), is reported, so the list cannot go stale
silently.

Usage (through run.sh, which prepares the venv): ``mutation.py run [--fresh] [--jobs N]
[--report] [GROUP ...]``; ``mutation.py requirements`` prints the mutation venv's packages.
"""

from __future__ import annotations

import argparse
import ast
import fnmatch
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

ROOT = Path(__file__).resolve().parents[2]
WORK = ROOT / "build" / "mutation"
EQUIVALENT = Path(__file__).with_name("equivalent.toml")


#: Test files no mutated module needs: browser, Dask, MuJoCo, Drake, the workspace study and the
#: whole reproduction (minutes of runs that reach the mutated functions only through tests
#: that are selected anyway).
IGNORED_TESTS = ("tests/test_viewer.py", "tests/test_sweep.py", "tests/test_mujoco.py",
                 "tests/test_drake.py", "tests/test_workspace.py", "tests/test_reproduce.py")

#: pytest options of every mutmut run. The view server's signal tests start a meshcat server
#: through the mutated package and wait 20 s for it: too short under the trampolines and
#: nice 19, and they reach no mutated module. (Kept out of the test selection so that adding
#: them back does not reset mutmut's cached results.)
ADDOPTS = ("--strict-markers", "-p", "no:cacheprovider",
           "--deselect=tests/test_cli.py::test_view_server_listens_on_loopback_only_and_dies"
           "_with_pusupu")

#: The groups (the modules mutated together), in the order they run by default. Every group
#: runs the same test files; mutmut's statistics run maps each function to the tests that
#: reach it, and a mutant runs only those.
GROUPS = {
    "identification": ("src/pusupu/identification/*",),
    "actuators": ("src/pusupu/actuators/*",),
    "controllers": ("src/pusupu/controllers/base.py", "src/pusupu/controllers/delay.py",
                    "src/pusupu/controllers/force.py", "src/pusupu/controllers/lti.py",
                    "src/pusupu/controllers/pid.py", "src/pusupu/controllers/smith_model.py",
                    "src/pusupu/controllers/smith_predictor.py",
                    "src/pusupu/controllers/__init__.py"),
    # The position servo of branches 1-5 (the largest controller module).
    "servo": ("src/pusupu/controllers/servo.py",),
    "simulation": ("src/pusupu/simulation/metrics.py", "src/pusupu/simulation/decomposition.py",
                   "src/pusupu/simulation/settings.py", "src/pusupu/simulation/result.py",
                   "src/pusupu/simulation/run.py", "src/pusupu/simulation/recording.py"),
    # The scenario builder and the Python reference engine (their tests run closed loops).
    "engine": ("src/pusupu/simulation/scenario.py", "src/pusupu/simulation/engines/python.py"),
}


#: mutmut stops a mutant (verdict "timeout", counted as detected) after (t + 1 s) * multiplier
#: of wall time, or twice that of CPU time, t the recorded time of the tests that reach its
#: function. mutmut's default 15 lets a mutant that hangs a closed-loop test (t ~ 10 s) run
#: for nearly 3 min. 8 still allows 8x the recorded time: a surviving mutant of the Python
#: engine ran its 38 tests (t = 5.1 s) in 11 s of wall time at a load of 3 under nice 19,
#: and a multiplier of 3 (18 s) had turned such survivors into false timeouts.
TIMEOUT_MULTIPLIER = 8.0


#: Outcomes, from mutmut's exit codes (mutmut.stats.status_by_exit_code).
DETECTED = ("killed", "timeout", "caught by type check", "segfault")
UNDETECTED = ("survived", "no tests", "suspicious", "not checked", "skipped")


def requirements() -> list[str]:
    """Runtime, test and mutation packages of pyproject.toml, and what the core's CMake needs."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    extras = project["project"]["optional-dependencies"]
    build = [r for r in project["build-system"]["requires"] if "scikit-build" not in r]
    return [*project["project"]["dependencies"], *extras["test"], *extras["mutation"], *build]


def _toml_list(items: tuple[str, ...] | list[str]) -> str:
    return "[" + ", ".join(json.dumps(i) for i in items) + "]"


def group_config(files: tuple[str, ...]) -> str:
    """The work folder's pyproject.toml: the project's pytest options and the group's mutmut."""
    pytest_opts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]
    markers = pytest_opts["ini_options"]["markers"]
    return "\n".join([
        "# Generated by tests/mutation/mutation.py; edits are overwritten.",
        "[tool.pytest.ini_options]",
        'testpaths = ["tests"]',
        f"addopts = {json.dumps(' '.join(ADDOPTS))}",
        f"markers = {_toml_list(markers)}",
        "",
        "[tool.mutmut]",
        'source_paths = ["src"]',
        f"only_mutate = {_toml_list(files)}",
        'also_copy = ["urdf"]',
        "pytest_add_cli_args_test_selection = "
        + _toml_list(["tests", *(f"--ignore={t}" for t in IGNORED_TESTS)]),
        "use_git_change_detection = false",
        f"timeout_multiplier = {TIMEOUT_MULTIPLIER}",
        "",
    ])


def prepare(name: str, fresh: bool) -> Path:
    """Create (or refresh) the work folder of group ``name``."""
    work = WORK / name
    if fresh and work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True, exist_ok=True)
    for link in ("src", "tests", "urdf"):
        path = work / link
        if not path.is_symlink():
            path.symlink_to(ROOT / link)
    # PYTHONPATH for the tests' subprocesses: a link to mutants/src, dangling until mutmut
    # creates it. The path itself would not do: Python caches "no importer" for a folder
    # missing at start-up, and mutmut inserts that very path into sys.path later.
    if not (work / "mutants-src").is_symlink():
        (work / "mutants-src").symlink_to(Path("mutants") / "src")
    (work / "pyproject.toml").write_text(group_config(GROUPS[name]))
    # mutmut copies src/ into mutants/ only where a file is missing there, so a core rebuilt
    # after the group's first run (run.sh builds it into src/pusupu/) is copied by hand.
    copy = work / "mutants" / "src" / "pusupu"
    if copy.is_dir():
        for so in (ROOT / "src" / "pusupu").glob("_core.*.so"):
            if not (copy / so.name).exists() or (copy / so.name).read_bytes() != so.read_bytes():
                shutil.copy2(so, copy / so.name)
    return work


def _meta(name: str) -> dict[str, tuple[str, dict]]:
    """Source file -> mutmut's record of it, for the files of group ``name``."""
    out = {}
    mutants = WORK / name / "mutants"
    for meta in sorted(mutants.glob("src/**/*.py.meta")):
        source = str(meta.relative_to(mutants))[: -len(".meta")]
        if any(fnmatch.fnmatch(source, f) for f in GROUPS[name]):
            out[source] = json.loads(meta.read_text())
    return out


def outcomes(name: str) -> dict[str, str]:
    """Mutant name -> outcome of the last run of group ``name`` (empty if it never ran)."""
    from mutmut.stats import status_by_exit_code

    return {key: status_by_exit_code[code] for data in _meta(name).values()
            for key, code in data["exit_code_by_key"].items()}


#: Exceptions whose message is not their first argument: the index of the message.
MESSAGE_ARGUMENT = {"SettingError": 1}


def _message_spans(source: str) -> list[tuple[int, int, int, int]]:
    """Spans of the message argument of every ``raise E(...)`` and ``warnings.warn(...)``.

    A single-argument exception call counts whole (removing its one argument only changes the
    message); so does a message built by a helper call whose only use is the message.
    """
    lines = [ln.encode() for ln in source.splitlines()]

    def _span(node: ast.expr) -> tuple[int, int, int, int]:
        # ast counts columns in UTF-8 bytes, mutmut (libcst) in characters.
        def col(line: int, byte: int) -> int:
            return len(lines[line - 1][:byte].decode())

        end = node.end_lineno or node.lineno
        return (node.lineno, col(node.lineno, node.col_offset), end,
                col(end, node.end_col_offset or 0))

    spans = []
    for node in ast.walk(ast.parse(source)):
        call = None
        if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
            call = node.exc
            func = call.func
            name = func.id if isinstance(func, ast.Name) else getattr(func, "attr", "")
            index = MESSAGE_ARGUMENT.get(name, 0)
            if len(call.args) == 1 and not call.keywords and index == 0:
                spans.append(_span(call))
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == "warn" and isinstance(node.func.value, ast.Name)
              and node.func.value.id == "warnings"):
            call, index = node, 0
        if call is not None and len(call.args) > index:
            spans.append(_span(call.args[index]))
    return spans


def message_mutants(name: str) -> set[str]:
    """Mutants of group ``name`` that change only the text of an error or warning message."""
    out = set()
    for source, data in _meta(name).items():
        spans = _message_spans((ROOT / source).read_text())
        for key, span in data.get("source_span_by_key", {}).items():
            start, end = (span[0], span[1]), (span[2], span[3])
            if any((s[0], s[1]) <= start and end <= (s[2], s[3]) for s in spans):
                out.add(key)
    return out


def equivalent() -> dict[str, str]:
    """Mutant name -> its equivalence class (tests/mutation/equivalent.toml)."""
    data = tomllib.loads(EQUIVALENT.read_text()) if EQUIVALENT.exists() else {}
    return {m: cls for cls, entry in data.items() for m in entry.get("mutants", [])}


def _module_of(source: str) -> str:
    return source[len("src/"):-len(".py")].replace("/", ".")


def summarise(name: str, wall_s: float | None) -> dict:
    """Counts, scores and the unexplained survivors of group ``name``; also printed.

    Two scores: over every non-equivalent mutant, and over those that do not only change the
    text of an error or warning message (:func:`message_mutants`).
    """
    found = outcomes(name)
    modules = tuple(_module_of(src) + "." for src in _meta(name))
    eq = {m: c for m, c in equivalent().items() if m.startswith(modules)}
    messages = message_mutants(name)
    counts: dict[str, int] = {}
    for status in found.values():
        counts[status] = counts.get(status, 0) + 1
    undetected = {m for m, s in found.items() if s in UNDETECTED}
    equivalent_ = {m for m in eq if m in undetected}
    stale = sorted(m for m in eq if m not in undetected)
    unexplained = sorted(undetected - equivalent_)
    detected = len(found) - len(undetected)
    scored = len(found) - len(equivalent_)
    plain = [m for m in found if m not in equivalent_ and m not in messages]
    plain_detected = sum(1 for m in plain if m not in undetected)
    checked = [m for m, st in found.items() if st != "not checked" and m not in equivalent_]
    by_class: dict[str, int] = {}
    for m in equivalent_:
        by_class[eq[m]] = by_class.get(eq[m], 0) + 1
    summary = {
        "group": name, "mutants": len(found), "counts": counts, "detected": detected,
        "equivalent": len(equivalent_), "equivalent_by_class": by_class,
        "message_mutants": len(messages & set(found)),
        "message_survivors": len(messages & set(unexplained)),
        "score": detected / scored if scored else None,
        # Over the mutants that have a verdict only (a run stopped early leaves "not checked").
        "score_of_checked": (sum(1 for m in checked if found[m] in DETECTED) / len(checked)
                             if checked else None),
        "score_without_messages": plain_detected / len(plain) if plain else None,
        "unexplained_survivors": unexplained, "stale_equivalents": stale, "wall_s": wall_s,
    }

    def pct(x: float | None) -> str:
        return "n/a" if x is None else f"{100 * x:.1f} %"

    print(f"[{name}] {len(found)} mutants: " + ", ".join(f"{k} {v}" for k, v in
                                                        sorted(counts.items()))
          + f"; equivalent {len(equivalent_)}; score {pct(summary['score'])} of the "
          f"non-equivalent, {pct(summary['score_without_messages'])} without message-text "
          f"mutants ({summary['message_survivors']} of {summary['message_mutants']} survive)"
          + (f"; {pct(summary['score_of_checked'])} of the checked non-equivalent"
             if counts.get("not checked") else "")
          + (f"; wall {wall_s:.0f} s" if wall_s is not None else ""))
    for m in unexplained:
        print(f"    survivor: {m} ({found[m]}{', message' if m in messages else ''})")
    for m in stale:
        print(f"    listed as equivalent but {found.get(m, 'unknown')}: {m}")
    return summary


def _mutmut_run(work: Path, jobs: int, mutants: list[str]) -> int:
    """``mutmut run`` in ``work`` (only ``mutants`` if given: mutmut re-tests named ones)."""
    # Tests that start `python -m pusupu.cli` import the mutated copy too.
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", PYTHONPATH=str(work / "mutants-src"))
    mutmut = Path(sys.executable).with_name("mutmut")
    return subprocess.call([str(mutmut), "run", "--max-children", str(jobs), *mutants],
                           cwd=work, env=env)


def rerun(name: str, jobs: int, mutants: list[str]) -> int:
    """Re-test ``mutants`` of group ``name`` (default: its survivors) after new tests."""
    work = prepare(name, fresh=False)
    if not mutants:
        found = outcomes(name)
        listed = equivalent()
        mutants = sorted(m for m, s in found.items() if s == "survived" and m not in listed)
    if not mutants:
        print(f"[{name}] no survivors to re-test")
        return 0
    code = _mutmut_run(work, jobs, mutants)
    if code != 0:
        print(f"[{name}] mutmut exited with {code}", file=sys.stderr)
        return code
    summary = summarise(name, None)
    return 0 if not summary["unexplained_survivors"] else 1


def run(names: list[str], fresh: bool, jobs: int, report_only: bool) -> int:
    """Run (or only report) the groups; write build/mutation/GROUP/summary.json.

    A run resumes: mutants with a verdict keep it (``rerun`` re-tests survivors); the wall
    time in the summary is that of the last call.
    """
    results = []
    for name in names:
        work = WORK / name
        wall = None
        if not report_only:
            work = prepare(name, fresh)
            t0 = time.perf_counter()
            code = _mutmut_run(work, jobs, [])
            wall = time.perf_counter() - t0
            if code != 0:
                print(f"[{name}] mutmut exited with {code}", file=sys.stderr)
                return code
        elif (work / "summary.json").exists():
            wall = json.loads((work / "summary.json").read_text()).get("wall_s")
        summary = summarise(name, wall)
        if not report_only:
            (work / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        results.append(summary)
    return 0 if all(not s["unexplained_survivors"] for s in results) else 1


def show(names: list[str]) -> int:
    """Print the diff of every unexplained survivor of the groups (``mutmut show``)."""
    mutmut = Path(sys.executable).with_name("mutmut")
    for name in names:
        found = outcomes(name)
        listed = equivalent()
        messages = message_mutants(name)
        for m in sorted(k for k, s in found.items()
                        if s in ("survived", "no tests") and k not in listed):
            text = subprocess.run([str(mutmut), "show", m], cwd=WORK / name, text=True,
                                  capture_output=True).stdout
            lines = [ln for ln in text.splitlines()
                     if ln[:1] in "-+" and not ln.startswith(("---", "+++"))]
            kind = ", message" if m in messages else ""
            print(f"{m} ({found[m]}{kind})\n" + "\n".join(lines))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("requirements", help="print the mutation venv's packages")
    r = sub.add_parser("run", help="run mutmut on groups and score them")
    r.add_argument("groups", nargs="*", metavar="GROUP",
                   help=f"groups to run (default: all of {', '.join(GROUPS)})")
    r.add_argument("--fresh", action="store_true", help="discard earlier results of the groups")
    r.add_argument("--jobs", type=int, default=1, help="mutants tested at once (default 1)")
    r.add_argument("--report", action="store_true", help="only print the last runs' scores")
    r.add_argument("--show", action="store_true",
                   help="print the diff of each unexplained survivor of the last runs")
    rr = sub.add_parser("rerun", help="re-test a group's survivors (or the named mutants)")
    rr.add_argument("group", choices=list(GROUPS))
    rr.add_argument("mutants", nargs="*", metavar="MUTANT",
                    help="mutant names (default: the group's unexplained survivors)")
    rr.add_argument("--jobs", type=int, default=1, help="mutants tested at once (default 1)")
    args = parser.parse_args(argv)
    if args.command == "rerun":
        return rerun(args.group, args.jobs, list(args.mutants))
    if args.command == "requirements":
        print("\n".join(requirements()))
        return 0
    unknown = [g for g in args.groups if g not in GROUPS]
    if unknown:
        parser.error(f"unknown group(s) {unknown}; choose from {', '.join(GROUPS)}")
    if args.show:
        return show(list(args.groups) or list(GROUPS))
    return run(list(args.groups) or list(GROUPS), args.fresh, args.jobs, args.report)


if __name__ == "__main__":
    sys.exit(main())
