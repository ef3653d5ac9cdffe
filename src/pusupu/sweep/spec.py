r"""The sweep SPEC: a TOML file naming the varied parameters, the fixed settings and the outputs.

A SPEC has four tables (``docs/sweep.md`` has a full example):

* ``[sweep]``: ``name``, ``evaluate`` (``"simulation"``, the default: one closed-loop run per
  point; or ``"workspace"``: one design's workspace per point), ``controller`` (one variant or a
  list: a grid axis; simulations only), ``metrics`` (names from
  :class:`~pusupu.simulation.RunMetrics`, or of :data:`WORKSPACE_METRICS`), ``samples`` and
  ``seed`` (random draws), ``format`` (``"parquet"`` or ``"csv"``), ``out`` (output folder) and
  ``params`` (robot TOML), the paths relative to the SPEC file.
* ``[fixed]``: settings held constant, ``name = value``.
* ``[parameters.<name>]``: a varied parameter, as a grid (``values = [...]`` or
  ``start``/``stop``/``num``) or a seeded random draw (``distribution = "uniform"`` with ``low``
  and ``high``, or ``"normal"`` with ``mean``, ``std`` and optional truncation bounds ``low``,
  ``high``).
* ``[plot]`` (or several ``[[plot]]``): ``metric``, ``x`` and optionally ``y``.

In a simulation sweep every name is either a :class:`~pusupu.simulation.SimulationSettings`
field (its type, unit, domain and help read from its declaration in
:data:`pusupu.schema.SETTINGS`, the one the settings object and the command line use) or one of
the robot variations of :data:`ROBOT_PARAMETERS` (mass scales, controller gains, T–S
partition); in a workspace sweep, one of :data:`WORKSPACE_PARAMETERS` (geometry, limits, grid).
A bad SPEC raises :class:`SpecError` naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..description.params import read_text_file
from ..errors import InputError, SettingError
from ..options import SWEEP_EVALUATIONS, TABLE_FORMATS
from ..schema import SETTINGS, Option
from ..simulation import RunMetrics
from ..studies.claim_map import DEFAULT_CLAIM_METRICS, claim_metric_names

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DISTRIBUTIONS = ("uniform", "normal")
#: Metric columns that measure the machine, not the run (they differ between workers).
TIMING_METRICS = ("realtime_factor",)
#: Metrics kept when the SPEC names none.
DEFAULT_METRICS = ("E", "peak_internal_force", "max_position_error")
_POSE_NAMES = ("x", "y", "z", "alpha", "beta")
#: Most panels in one sweep figure (combinations of the grid parameters not on its axes).
MAX_PANELS = 12
#: Most points in one sweep (checked before the points are built).
MAX_POINTS = 100_000


class SpecError(InputError):
    """A sweep SPEC is malformed; the message names the file and the offending key.

    Attributes:
        source: The SPEC file (or the label given for in-memory data).
        key: The offending key, e.g. ``"[parameters.delay]"``.
    """

    def __init__(self, source: object, key: str, message: str):
        super().__init__(f"{source}: {key}: {message}")
        self.source = source
        self.key = key


@dataclass(frozen=True)
class ParameterInfo:
    """What a SPEC name means.

    Attributes:
        name: The SPEC name.
        kind: Value type: ``float``, ``int``, ``bool``, ``str`` or ``tuple``.
        unit: Unit of the value, e.g. ``"s"`` (``"-"`` when dimensionless).
        doc: One line for users.
        target: ``"settings"`` (a :class:`SimulationSettings` field) or ``"robot"`` (a variation
            of the robot or of its controllers).
        minimum: Smallest admissible value (numbers only), or ``None``.
        strict: Whether the minimum itself is excluded.
        choices: The admissible strings (``str`` only), or ``()`` for any.
        maximum: Largest admissible value (numbers only, excluded when ``strict``), or
            ``None``.
        option: The full declaration (:class:`~pusupu.schema.Option`) the value is checked
            with; ``None`` builds it from the fields above.
    """

    name: str
    kind: type
    unit: str
    doc: str
    target: str
    minimum: float | None = None
    strict: bool = False
    choices: tuple[str, ...] = ()
    maximum: float | None = None
    option: Option | None = None

    @classmethod
    def of_setting(cls, option: Option) -> ParameterInfo:
        """The SPEC parameter of a simulation setting's declaration."""
        return cls(option.name, option.kind, option.unit, option.help, "settings",
                   option.minimum, option.strict, option.choices, option.maximum, option)

    def declaration(self) -> Option:
        """The :class:`~pusupu.schema.Option` this parameter's values are checked with."""
        return self.option or Option(self.name, self.kind, unit=self.unit, help=self.doc,
                                     minimum=self.minimum, strict=self.strict,
                                     maximum=self.maximum, maximum_strict=self.strict,
                                     choices=self.choices)

    def coerce(self, value: Any) -> Any:
        """``value`` as this parameter's type, checked against its domain.

        TOML has no null, so an optional setting (``duration``) takes a value here.

        Raises:
            ValueError: Wrong type or out of the domain (the message says what is expected).
        """
        if value is None:
            raise ValueError("expected a value, got none")
        try:
            return self.declaration().check(value)
        except SettingError as exc:
            raise ValueError(exc.reason) from None


#: Variations of the robot and its controllers (not fields of SimulationSettings).
ROBOT_PARAMETERS: dict[str, ParameterInfo] = {p.name: p for p in (
    ParameterInfo("link_mass_scale", float, "-", "factor on the mass m_L of the six links",
                  "robot", 0.0, strict=True),
    ParameterInfo("platform_mass_scale", float, "-", "factor on the platform mass m_d",
                  "robot", 0.0, strict=True),
    ParameterInfo("force_kp", float, "-", "branch-6 force PI proportional gain K_P",
                  "robot", 0.0),
    ParameterInfo("force_ki", float, "1/s", "branch-6 force PI integral gain K_I",
                  "robot", 0.0),
    ParameterInfo("position_kp", float, "1/s", "position-loop gain K_p of branches 1-5",
                  "robot", 0.0, strict=True),
    ParameterInfo("ts_partition", int, "-", "fuzzy sets K on every pose input of the fuzzy-PI's "
                  "T-S model of F6 (K^5 rules)", "robot", 2.0),
)}

#: What a workspace sweep may vary: the design's geometry and limits (``[geometry]`` of the
#: robot parameters; NaN/absent keeps the nominal value) and the evaluation grid.
WORKSPACE_PARAMETERS: dict[str, ParameterInfo] = {p.name: p for p in (
    ParameterInfo("rail_radius", float, "m", "radius R_A of the slider U-joint centres",
                  "geometry", 0.0, strict=True),
    ParameterInfo("platform_radius", float, "m", "radius r of the platform hinges",
                  "geometry", 0.0, strict=True),
    ParameterInfo("link_length", float, "m", "length L of the six links", "geometry", 0.0,
                  strict=True),
    ParameterInfo("rail_offset_deg", float, "deg", "half-spread of each rail pair about "
                  "0/120/240 deg", "geometry", 0.0, strict=True, maximum=60.0),
    ParameterInfo("hinge_offset_deg", float, "deg", "half-spread of each hinge pair about "
                  "60/180/300 deg", "geometry", 0.0, strict=True, maximum=60.0),
    ParameterInfo("min_reach_margin", float, "m", "smallest admissible reach margin",
                  "geometry", 0.0),
    ParameterInfo("max_condition", float, "-", "bound on the length-consistent cond(J_H)",
                  "geometry", 1.0, strict=True),
    ParameterInfo("cells", int, "-", "cells per axis of the constant-orientation volume grid "
                  "(cells^3 poses; at most 100, about 2 GB)", "workspace", 4.0, maximum=100.0),
    ParameterInfo("accel", float, "m/s^2", "scaled acceleration of the peak-force map",
                  "workspace", 0.0),
)}

#: Columns of a workspace point (name -> unit); the first ones are the default metrics.
WORKSPACE_METRICS: dict[str, str] = {
    "volume_L": "L", "volume_cond10_L": "L", "cond_max": "-", "singularity_distance_min": "-",
    "parallel_distance_min": "-", "serial_distance_min": "-",
    "peak_force_max_N": "N", "cond_median": "-", "cond_min": "-", "home_cond": "-",
    "home_reach_margin_m": "m",
    "static_force_abs_max_N": "N", "internal_width_min_N": "N",
    "force_feasible_fraction": "-", "u_joint_angle_max_deg": "deg",
    "s_joint_angle_max_deg": "deg", "valid_poses": "-", "x_min": "m", "x_max": "m",
    "y_min": "m", "y_max": "m", "z_min": "m", "z_max": "m",
}
DEFAULT_WORKSPACE_METRICS = ("volume_L", "volume_cond10_L", "cond_max", "cond_median",
                             "singularity_distance_min", "peak_force_max_N", "home_cond")

def parameter_info(evaluate: str = "simulation") -> dict[str, ParameterInfo]:
    """Every name a SPEC may fix or vary: SimulationSettings fields and robot variations.

    A claim map (``evaluate = "claim"``) runs both Table 1 controllers at every point, so it
    takes every name but ``controller``.
    """
    out = {name: ParameterInfo.of_setting(option) for name, option in SETTINGS.items()
           if not (evaluate == "claim" and name == "controller")}
    out.update(ROBOT_PARAMETERS)
    return out


def metric_names(evaluate: str = "simulation") -> dict[str, tuple[str, ...]]:
    """Metric name -> the table columns it expands to (RunMetrics' E -> E1..E6, ...).

    Args:
        evaluate: ``"simulation"`` (RunMetrics fields), ``"workspace"``
            (:data:`WORKSPACE_METRICS`, one column each) or ``"claim"`` (the claim map's
            columns, :func:`pusupu.studies.claim_map.claim_metric_names`).
    """
    if evaluate == "workspace":
        return {m: (m,) for m in WORKSPACE_METRICS}
    if evaluate == "claim":
        return claim_metric_names()
    out: dict[str, tuple[str, ...]] = {}
    for f in dataclasses.fields(RunMetrics):
        if f.name in ("wall_s", "completed"):
            continue  # columns of every row anyway (wall_s, stable)
        if f.name in ("E", "max_force_error", "E_internal", "E_common"):
            out[f.name] = tuple(f"{f.name}{i}" for i in range(1, 7))
        elif f.name == "max_pose_error":
            out[f.name] = tuple(f"max_pose_error_{n}" for n in _POSE_NAMES)
        else:
            out[f.name] = (f.name,)
    return out


@dataclass(frozen=True)
class GridAxis:
    """A parameter taking each of a list of values.

    Attributes:
        name: Parameter name.
        values: The values, in order, without duplicates.
    """

    name: str
    values: tuple[Any, ...]


@dataclass(frozen=True)
class RandomAxis:
    """A parameter drawn at random, ``samples`` times, from a seeded generator.

    Attributes:
        name: Parameter name.
        distribution: ``"uniform"`` on [low, high] or ``"normal"`` (mean, std) truncated to
            [low, high] by rejection.
        low: Lower bound (``-inf`` for an untruncated normal), in the parameter's unit.
        high: Upper bound (``inf`` for an untruncated normal), in the parameter's unit.
        mean: Mean of the normal (``nan`` for uniform).
        std: Standard deviation of the normal (``nan`` for uniform).
    """

    name: str
    distribution: str
    low: float
    high: float
    mean: float = math.nan
    std: float = math.nan


@dataclass(frozen=True)
class PlotSpec:
    """One figure of a metric over one or two varied parameters.

    Attributes:
        metric: Table column to show, e.g. ``"E6"``.
        x: Parameter on the horizontal axis.
        y: Parameter on the vertical axis (a heat map), or ``None`` (a line plot).
    """

    metric: str
    x: str
    y: str | None = None


@dataclass(frozen=True)
class SweepSpec:
    """A parsed and validated SPEC.

    Attributes:
        source: The SPEC file (or a label for in-memory data), quoted in errors.
        name: Sweep name.
        axes: Varied parameters in SPEC order (the controller axis first when given in
            ``[sweep]``); grid axes form a Cartesian product, random axes one joint draw.
        fixed: Fixed settings as sorted (name, value) pairs.
        samples: Number of random draws (1 when there is no random axis).
        seed: Seed of the random draws.
        metrics: Table columns of the kept metrics (expanded: E1..E6, ...).
        plots: Figures to draw.
        table_format: ``"parquet"`` or ``"csv"``.
        out: Output folder from the SPEC (resolved against its folder), or ``None``.
        params_file: Robot parameter TOML (resolved), or ``None`` for the shipped one.
        text: The SPEC's text ("" for in-memory data), copied next to the results.
        evaluate: What a point evaluates, one of :data:`~pusupu.options.SWEEP_EVALUATIONS`.
    """

    source: str
    name: str
    axes: tuple[GridAxis | RandomAxis, ...]
    fixed: tuple[tuple[str, Any], ...]
    samples: int = 1
    seed: int = 0
    metrics: tuple[str, ...] = ()
    plots: tuple[PlotSpec, ...] = ()
    table_format: str = "parquet"
    out: Path | None = None
    params_file: Path | None = None
    text: str = ""
    evaluate: str = "simulation"

    @property
    def varied(self) -> tuple[str, ...]:
        """Names of the varied parameters, in order."""
        return tuple(a.name for a in self.axes)

    @property
    def has_random(self) -> bool:
        """Whether some parameter is drawn at random."""
        return any(isinstance(a, RandomAxis) for a in self.axes)

    @property
    def n_points(self) -> int:
        """Number of points: product of the grid sizes times the number of draws."""
        n = self.samples
        for a in self.axes:
            if isinstance(a, GridAxis):
                n *= len(a.values)
        return n


_TOP = ("sweep", "fixed", "parameters", "plot")
_SWEEP_KEYS = ("name", "evaluate", "controller", "metrics", "samples", "seed", "format", "out",
               "params")
_GRID_KEYS = ("values", "start", "stop", "num")
_RANDOM_KEYS = ("distribution", "low", "high", "mean", "std")


def read_spec_toml(path: str | Path) -> tuple[dict[str, Any], str]:
    """The TOML table and the text of a SPEC file (a sweep's or a calibration's).

    Raises:
        SpecError: Unreadable file or invalid TOML (with the parser's line).
    """
    p = Path(path)
    text = read_text_file(p, lambda message, f: SpecError(f, "file", message), "SPEC")
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(p, "file", f"not valid TOML ({exc})") from exc


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a SPEC file.

    Args:
        path: The TOML file.

    Returns:
        The validated spec (paths in it resolved against the file's folder).

    Raises:
        SpecError: Unreadable file, invalid TOML, or a bad key (named).
    """
    p = Path(path)
    data, text = read_spec_toml(p)
    return parse_spec(data, source=str(p), base_dir=p.parent, text=text, default_name=p.stem)


def _number(source: str, key: str, table: dict, name: str, info: ParameterInfo) -> float:
    try:
        return float(info.coerce(table[name])) if info.kind in (int, float) else math.nan
    except ValueError as exc:
        raise SpecError(source, key, f"{name}: {exc}") from None


def _coerce_all(source: str, key: str, info: ParameterInfo, raw: list) -> list:
    """Every grid value checked and converted by the parameter's rule; errors name the key."""
    values = []
    for v in raw:
        try:
            values.append(info.coerce(v))
        except ValueError as exc:
            raise SpecError(source, key, f"value {v!r}: {exc}") from None
    return values


def _bound(source: str, key: str, table: dict, name: str, default: float) -> float:
    v = table.get(name, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
        raise SpecError(source, key, f"{name}: expected a number, got {v!r}")
    return float(v)


def _parse_axis(source: str, name: str, table: Any, info: ParameterInfo,
                key: str | None = None) -> GridAxis | RandomAxis:
    key = key or f"[parameters.{name}]"
    if not isinstance(table, dict):
        raise SpecError(source, key, "expected a table (values = [...], start/stop/num, or "
                        "distribution = ...)")
    unknown = sorted(set(table) - set(_GRID_KEYS) - set(_RANDOM_KEYS))
    if unknown:
        raise SpecError(source, key, f"unknown key(s) {unknown}; expected values, "
                        f"start/stop/num, or distribution with low/high/mean/std")
    if "distribution" in table:
        if set(table) & set(_GRID_KEYS):
            raise SpecError(source, key, "give either a grid (values or start/stop/num) or a "
                            "distribution, not both")
        return _parse_random(source, key, name, table, info)
    if "values" in table:
        if set(table) & {"start", "stop", "num"}:
            raise SpecError(source, key, "give either values or start/stop/num, not both")
        raw = table["values"]
        if not isinstance(raw, list):
            raise SpecError(source, key, f"values: expected a list, got {raw!r}")
        if not raw:
            raise SpecError(source, key, "empty grid")
        values = _coerce_all(source, key, info, raw)
    elif {"start", "stop", "num"} & set(table):
        missing = [k for k in ("start", "stop", "num") if k not in table]
        if missing:
            raise SpecError(source, key, f"missing {missing} (a range needs start, stop and num)")
        if info.kind not in (int, float):
            raise SpecError(source, key, f"start/stop/num needs a number parameter; {name} is "
                            f"{info.kind.__name__}: use values = [...]")
        num = table["num"]
        if isinstance(num, bool) or not isinstance(num, int):
            raise SpecError(source, key, f"num: expected an integer, got {num!r}")
        if num < 1:
            raise SpecError(source, key, f"bad range: num = {num} (expected >= 1): empty grid")
        if num > MAX_POINTS:
            raise SpecError(source, key, f"num = {num}: at most {MAX_POINTS} points in a sweep")
        start = _bound(source, key, table, "start", 0.0)
        stop = _bound(source, key, table, "stop", 0.0)
        if start > stop:
            raise SpecError(source, key, f"bad range: start = {start:g} > stop = {stop:g}")
        if num > 1 and start == stop:
            raise SpecError(source, key, f"bad range: start = stop = {start:g} with num = {num} "
                            f"repeats one value")
        step = (stop - start) / (num - 1) if num > 1 else 0.0
        # Rounded to 12 significant digits, so that 0.05..0.2 in 4 steps gives 0.15 (not
        # 0.15000000000000002): table values and keys read as the user wrote them.
        raw = [float(f"{start + i * step:.12g}") for i in range(num - 1)] + [stop] \
            if num > 1 else [start]
        values = _coerce_all(source, key, info, raw)
    else:
        raise SpecError(source, key, "empty grid: give values = [...], start/stop/num, or a "
                        "distribution")
    seen = set()
    for v in values:
        if v in seen:
            raise SpecError(source, key, f"duplicate value {v!r}")
        seen.add(v)
    return GridAxis(name, tuple(values))


def _parse_random(source: str, key: str, name: str, table: dict,
                  info: ParameterInfo) -> RandomAxis:
    dist = table["distribution"]
    if dist not in DISTRIBUTIONS:
        raise SpecError(source, key, f"distribution: expected one of {list(DISTRIBUTIONS)}, "
                        f"got {dist!r}")
    if info.kind is not float:
        raise SpecError(source, key, f"random draws need a real-valued parameter; {name} is "
                        f"{info.kind.__name__}: use a grid")
    if dist == "uniform":
        extra = sorted({"mean", "std"} & set(table))
        if extra:
            raise SpecError(source, key, f"{extra} do not apply to a uniform draw (low, high)")
        for b in ("low", "high"):
            if b not in table:
                raise SpecError(source, key, f"a uniform draw needs low and high (missing {b})")
        low, high = _number(source, key, table, "low", info), _number(source, key, table,
                                                                       "high", info)
        if not low < high:
            raise SpecError(source, key, f"bad range: low = {low:g} must be < high = {high:g}")
        return RandomAxis(name, dist, low, high)
    for b in ("mean", "std"):
        if b not in table:
            raise SpecError(source, key, f"a normal draw needs mean and std (missing {b})")
    mean = _bound(source, key, table, "mean", 0.0)
    std = _bound(source, key, table, "std", 0.0)
    if not (math.isfinite(std) and std > 0):
        raise SpecError(source, key, f"std: expected a finite number > 0, got {std!r}")
    low = _number(source, key, table, "low", info) if "low" in table else -math.inf
    high = _number(source, key, table, "high", info) if "high" in table else math.inf
    if info.minimum is not None and low < info.minimum:
        raise SpecError(source, key, f"{name} must be {'>' if info.strict else '>='} "
                        f"{info.minimum:g}: give a truncation bound low >= {info.minimum:g}")
    if not low < high:
        raise SpecError(source, key, f"bad range: low = {low:g} must be < high = {high:g}")
    # Rejection sampling needs a reasonable acceptance rate.
    z_lo, z_hi = (low - mean) / std, (high - mean) / std
    accept = 0.5 * (math.erf(z_hi / math.sqrt(2)) - math.erf(z_lo / math.sqrt(2)))
    if accept < 1e-3:
        raise SpecError(source, key, f"[low, high] holds only {accept:.1e} of the normal's mass: "
                        f"move the bounds towards the mean")
    return RandomAxis(name, dist, low, high, mean, std)


def _parse_plot(source: str, key: str, table: Any, varied: tuple[str, ...],
                metrics: dict[str, tuple[str, ...]]) -> PlotSpec:
    if not isinstance(table, dict):
        raise SpecError(source, key, "expected a table with metric, x and optionally y")
    unknown = sorted(set(table) - {"metric", "x", "y"})
    if unknown:
        raise SpecError(source, key, f"unknown key(s) {unknown}; expected metric, x, y")
    for k in ("metric", "x"):
        if k not in table:
            raise SpecError(source, key, f"missing {k}")
    columns = {c for cols in metrics.values() for c in cols} | {"wall_s", "sim_wall_s"}
    for k in ("metric", "x", "y"):
        if k in table and not isinstance(table[k], str):
            raise SpecError(source, f"{key} {k}", f"expected a name (a string), got "
                            f"{table[k]!r}")
    metric = table["metric"]
    if metric in metrics and len(metrics[metric]) > 1:
        raise SpecError(source, f"{key} metric", f"{metric!r} has several columns: pick one of "
                        f"{list(metrics[metric])}")
    if metric not in columns:
        raise SpecError(source, f"{key} metric", f"unknown metric {metric!r}; expected one of "
                        f"{sorted(columns)}")
    axes = [table["x"]] + ([table["y"]] if "y" in table else [])
    for k, v in zip(("x", "y"), axes, strict=False):
        if v not in varied:
            raise SpecError(source, f"{key} {k}", f"{v!r} is not a varied parameter; expected "
                            f"one of {list(varied)}")
    if len(axes) == 2 and axes[0] == axes[1]:
        raise SpecError(source, key, f"x and y are both {axes[0]!r}")
    return PlotSpec(metric=metric, x=axes[0], y=axes[1] if len(axes) == 2 else None)


def _spec_path(base: Path, trajectory: str) -> str:
    """A ``trajectory`` value with a file resolved against the SPEC's folder (names as is)."""
    if trajectory in SETTINGS["trajectory"].choices:
        return trajectory
    return str(base / trajectory)


def parse_spec(data: dict[str, Any], source: str = "SPEC.toml", base_dir: str | Path | None = None,
               text: str = "", default_name: str = "sweep") -> SweepSpec:
    """Validate a SPEC read from TOML.

    Args:
        data: The TOML document as a dict.
        source: Label quoted in errors (the file name).
        base_dir: Folder the SPEC's relative paths (``out``, ``params``) refer to (default: the
            current folder).
        text: The SPEC's text, kept for provenance.
        default_name: Sweep name when ``[sweep] name`` is absent.

    Returns:
        The validated spec.

    Raises:
        SpecError: Unknown table, parameter, metric or controller; empty grid; bad range; a
            parameter both fixed and varied; ... (the message names the key).
    """
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    unknown = sorted(set(data) - set(_TOP))
    if unknown:
        raise SpecError(source, f"[{unknown[0]}]", f"unknown table; expected {list(_TOP)}")
    sweep = data.get("sweep", {})
    if not isinstance(sweep, dict):
        raise SpecError(source, "[sweep]", "expected a table")
    bad = sorted(set(sweep) - set(_SWEEP_KEYS))
    if bad:
        raise SpecError(source, f"[sweep] {bad[0]}", f"unknown key; expected {list(_SWEEP_KEYS)}")
    evaluate = sweep.get("evaluate", "simulation")
    if evaluate not in SWEEP_EVALUATIONS:
        raise SpecError(source, "[sweep] evaluate", f"expected one of {list(SWEEP_EVALUATIONS)}, "
                        f"got {evaluate!r}")
    workspace = evaluate == "workspace"
    if workspace and "controller" in sweep:
        raise SpecError(source, "[sweep] controller", "a workspace sweep runs no controller; "
                        "remove it or use evaluate = \"simulation\"")
    if evaluate == "claim" and "controller" in sweep:
        raise SpecError(source, "[sweep] controller", "a claim map runs both Table 1 "
                        "controllers (fuzzy-PI and force-PI) at every point; remove it")
    infos = dict(WORKSPACE_PARAMETERS) if workspace else parameter_info(evaluate)

    axes: list[GridAxis | RandomAxis] = []
    if "controller" in sweep:
        ctl = sweep["controller"]
        values = ctl if isinstance(ctl, list) else [ctl]
        if not values:
            raise SpecError(source, "[sweep] controller", "empty grid")
        if not all(isinstance(v, str) for v in values):
            raise SpecError(source, "[sweep] controller", f"expected a string or a list of "
                            f"strings, got {ctl!r}")
        axes.append(_parse_axis(source, "controller", {"values": values}, infos["controller"],
                                key="[sweep] controller"))

    params = data.get("parameters", {})
    if not isinstance(params, dict):
        raise SpecError(source, "[parameters]", "expected tables [parameters.<name>]")
    for name, table in params.items():
        if name not in infos:
            raise SpecError(source, f"[parameters.{name}]", f"unknown parameter; expected one of "
                            f"{sorted(infos)}")
        if name == "controller" and "controller" in sweep:
            raise SpecError(source, "[parameters.controller]", "the controller is already given "
                            "in [sweep] controller")
        axes.append(_parse_axis(source, name, table, infos[name]))

    fixed_raw = data.get("fixed", {})
    if not isinstance(fixed_raw, dict):
        raise SpecError(source, "[fixed]", "expected a table of name = value")
    fixed: dict[str, Any] = {}
    for name, value in fixed_raw.items():
        if name not in infos:
            raise SpecError(source, f"[fixed] {name}", f"unknown parameter; expected one of "
                            f"{sorted(infos)}")
        if any(a.name == name for a in axes):
            raise SpecError(source, f"[fixed] {name}", "also varied in [parameters] (or "
                            "[sweep] controller): keep one")
        try:
            fixed[name] = infos[name].coerce(value)
        except ValueError as exc:
            raise SpecError(source, f"[fixed] {name}", str(exc)) from None

    # A trajectory file is relative to the SPEC's folder, like its other paths.
    if "trajectory" in fixed:
        fixed["trajectory"] = _spec_path(base, fixed["trajectory"])
    axes = [GridAxis(a.name, tuple(_spec_path(base, v) for v in a.values))
            if isinstance(a, GridAxis) and a.name == "trajectory" else a for a in axes]

    has_random = any(isinstance(a, RandomAxis) for a in axes)
    samples = sweep.get("samples", 1 if not has_random else None)
    if has_random and samples is None:
        raise SpecError(source, "[sweep] samples", "random parameters need the number of draws")
    if not has_random and "samples" in sweep:
        raise SpecError(source, "[sweep] samples", "no parameter is drawn at random "
                        "(distribution = ...)")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise SpecError(source, "[sweep] samples", f"expected an integer >= 1, got {samples!r}")
    n_points = samples * math.prod(len(a.values) for a in axes if isinstance(a, GridAxis))
    if n_points > MAX_POINTS:
        raise SpecError(source, "[sweep] samples" if has_random else "[parameters]",
                        f"{n_points} points; a sweep has at most {MAX_POINTS}: shrink the grid "
                        f"or the number of draws")
    seed = sweep.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SpecError(source, "[sweep] seed", f"expected an integer >= 0, got {seed!r}")

    known = metric_names(evaluate)
    defaults = (DEFAULT_WORKSPACE_METRICS if workspace else DEFAULT_CLAIM_METRICS
                if evaluate == "claim" else DEFAULT_METRICS)
    wanted = sweep.get("metrics", list(defaults))
    if not isinstance(wanted, list) or not wanted:
        raise SpecError(source, "[sweep] metrics", f"expected a non-empty list of names, got "
                        f"{wanted!r}")
    columns: list[str] = []
    expanded = {c: c for cols in known.values() for c in cols}
    for m in wanted:
        if not isinstance(m, str):
            raise SpecError(source, "[sweep] metrics", f"expected metric names (strings), got "
                            f"{m!r}")
        if m in known:
            cols: tuple[str, ...] = known[m]
        elif isinstance(m, str) and m in expanded:
            cols = (m,)
        else:
            raise SpecError(source, "[sweep] metrics", f"unknown metric {m!r}; expected names "
                            + (f"of a workspace point: {sorted(known)}" if workspace else
                               f"of a claim point: {sorted(known)} (or one column such as "
                               f"'E_T6')" if evaluate == "claim" else
                               f"from RunMetrics: {sorted(known)} (or one column such as "
                               f"'E6')"))
        columns += [c for c in cols if c not in columns]

    fmt = sweep.get("format", "parquet")
    if fmt not in TABLE_FORMATS:
        raise SpecError(source, "[sweep] format", f"expected one of {list(TABLE_FORMATS)}, got "
                        f"{fmt!r}")
    paths: dict[str, Path | None] = {}
    for k in ("out", "params"):
        v = sweep.get(k)
        if v is not None and not isinstance(v, str):
            raise SpecError(source, f"[sweep] {k}", f"expected a path string, got {v!r}")
        paths[k] = None if v is None else (base / v)
    name = sweep.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise SpecError(source, "[sweep] name", f"expected a non-empty string, got {name!r}")

    raw_plots = data.get("plot", [])
    plot_list = raw_plots if isinstance(raw_plots, list) else [raw_plots]
    varied = tuple(a.name for a in axes)
    plots = tuple(_parse_plot(source, "[plot]" if len(plot_list) == 1 else f"[[plot]] {i + 1}",
                              t, varied, known) for i, t in enumerate(plot_list))
    for i, p in enumerate(plots):
        n_panels = math.prod(len(a.values) for a in axes if isinstance(a, GridAxis)
                             and a.name not in (p.x, p.y))
        if n_panels > MAX_PANELS:
            raise SpecError(source, "[plot]" if len(plots) == 1 else f"[[plot]] {i + 1}",
                            f"{n_panels} panels (one per combination of the grid parameters "
                            f"not on x/y); at most {MAX_PANELS}: put another parameter on y "
                            f"or shrink the grid")
        if p.metric not in columns and p.metric not in ("wall_s", "sim_wall_s"):
            columns.append(p.metric)
    return SweepSpec(source=source, name=name, axes=tuple(axes),
                     fixed=tuple(sorted(fixed.items())), samples=int(samples), seed=int(seed),
                     metrics=tuple(columns), plots=plots, table_format=fmt, out=paths["out"],
                     params_file=paths["params"], text=text, evaluate=evaluate)
