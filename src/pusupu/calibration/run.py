r"""Run a calibration: every family's search, profiles and best settings file; the control.

Each evaluation is a claim point (:class:`~pusupu.sweep.ClaimPoint`: fuzzy-PI and force-PI on
one scenario) per assembly-error seed, keyed by everything it runs with and kept in the output
folder's point store as it finishes: an interrupted calibration resumes where it stopped, and
since the search is deterministic (:mod:`pusupu.calibration.search`) a rerun asks for the same
points and computes none of those stored. Points run on ``dask.distributed`` (a local cluster of
``workers`` processes or a ``scheduler``), started only when some point is missing; ``serial``
runs them in this process instead (tests, tiny specs).

Output folder: ``calibration.json``, ``calibration.md`` (the table), ``settings/<family>.toml``
(each best point, for ``pusupu compare --settings``), ``calibration.png`` and ``points/``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..description.params import RobotParams, load_params
from ..description.robot import Robot
from ..description.urdf import robot_fingerprint
from ..errors import InputError
from ..identification import DEFAULT_PARTITIONS
from ..io import atomic_write_text, dumps
from ..simulation import SimulationSettings
from ..simulation.settings_file import write_settings_file
from ..sweep import (
    ClaimPoint,
    PointResult,
    PointStore,
    RobotVariation,
    compute_points,
    dask_client,
    point_key,
    run_claim_point,
)
from .hypotheses import ASSEMBLY_SIZE, Parameter
from .objective import average_columns, distance
from .result import CalibrationResult, ControlRow, FamilyFit, Profile
from .search import family_seed, profile_coordinates, search
from .spec import CalibrationSpec, Family, load_calibration_spec

#: The positive control's conditions: name -> (settings, position-loop gain [1/s] or None).
#: Each gives the pose information the branch-6 force loop lacks (docs/calibration.md).
CONTROL_CONDITIONS: dict[str, tuple[dict[str, Any], float | None]] = {
    "platform wrench (50 N lateral, 5 N m yaw)": ({"wrench": (50.0, 0.0, 0.0, 0.0, 0.0, 5.0)},
                                                  None),
    "compliant ball screws": ({"compliance": True}, None),
    "low position gain (3 1/s)": ({}, 3.0),
    "all three": ({"wrench": (50.0, 0.0, 0.0, 0.0, 0.0, 5.0), "compliance": True}, 3.0),
}


class _Points:
    """Claim points of one calibration: built, looked up in the store, computed when missing."""

    def __init__(self, params: RobotParams, store: PointStore, workers: int | None,
                 scheduler: str | None, serial: bool, progress: bool):
        self.params = params
        self.fingerprint = robot_fingerprint(Robot.from_params(params))
        self.store = store
        self._how = (workers, scheduler, serial, progress)
        self._stack = contextlib.ExitStack()
        self._client: Any = None
        self.computed = 0
        self.reused = 0
        c = params.controller
        self._variation = RobotVariation(force_kp=c.force_kp, force_ki=c.force_ki,
                                         position_kp=c.position_kp,
                                         ts_partitions=tuple(DEFAULT_PARTITIONS))

    def point(self, settings: SimulationSettings, position_kp: float | None = None
              ) -> ClaimPoint:
        v = self._variation if position_kp is None else dataclasses.replace(
            self._variation, position_kp=position_kp)
        p = ClaimPoint(index=0, values=(), draw=None, settings=settings, variation=v,
                       params=self.params, robot_fingerprint=self.fingerprint)
        return dataclasses.replace(p, key=point_key(p))

    def results(self, points: Sequence[ClaimPoint]) -> list[PointResult]:
        """The result of each point (stored, else computed now, in parallel)."""
        unique = list({p.key: p for p in points}.values())
        found = self.store.get_many((p.key for p in unique), quarantine=True)
        todo = [p for p in unique if p.key not in found]
        self.reused += len(unique) - len(todo)
        workers, scheduler, serial, progress = self._how
        if todo and serial:
            for p in todo:
                r = run_claim_point(p)
                self.store.put(r)
                found[p.key] = r
        elif todo:
            if self._client is None:
                self._client = self._stack.enter_context(dask_client(workers, scheduler))
            new, failures = compute_points(self._client, todo, self.store, progress=progress)
            found.update(new)
            for key, why in failures.items():  # a task that failed outside the simulation
                found[key] = PointResult(key=key, stable=False, error_type="TaskError",
                                         error=why)
        self.computed += len(todo)
        return [found[p.key] for p in points]

    def close(self) -> None:
        self._stack.close()


#: Most times the profiles are redrawn through a better point they found.
PROFILE_PASSES = 3


def _settings(family: Family, values: dict[str, float], seed: int) -> SimulationSettings:
    kw: dict[str, Any] = dict(family.fixed)
    for name, v in values.items():
        kw[name] = (v, seed) if name == ASSEMBLY_SIZE else v
    return SimulationSettings(**kw)


def _values(params: Sequence[Parameter], u: np.ndarray) -> dict[str, float]:
    return {p.name: p.value(float(x)) for p, x in zip(params, u, strict=True)}


def _seeds(family: Family, spec: CalibrationSpec) -> tuple[int, ...]:
    return spec.seeds if any(p.name == ASSEMBLY_SIZE for p in family.parameters) else (0,)


def sub_family_starts(family: Family, fitted: Sequence[tuple[Family, FamilyFit]]
                      ) -> np.ndarray:
    """The unit-cube points (m, d) of ``family`` at the best point of each sub-family.

    A fitted family is a sub-family when its parameters are some of ``family``'s and its fixed
    settings are ``family``'s too; the point takes its best values and holds ``family``'s other
    parameters at their neutral values (the settings' defaults: a scale of 1, a bias, share or
    delay of 0), which must lie within their bounds (else that sub-family gives no point).
    """
    from ..schema import SETTINGS

    names = [p.name for p in family.parameters]
    starts = []
    for sub, fit in fitted:
        inside = all(p.name in names for p in sub.parameters)
        same_fixed = all(family.fixed.get(k) == v for k, v in sub.fixed.items())
        if not inside or not same_fixed or len(sub.parameters) == len(names):
            continue
        u = []
        for p in family.parameters:
            v = (fit.best[p.name] if p.name in fit.best
                 else 0.0 if p.name == ASSEMBLY_SIZE else float(SETTINGS[p.name].default))
            u.append(p.coordinate(v) if (p.low <= v <= p.high and (v > 0 or not p.log))
                     else np.nan)
        if all(np.isfinite(u)):
            starts.append(u)
    return np.array(starts, dtype=float).reshape(-1, len(names))


def _fit(family: Family, spec: CalibrationSpec, pts: _Points, out_dir: Path,
         start: np.ndarray | None = None) -> FamilyFit:
    seeds = _seeds(family, spec)
    failed = 0

    def evaluate(u: np.ndarray) -> np.ndarray:
        nonlocal failed
        rows = [[pts.point(_settings(family, _values(family.parameters, x), s)) for s in seeds]
                for x in u]
        flat = pts.results([p for row in rows for p in row])
        out = np.empty(len(rows))
        for i in range(len(rows)):
            res = flat[i * len(seeds):(i + 1) * len(seeds)]
            if not all(r.stable for r in res):
                failed += 1
                out[i] = np.inf
                continue
            out[i] = distance(average_columns([r.metrics for r in res]),
                              spec.slider_error_bound).objective
        return out

    d = len(family.parameters)
    trace = search(evaluate, d, spec.initial, spec.rounds, spec.per_round,
                   family_seed(spec.seed, family.name), start)
    if not np.isfinite(trace.objective[trace.best]):
        raise InputError(f"calibration {family.name}: every one of its {trace.u.shape[0]} "
                         f"points diverged; narrow its [bounds]")
    best_u, best_f = trace.u[trace.best], float(trace.objective[trace.best])
    evaluations = int(trace.u.shape[0])
    profiles: list[Profile] = []
    # A profile point better than the best becomes the best, and the profiles are redrawn
    # through it (at most PROFILE_PASSES times, so that a row's profiles pass through its best
    # point unless the passes ran out).
    for _ in range(PROFILE_PASSES if spec.profile_points else 0):
        profiles, better = [], None
        for j, p in enumerate(family.parameters):
            u = profile_coordinates(best_u, j, spec.profile_points)
            f = evaluate(u)
            evaluations += len(u)
            profiles.append(Profile(p.name, np.array([p.value(x) for x in u[:, j]]), f,
                                    best_f))
            k = int(np.argmin(f))
            if f[k] < best_f and (better is None or f[k] < better[1]):
                better = (u[k], float(f[k]))
        if better is None:
            break
        best_u, best_f = better
    best = _values(family.parameters, best_u)
    res = pts.results([pts.point(_settings(family, best, s)) for s in seeds])
    dist = distance(average_columns([r.metrics for r in res]), spec.slider_error_bound)
    profiles = [dataclasses.replace(p, best_objective=dist.objective) for p in profiles]
    folder = out_dir / "settings"
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for s in seeds:  # one file per seed: the row's E is their mean
        path = folder / (f"{family.name}.toml" if len(seeds) == 1
                         else f"{family.name}.seed{s}.toml")
        comment = (f"calibration {spec.name}: best point of {family.name} ({family.title}),\n"
                   f"residual {dist.residual:.6g}; re-run: pusupu compare --settings "
                   f"{path.name}")
        if len(seeds) > 1:
            comment += f"\n(the row's E is the mean over assembly-error seeds {list(seeds)})"
        write_settings_file(_settings(family, best, s), path, comment, only_changed=True)
        files.append(str(path))
    return FamilyFit(name=family.name, title=family.title, best=best, distance=dist,
                     profiles=tuple(profiles), evaluations=evaluations,
                     failed=failed, settings_files=tuple(files))


def _control(spec: CalibrationSpec, pts: _Points) -> tuple[ControlRow, ...]:
    points = [pts.point(SimulationSettings(**{**spec.fixed, **s}), kp)
              for s, kp in CONTROL_CONDITIONS.values()]
    rows = []
    for name, r in zip(CONTROL_CONDITIONS, pts.results(points), strict=True):
        m = r.metrics
        et = np.array([m.get(f"E_T{i}", np.nan) for i in range(1, 7)])
        ep = np.array([m.get(f"E_P{i}", np.nan) for i in range(1, 7)])
        rows.append(ControlRow(name=name, fuzzy_wins=int(np.sum(et < ep)) if r.stable else 0,
                               mean_gain=float(np.mean((ep - et) / ep)) if r.stable
                               else float("nan"), E_T=et, E_P=ep,
                               error="" if r.stable else f"{r.error_type}: {r.error}"))
    return tuple(rows)


def default_out_dir(spec_path: str | Path, spec: CalibrationSpec) -> Path:
    """``[calibration] out``, else ``<SPEC stem>-calibration`` beside the SPEC."""
    if spec.out is not None:
        return Path(spec.out)
    p = Path(spec_path)
    return p.with_name(f"{p.stem}-calibration")


def run_calibration(spec_path: str | Path, workers: int | None = None,
                    scheduler: str | None = None, out: str | Path | None = None, *,
                    serial: bool = False, progress: bool = True,
                    figure: bool = True) -> CalibrationResult:
    """Run (or resume) the calibration of a SPEC file (module doc).

    Args:
        spec_path: The SPEC TOML file (:mod:`pusupu.calibration.spec`).
        workers: Worker processes of the local Dask cluster (default: the CPU count).
        scheduler: Address of a running Dask scheduler instead.
        out: Output folder (default: :func:`default_out_dir`).
        serial: Run the points in this process (no cluster).
        progress: Progress bars on stderr.
        figure: Draw ``calibration.png``.

    Raises:
        SpecError: A bad SPEC, before any run (the message names the key).
        InputError: Conflicting arguments, or a family whose every point diverged.
    """
    t0 = time.perf_counter()
    given = [n for n, v in (("workers", workers), ("scheduler", scheduler)) if v is not None]
    if len(given) > 1 or (serial and given):
        raise InputError(f"give at most one of workers, scheduler and serial (got "
                         f"{given + (['serial'] if serial else [])})")
    if workers is not None and workers < 1:
        raise InputError(f"workers: expected an integer >= 1, got {workers!r}")
    spec = load_calibration_spec(spec_path)
    params = load_params(spec.params_file)
    out_dir = Path(out) if out is not None else default_out_dir(spec_path, spec)
    out_dir.mkdir(parents=True, exist_ok=True)
    pts = _Points(params, PointStore(out_dir / "points"), workers, scheduler, serial, progress)
    try:
        done: list[tuple[Family, FamilyFit]] = []
        for f in spec.families:  # each starts also from its fitted sub-families' best points
            done.append((f, _fit(f, spec, pts, out_dir, sub_family_starts(f, done))))
        fits = tuple(fit for _, fit in done)
        control = _control(spec, pts) if spec.positive_control else ()
    finally:
        pts.close()
    result = CalibrationResult(name=spec.name, fits=fits, control=control, out_dir=out_dir,
                               computed=pts.computed, reused=pts.reused,
                               wall_s=time.perf_counter() - t0)
    atomic_write_text(out_dir / "calibration.json", dumps(result.to_dict()) + "\n")
    atomic_write_text(out_dir / "calibration.md", f"# {spec.name}: which explanation of "
                      f"Table 1 survives\n\n{result.table()}\n\n{result.conclusion()}\n\n"
                      f"## Each row's E per branch\n\n{result.branch_table()}\n\n"
                      f"## Positive control\n\n{result.control_table()}\n")
    if figure and fits:
        from .figure import calibration_figure

        calibration_figure(result, out_dir / "calibration.png")
    return result
