"""Where the paper's claim holds: both Table 1 controllers over readings, sensors and plants.

The paper's central claim (Table 1) is that the PI with the T–S model in the feedback beats the
force-feedback PI in all six branches. One claim point runs both controllers on the same
scenario (the same settings, plant and desired path; :func:`claim_point`) and reports E_T,
E_P, Q_P, the winner per branch and the internal/common parts of both errors
(:func:`claim_columns`). A map is a grid of such points over the readings of Fig. 4 and the
realism options (:data:`CLAIM_SLICE` is the small fixed slice ``pusupu reproduce`` runs;
``examples/claim_map.toml`` is the full map on the Dask sweep, ``evaluate = "claim"``), and
:func:`claim_conclusion` states, from the data alone, where fuzzy-PI wins.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..description.robot import Robot
from ..errors import DivergenceError
from ..identification import TSFuzzyModel
from ..simulation import (
    Comparison,
    ScenarioFailure,
    SimulationResult,
    SimulationSettings,
    compare,
    simulate,
    simulate_many,
)
from ..simulation.scenario import Feedback
from ..simulation.settings import as_settings
from ..simulation.signature import REGRESSOR_UNITS, REGRESSORS, WINDOWS, ErrorSignature

#: The error-signature vectors of each controller (:mod:`pusupu.simulation.signature`):
#: E per time window, then the error regression's coefficients, with their units.
SIGNATURE_VECTORS = {**{f"E_{w}": "N" for w in WINDOWS}, **REGRESSOR_UNITS}
#: Claim-point columns per name: a vector name expands to its six branches (name1..name6).
CLAIM_VECTORS = ("E_T", "E_P", "Q_P", "gain", "fuzzy_better", "E_T_internal", "E_T_common",
                 "E_P_internal", "E_P_common",
                 *(f"{c}_{n}" for c in "TP" for n in SIGNATURE_VECTORS))
#: Scalar claim-point columns.
CLAIM_SCALARS = ("fuzzy_wins", "mean_gain", "E_T_mean", "E_P_mean", "internal_T", "internal_P",
                 "slider_error_T", "slider_error_P", "peak_internal_T", "peak_internal_P")
#: Unit of each claim column name.
CLAIM_UNITS = {"E_T": "N", "E_P": "N", "Q_P": "-", "gain": "-", "fuzzy_better": "-",
               "E_T_internal": "N", "E_T_common": "N", "E_P_internal": "N", "E_P_common": "N",
               "fuzzy_wins": "-", "mean_gain": "-", "E_T_mean": "N", "E_P_mean": "N",
               "internal_T": "N", "internal_P": "N", "slider_error_T": "m",
               "slider_error_P": "m", "peak_internal_T": "N", "peak_internal_P": "N",
               **{f"{c}_{n}": u for c in "TP" for n, u in SIGNATURE_VECTORS.items()}}
#: The two runs of a claim point, in the order they run (and the first failure is reported).
CLAIM_CONTROLLERS = ("fuzzy-pi", "force-pi")
#: The claim columns a SPEC keeps unless it names others.
DEFAULT_CLAIM_METRICS = ("fuzzy_wins", "mean_gain", "E_T", "E_P")

#: The small fixed slice of the claim map that ``pusupu reproduce`` runs (a subset of
#: ``examples/claim_map.toml``'s values), SPEC order: 2 x 2 x 2 x 2 x 2 = 32 points.
CLAIM_SLICE: dict[str, tuple[Any, ...]] = {
    "reading": ("model-feedback", "model-reference"),
    "force_entry": ("feedforward", "current"),
    "speed_scale": (1.0, 3.0),
    "sensor_bias": (0.0, 5.0),
    "friction_coulomb": (0.0, 30.0),
}


#: The plant of the slice ``pusupu reproduce`` runs (``SimulationSettings.plant``): the
#: minimal-coordinate plant, about a quarter of the Pinocchio plant's step. On the slice its
#: conclusion is the Pinocchio plant's word for word, the same branches won at every point, E
#: within 0.01 N (measured 2026-12-24; ``tests/test_claim.py`` checks a smaller slice).
CLAIM_SLICE_PLANT = "minimal"


def claim_metric_names() -> dict[str, tuple[str, ...]]:
    """Claim column name -> its table columns (E_T -> E_T1..E_T6, fuzzy_wins -> itself)."""
    out = {n: tuple(f"{n}{i}" for i in range(1, 7)) for n in CLAIM_VECTORS}
    out.update({n: (n,) for n in CLAIM_SCALARS})
    return out


def _signature_columns(tag: str, sig: ErrorSignature | None) -> tuple[dict, dict]:
    """The signature vectors and scalars of one controller (NaN without a signature)."""
    nan6 = np.full(6, math.nan)
    if sig is None:
        return ({f"{tag}_{n}": nan6 for n in SIGNATURE_VECTORS},
                {f"slider_error_{tag}": math.nan, f"peak_internal_{tag}": math.nan})
    vec = {f"{tag}_E_{w}": sig.E_windows[k] for k, w in enumerate(WINDOWS)}
    vec.update({f"{tag}_{r}": sig.coefficients[:, k] for k, r in enumerate(REGRESSORS)})
    return vec, {f"slider_error_{tag}": sig.max_position_error,
                 f"peak_internal_{tag}": sig.peak_internal_force}


def claim_columns(cmp: Comparison) -> dict[str, float]:
    """Every claim column of one comparison (fuzzy_better as 1.0 / 0.0; NaN where undefined)."""
    vectors = {"E_T": cmp.E_T, "E_P": cmp.E_P, "Q_P": cmp.Q_P, "gain": cmp.signed_improvement,
               "fuzzy_better": cmp.fuzzy_better.astype(float), "E_T_internal": cmp.E_T_internal,
               "E_T_common": cmp.E_T_common, "E_P_internal": cmp.E_P_internal,
               "E_P_common": cmp.E_P_common}
    scalars: dict[str, float] = {}
    for tag, sig in (("T", cmp.signature_T), ("P", cmp.signature_P)):
        vec, sca = _signature_columns(tag, sig)
        vectors.update(vec)
        scalars.update(sca)
    out = {f"{n}{i + 1}": float(v[i]) for n, v in vectors.items() for i in range(6)}
    out.update(fuzzy_wins=float(cmp.fuzzy_better.sum()),
               mean_gain=float(np.mean(cmp.signed_improvement)),
               E_T_mean=float(cmp.E_T.mean()), E_P_mean=float(cmp.E_P.mean()),
               internal_T=cmp.internal_T, internal_P=cmp.internal_P, **scalars)
    return out


def claim_point(robot: Robot, settings: SimulationSettings | None = None, *,
                plant_robot: Robot | None = None,
                branch6_model: Feedback | TSFuzzyModel | None = None,
                engine: str | None = None) -> Comparison:
    """Fuzzy-PI and force-PI on one scenario: our Table 1 there, with its decomposition.

    Args:
        robot: The robot the controllers, theory and models use.
        settings: The scenario (its ``controller`` is overridden; ``reading`` applies to the
            fuzzy-PI run).
        plant_robot: The plant's robot when it differs (a mass error); ``None``: ``robot``.
        branch6_model: The fuzzy-PI's feedback model (``None``: the default T–S fit).
        engine: Closed-loop engine (``None``: the default for the settings' plant).

    Raises:
        DivergenceError: Either run diverged (the message names the controller).
    """
    s = as_settings(settings)
    runs = {}
    for c in CLAIM_CONTROLLERS:
        try:
            runs[c] = simulate(robot, dataclasses.replace(s, controller=c),
                               branch6_model if c == "fuzzy-pi" else None,
                               plant_robot=plant_robot, engine=engine)
        except DivergenceError as exc:
            raise DivergenceError(f"{c}: {exc}", time=exc.time, quantity=exc.quantity,
                                  partial=exc.partial) from exc
    return compare(runs["fuzzy-pi"], runs["force-pi"])


@dataclass(frozen=True)
class ClaimRow:
    """One point of a claim map.

    Attributes:
        values: The varied settings' values, as (name, value) pairs in axis order.
        columns: :func:`claim_columns` of the point (empty when it failed).
        error: Why the point has no columns ("" when it has).
    """

    values: tuple[tuple[str, Any], ...]
    columns: Mapping[str, float]
    error: str = ""

    @property
    def ok(self) -> bool:
        """Whether both runs completed."""
        return not self.error


def _describe(name: str, values: Sequence[Any]) -> str:
    shown = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in values)
    return f"{name} = {shown}" if len(values) == 1 else f"{name} in {{{shown}}}"


def claim_conclusion(rows: Sequence[ClaimRow], axes: Mapping[str, Sequence[Any]]) -> list[str]:
    """Sentences about where fuzzy-PI wins, computed from the rows alone.

    "Only when" lists the necessary conditions: the axis values shared by every point where
    fuzzy-PI wins all six branches (an axis whose every value appears there is no condition);
    the sentence then says in how many of the points meeting them it wins.

    Args:
        rows: The map's points.
        axes: The varied settings and their values, in order.
    """
    good = [r for r in rows if r.ok]
    n = len(good)
    out: list[str] = []
    if not n:
        return ["No point of the map completed."]
    failed = len(rows) - n
    wins = [r for r in good if r.columns["fuzzy_wins"] == 6]
    some = [r for r in good if r.columns["fuzzy_wins"] >= 1]
    meets: list[ClaimRow] = []
    if not wins:
        out.append(f"Fuzzy-PI wins in all six branches in none of the {n} points; it wins in "
                   f"at least one branch in {len(some)}.")
    else:
        conditions = []
        for name, values in axes.items():
            seen = [v for v in values if any(dict(r.values)[name] == v for r in wins)]
            if len(seen) < len(values):
                conditions.append((name, seen))
        meets = [r for r in good if all(dict(r.values)[k] in vs for k, vs in conditions)]
        if conditions:
            cond = " and ".join(_describe(k, vs) for k, vs in conditions)
            out.append(f"Fuzzy-PI wins in all six branches in {len(wins)} of the {n} points, "
                       f"only when {cond}; it does in {len(wins)} of the {len(meets)} points "
                       f"that meet this.")
        else:
            out.append(f"Fuzzy-PI wins in all six branches in {len(wins)} of the {n} points, "
                       f"with every value of every axis among them.")
    cell = _largest_winning_cell(good, axes) if wins else None
    if cell is not None and not (cell[1] == len(wins) == len(meets)):  # else said above
        values, count = cell
        others = len(wins) - count
        cond = " and ".join(_describe(k, [v]) for k, v in values)
        out.append(f"It wins in all six branches at every one of the {count} points with "
                   f"{cond}" + (f", and at {others} other point(s)." if others else "."))
    best = max(good, key=lambda r: r.columns["mean_gain"])
    worst = min(good, key=lambda r: r.columns["mean_gain"])
    label = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                      for k, v in best.values)
    out.append(f"Its largest mean improvement (E_P - E_T) / E_P over the six branches is "
               f"{100 * best.columns['mean_gain']:+.0f} % ({label}; E_T "
               f"{best.columns['E_T_mean']:.2f} N, E_P {best.columns['E_P_mean']:.2f} N); the "
               f"smallest {100 * worst.columns['mean_gain']:+.0f} %.")
    for name, values in axes.items():
        parts = []
        for v in values:
            sel = [r for r in good if dict(r.values)[name] == v]
            if sel:
                wins_v = sum(r.columns["fuzzy_wins"] == 6 for r in sel)
                gain = float(np.median([r.columns["mean_gain"] for r in sel]))
                shown = f"{v:g}" if isinstance(v, float) else str(v)
                parts.append(f"{shown}: {wins_v}/{len(sel)} six-branch wins, median gain "
                             f"{100 * gain:+.0f} %")
        out.append(f"By {name}: " + "; ".join(parts) + ".")
    if failed:
        out.append(f"{failed} point(s) did not complete (a run diverged) and are left out.")
    return out


#: Most axes fixed by the winning cell :func:`claim_conclusion` looks for.
MAX_CELL_AXES = 4


def _largest_winning_cell(rows: Sequence[ClaimRow], axes: Mapping[str, Sequence[Any]]
                          ) -> tuple[tuple[tuple[str, Any], ...], int] | None:
    """The values of at most :data:`MAX_CELL_AXES` axes at which every point wins 6/6.

    The one holding the most points (ties: fewer axes, then axis order); ``None`` when no
    such cell has two points or more (a single point is no pattern).
    """
    names = list(axes)
    best: tuple[tuple[tuple[str, Any], ...], int] | None = None
    for size in range(1, min(MAX_CELL_AXES, len(names)) + 1):
        for subset in itertools.combinations(names, size):
            total: dict[tuple, int] = {}
            won: dict[tuple, int] = {}
            for r in rows:
                v = dict(r.values)
                key = tuple(v[n] for n in subset)
                total[key] = total.get(key, 0) + 1
                won[key] = won.get(key, 0) + (r.columns["fuzzy_wins"] == 6)
            for key, n in total.items():
                if won[key] == n and n >= 2 and (best is None or n > best[1]):
                    best = (tuple(zip(subset, key, strict=True)), n)
    return best


@dataclass(frozen=True, eq=False)
class ClaimMapStudy:
    """A claim map computed in-process.

    Attributes:
        axes: The varied settings and their values, in order.
        base: The settings every point starts from.
        rows: One row per grid point (the last axis varies fastest).
        wall_s: Wall time of the whole map [s].
    """

    axes: dict[str, tuple[Any, ...]]
    base: SimulationSettings
    rows: tuple[ClaimRow, ...]
    wall_s: float

    def conclusion(self) -> list[str]:
        """:func:`claim_conclusion` of this map."""
        return claim_conclusion(self.rows, self.axes)

    def grid(self, value: str = "fuzzy_wins") -> np.ndarray:
        """``value`` of every row as an array of the axes' shape (NaN where a point failed)."""
        shape = tuple(len(v) for v in self.axes.values())
        return np.array([r.columns.get(value, math.nan) if r.ok else math.nan
                         for r in self.rows]).reshape(shape)

    def table(self) -> str:
        """Markdown table: one row per point, the axes, the wins, E_T and E_P means, gain."""
        names = list(self.axes)
        head = "| " + " | ".join(names) + " | fuzzy wins | E_T mean [N] | E_P mean [N] | " \
            "mean gain [%] |"
        lines = [head, "|" + "---|" * (len(names) + 4)]
        for r in self.rows:
            vals = [f"{v:g}" if isinstance(v, float) else str(v) for _, v in r.values]
            if r.ok:
                c = r.columns
                vals += [f"{c['fuzzy_wins']:.0f}/6", f"{c['E_T_mean']:.2f}",
                         f"{c['E_P_mean']:.2f}", f"{100 * c['mean_gain']:+.0f}"]
            else:
                vals += ["failed", "", "", ""]
            lines.append("| " + " | ".join(vals) + " |")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-friendly dict (every column of every point, and the conclusion)."""
        return {"axes": {k: list(v) for k, v in self.axes.items()},
                "base_settings": self.base.to_dict(),
                "points": [{"values": dict(r.values), "columns": dict(r.columns),
                            "error": r.error} for r in self.rows],
                "conclusion": self.conclusion(), "wall_s": self.wall_s}


def claim_map_study(robot: Robot, axes: Mapping[str, Sequence[Any]] | None = None,
                    base: SimulationSettings | None = None, *,
                    engine: str | None = None, threads: int | None = None) -> ClaimMapStudy:
    """Run a claim map in-process (no Dask): both controllers at every grid point.

    Every run of the map goes to one :func:`~pusupu.simulation.simulate_many` call (the
    same numbers as :func:`claim_point` point by point, on ``threads`` threads).

    Args:
        robot: The robot (its default T–S model is the fuzzy-PI's feedback, fitted once).
        axes: Settings names and their values (default :data:`CLAIM_SLICE`); the grid is
            their Cartesian product, the last axis fastest.
        base: The settings every point starts from (default: the defaults).
        engine: Closed-loop engine (``None``: the default for the settings' plant).
        threads: Simulation threads (``None``: the CPU count).

    Returns:
        The map; a point where a run diverged is a row with its error (the fuzzy-PI run's
        when both did, as :func:`claim_point` words it).

    Raises:
        SettingError: A grid value the settings refuse.
        PusupuError: A run failed other than by diverging (the first such, in grid order).
    """
    grid = {k: tuple(v) for k, v in (CLAIM_SLICE if axes is None else axes).items()}
    b = as_settings(base, "base")
    t0 = time.perf_counter()
    points = [tuple(zip(grid, combo, strict=True)) for combo in itertools.product(*grid.values())]
    runs = [dataclasses.replace(b, **dict(values), controller=c)
            for values in points for c in CLAIM_CONTROLLERS]
    entries = simulate_many(robot, runs, engine=engine, threads=threads)
    rows = []
    for i, values in enumerate(points):
        pair = entries[len(CLAIM_CONTROLLERS) * i:len(CLAIM_CONTROLLERS) * (i + 1)]
        errors = []
        for c, entry in zip(CLAIM_CONTROLLERS, pair, strict=True):
            if isinstance(entry, ScenarioFailure):
                if not isinstance(entry.error, DivergenceError):
                    raise entry.error
                errors.append(f"{c}: {entry.error}")
        fuzzy, force = pair
        if errors:
            rows.append(ClaimRow(values=values, columns={}, error=errors[0]))
        elif isinstance(fuzzy, SimulationResult) and isinstance(force, SimulationResult):
            rows.append(ClaimRow(values=values, columns=claim_columns(compare(fuzzy, force))))
    return ClaimMapStudy(axes=grid, base=b, rows=tuple(rows), wall_s=time.perf_counter() - t0)
