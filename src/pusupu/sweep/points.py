r"""Expansion of a SPEC into points, each with a key that hashes every setting it runs with.

Grid axes form a Cartesian product in SPEC order; the random axes form ``samples`` joint draws
that every grid combination shares (common random numbers: two controllers see the same mass
errors). Each random parameter has its own generator, seeded by (``seed``, CRC-32 of its name),
so its draws do not depend on the other parameters, and raising ``samples`` keeps the first
draws (both ``uniform`` and ``normal`` consume the stream in order; a truncated normal keeps the
accepted values of that stream).

A point's key is the SHA-256 of a canonical JSON (sorted keys, exact float reprs) of everything
that determines its result: the complete :class:`~pusupu.simulation.SimulationSettings` (fixed
ones and defaults included), the robot parameters, the robot fingerprint
(:func:`pusupu.description.urdf.robot_fingerprint`), the robot variation (mass scales, gains, T–S
partition)
and how mass errors are modelled. Two points with one key are one computation.

A workspace sweep (``[sweep] evaluate = "workspace"``) expands into :class:`WorkspacePoint`
instead: one robot design each (a :class:`~pusupu.workspace.GeometryVariation` of the nominal
parameters), keyed by the SHA-256 of its own format version, the evaluation settings (grid
cells, acceleration) and the design's complete parameters after the variation (geometry,
limits, inertia, motor; not the controller gains, which no workspace number depends on).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..description.params import RobotParams, load_params
from ..description.robot import Robot
from ..description.trajectory_file import is_trajectory_file, load_trajectory
from ..description.urdf import robot_fingerprint
from ..errors import ParameterError, TrajectoryFileError
from ..identification import DEFAULT_PARTITIONS
from ..simulation import SimulationSettings
from ..workspace import COARSE_CELLS, DEFAULT_ACCEL, GeometryVariation
from .spec import WORKSPACE_PARAMETERS, GridAxis, RandomAxis, SpecError, SweepSpec

#: Version of the point format; part of every key.
POINT_FORMAT = "pusupu.sweep.point/1"
#: Version of the workspace-point format; part of every workspace key.
WORKSPACE_POINT_FORMAT = "pusupu.sweep.workspace-point/1"
#: Version of the claim-point format (both Table 1 controllers on one scenario).
# /2: the error-signature columns (per-window E, error regression, slider error, peak n.F).
CLAIM_POINT_FORMAT = "pusupu.sweep.claim-point/2"
MASS_ERROR_MODELS = ("none", "everywhere", "plant")


@dataclass(frozen=True)
class RobotVariation:
    """How a point's robot and controllers differ from the nominal robot.

    Attributes:
        link_mass_scale: Factor on the mass m_L of the six links [-].
        platform_mass_scale: Factor on the platform mass m_d [-].
        force_kp: Branch-6 force PI proportional gain K_P [-] (absolute, not a factor).
        force_ki: Branch-6 force PI integral gain K_I [1/s].
        position_kp: Position-loop gain K_p of branches 1-5 [1/s].
        ts_partitions: Fuzzy sets per pose input of the fuzzy-PI's T–S model of F6 (5,): the
            SPEC's ``ts_partition`` K on every input, else
            :data:`~pusupu.identification.DEFAULT_PARTITIONS` (spelled out, so that a change
            of the default changes the keys).
        mass_error_model: ``"none"`` (nominal masses), ``"everywhere"`` (the scaled robot is
            both the plant and the controllers' model: a different, perfectly known robot) or
            ``"plant"`` (only the plant is scaled; needs ``simulate(..., plant_robot=...)``).
    """

    link_mass_scale: float = 1.0
    platform_mass_scale: float = 1.0
    force_kp: float = math.nan
    force_ki: float = math.nan
    position_kp: float = math.nan
    ts_partitions: tuple[int, ...] = ()
    mass_error_model: str = "none"

    def apply(self, params: RobotParams, masses: bool = True) -> RobotParams:
        """``params`` with these gains and (when ``masses``) these mass scales."""
        c = dataclasses.replace(params.controller, force_kp=self.force_kp,
                                force_ki=self.force_ki, position_kp=self.position_kp)
        i = params.inertia
        if masses:
            i = dataclasses.replace(i, link_mass=i.link_mass * self.link_mass_scale,
                                    platform_mass=i.platform_mass * self.platform_mass_scale)
        return dataclasses.replace(params, controller=c, inertia=i)


@dataclass(frozen=True)
class SweepPoint:
    """One closed-loop run of a sweep.

    Attributes:
        index: Position in the sweep (row of the table), from 0.
        values: The varied parameters' values, as (name, value) pairs in SPEC order.
        draw: Index of the random draw, or ``None`` without random parameters.
        settings: The complete simulation settings.
        variation: The robot and controller variation.
        params: The nominal robot parameters.
        robot_fingerprint: :func:`~pusupu.description.urdf.robot_fingerprint` of the nominal robot.
        key: SHA-256 (hex) of :meth:`canonical`.
    """

    index: int
    values: tuple[tuple[str, Any], ...]
    draw: int | None
    settings: SimulationSettings
    variation: RobotVariation
    params: RobotParams
    robot_fingerprint: str
    key: str = ""

    def canonical(self) -> dict[str, Any]:
        """Everything that determines this point's result, as JSON-ready data.

        A trajectory file is hashed by its content (a key must change when the file does);
        points on the shipped trajectories keep the key format they always had.
        """
        params = dataclasses.asdict(self.params)
        params.pop("source", None)  # where the numbers came from does not change the result
        out = {"format": POINT_FORMAT, "settings": self.settings.to_dict(),
               "robot_params": params, "robot_fingerprint": self.robot_fingerprint,
               "variation": dataclasses.asdict(self.variation)}
        if is_trajectory_file(self.settings.trajectory):
            out["trajectory_sha256"] = _file_sha256(self.settings.trajectory)
        return out

    def robots(self) -> tuple[Robot, Robot]:
        """The robot the controllers (theory, T–S model, Smith model) use, and the plant."""
        v = self.variation
        if v.mass_error_model == "plant":
            return (Robot.from_params(v.apply(self.params, masses=False)),
                    Robot.from_params(v.apply(self.params)))
        robot = Robot.from_params(v.apply(self.params))
        return robot, robot

    def label(self) -> str:
        """``name=value, ...`` of the varied parameters (for messages)."""
        parts = [f"{k}={v!r}" for k, v in self.values]
        if self.draw is not None:
            parts.append(f"draw={self.draw}")
        return ", ".join(parts)


@dataclass(frozen=True)
class ClaimPoint(SweepPoint):
    """One point of a claim map: fuzzy-PI and force-PI on the same scenario.

    Its ``settings.controller`` is not used (both controllers run) and is not part of its key.
    """

    def canonical(self) -> dict[str, Any]:
        """Everything that determines this point's result, as JSON-ready data."""
        out = super().canonical()
        out["format"] = CLAIM_POINT_FORMAT
        out["settings"] = {k: v for k, v in out["settings"].items() if k != "controller"}
        return out


def _file_sha256(path: str) -> str:
    """SHA-256 of a trajectory file's bytes (the message names the file if it is unreadable).

    Raises:
        TrajectoryFileError: The file cannot be read.
    """
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as exc:
        raise TrajectoryFileError(path, f"cannot read ({exc.strerror or exc})") from None


@dataclass(frozen=True)
class WorkspaceSettings:
    """How a workspace point is evaluated.

    Attributes:
        cells: Cells per axis of the constant-orientation volume grid (cells^3 poses).
        accel: Scaled acceleration of the peak-force map [m/s^2].
    """

    cells: int = COARSE_CELLS
    accel: float = DEFAULT_ACCEL


@dataclass(frozen=True)
class WorkspacePoint:
    """One robot design of a workspace sweep.

    Attributes:
        index: Position in the sweep (row of the table), from 0.
        values: The varied parameters' values, as (name, value) pairs in SPEC order.
        draw: Index of the random draw, or ``None`` without random parameters.
        geometry: The design's geometry and limits relative to ``params`` (NaN keeps).
        settings: Grid and acceleration of the evaluation.
        params: The nominal robot parameters.
        key: SHA-256 (hex) of :meth:`canonical`.
    """

    index: int
    values: tuple[tuple[str, Any], ...]
    draw: int | None
    geometry: GeometryVariation
    settings: WorkspaceSettings
    params: RobotParams
    key: str = ""

    def design(self) -> RobotParams:
        """The design's parameters (raises ParameterError for an impossible geometry)."""
        return self.geometry.apply(self.params)

    def canonical(self) -> dict[str, Any]:
        """Everything that determines this point's result, as JSON-ready data."""
        params = dataclasses.asdict(self.design())
        for k in ("source", "controller"):  # neither changes a workspace number
            params.pop(k, None)
        return {"format": WORKSPACE_POINT_FORMAT, "evaluate": "workspace",
                "settings": dataclasses.asdict(self.settings), "robot_params": params}

    def label(self) -> str:
        """``name=value, ...`` of the varied parameters (for messages)."""
        parts = [f"{k}={v!r}" for k, v in self.values]
        if self.draw is not None:
            parts.append(f"draw={self.draw}")
        return ", ".join(parts)


#: A point of any kind of sweep (a ClaimPoint is a SweepPoint).
AnyPoint = SweepPoint | WorkspacePoint


def canonical_json(data: Any) -> str:
    """Sorted-key JSON without whitespace; floats as their exact shortest repr."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def point_key(point: AnyPoint) -> str:
    """SHA-256 (hex) of the point's canonical settings."""
    return hashlib.sha256(canonical_json(point.canonical()).encode("utf-8")).hexdigest()


def draw_values(axis: RandomAxis, samples: int, seed: int) -> np.ndarray:
    """The ``samples`` draws of one random parameter, shape (samples,), in its unit."""
    rng = np.random.default_rng([seed, zlib.crc32(axis.name.encode("utf-8"))])
    if axis.distribution == "uniform":
        return rng.uniform(axis.low, axis.high, samples)
    out: list[float] = []
    while len(out) < samples:
        z = rng.normal(axis.mean, axis.std, max(64, samples))
        out.extend(z[(z >= axis.low) & (z <= axis.high)].tolist())
    return np.array(out[:samples])


def _variation(values: dict[str, Any], params: RobotParams, mode_if_scaled: str) -> RobotVariation:
    c = params.controller
    k = values.get("ts_partition")
    link = float(values.get("link_mass_scale", 1.0))
    plat = float(values.get("platform_mass_scale", 1.0))
    return RobotVariation(
        link_mass_scale=link, platform_mass_scale=plat,
        force_kp=float(values.get("force_kp", c.force_kp)),
        force_ki=float(values.get("force_ki", c.force_ki)),
        position_kp=float(values.get("position_kp", c.position_kp)),
        ts_partitions=tuple(DEFAULT_PARTITIONS) if k is None else (int(k),) * 5,
        mass_error_model="none" if link == plat == 1.0 else mode_if_scaled)


def _combinations(spec: SweepSpec):
    """(grid values + draw values by name, draw index) of every point, in table order."""
    grid = [a for a in spec.axes if isinstance(a, GridAxis)]
    rand = [a for a in spec.axes if isinstance(a, RandomAxis)]
    draws = {a.name: draw_values(a, spec.samples, spec.seed) for a in rand}
    for combo in itertools.product(*(a.values for a in grid)):
        for d in range(spec.samples) if rand else (None,):
            chosen = dict(zip((a.name for a in grid), combo, strict=True))
            if d is not None:
                chosen.update({k: float(v[d]) for k, v in draws.items()})
            yield chosen, d


def _workspace_points(spec: SweepSpec, params: RobotParams) -> tuple[WorkspacePoint, ...]:
    fixed = dict(spec.fixed)
    geo_names = {n for n, p in WORKSPACE_PARAMETERS.items() if p.target == "geometry"}
    points: list[WorkspacePoint] = []
    for chosen, d in _combinations(spec):
        values = tuple((a.name, chosen[a.name]) for a in spec.axes)
        merged = {**fixed, **chosen}
        settings = WorkspaceSettings(cells=int(merged.get("cells", COARSE_CELLS)),
                                     accel=float(merged.get("accel", DEFAULT_ACCEL)))
        geo = {k: float(v) for k, v in merged.items() if k in geo_names}
        limits = {k: geo.pop(k) for k in ("min_reach_margin", "max_condition") if k in geo}
        p = WorkspacePoint(index=len(points), values=values, draw=d,
                           geometry=GeometryVariation(**geo, **limits), settings=settings,
                           params=params)
        try:
            p.design()
        except ParameterError as exc:
            label = p.label()
            raise SpecError(spec.source, f"point {{{label}}}", str(exc)) from None
        points.append(dataclasses.replace(p, key=point_key(p)))
    return tuple(points)


def expand_points(spec: SweepSpec, params: RobotParams | None = None
                  ) -> tuple[SweepPoint, ...] | tuple[WorkspacePoint, ...]:
    """All points of a sweep, in table order, with their keys.

    Args:
        spec: The validated SPEC.
        params: Nominal robot parameters (default: ``spec.params_file``, or the shipped ones).

    Returns:
        The points; grid combinations vary fastest along the last axis, and the draws of the
        random parameters innermost.

    Raises:
        SpecError: A combination of values that the simulation rejects (the message names the
            point), or an unreadable robot parameter file.
    """
    if params is None:
        try:
            params = load_params(spec.params_file)
        except ParameterError as exc:
            raise SpecError(spec.source, "[sweep] params", str(exc)) from None
    if spec.evaluate == "workspace":
        return _workspace_points(spec, params)
    robot = Robot.from_params(params)
    fingerprint = robot_fingerprint(robot)
    mode = "plant"
    settings_names = {f.name for f in dataclasses.fields(SimulationSettings)}
    fixed = dict(spec.fixed)
    kind = ClaimPoint if spec.evaluate == "claim" else SweepPoint
    points: list[SweepPoint] = []
    checked: set[str] = set()
    for chosen, d in _combinations(spec):
        values = tuple((a.name, chosen[a.name]) for a in spec.axes)
        merged = {**fixed, **chosen}
        kwargs = {k: v for k, v in merged.items() if k in settings_names}
        label = ", ".join(f"{k}={v!r}" for k, v in values) + (
            "" if d is None else f", draw={d}")
        try:
            settings = SimulationSettings(**kwargs)
            path = settings.trajectory
            if is_trajectory_file(path) and path not in checked:  # before anything runs
                load_trajectory(path, robot)
                checked.add(path)
        except (TypeError, ValueError) as exc:
            raise SpecError(spec.source, f"point {{{label}}}", str(exc)) from None
        p = kind(index=len(points), values=values, draw=d, settings=settings,
                 variation=_variation(merged, params, mode), params=params,
                 robot_fingerprint=fingerprint)
        points.append(dataclasses.replace(p, key=point_key(p)))
    return tuple(points)
