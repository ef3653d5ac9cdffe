r"""Users' own trajectories: a TOML or CSV file of timed poses or of waypoints.

Two kinds, both in the task coordinates (x, y, z [m], alpha, beta [rad]) at times t [s]:

* ``poses``: samples of a path, joined by a cubic spline that is at rest at both ends
  (``scipy.interpolate.CubicSpline``, clamped): pose, rate and acceleration are continuous and
  the robot starts and stops at rest, as it does in every simulation.
* ``waypoints``: rest-to-rest quintic segments :math:`p_i + (p_{i+1} - p_i)(10\tau^3 -
  15\tau^4 + 6\tau^5)`, :math:`\tau = (t - t_i)/(t_{i+1} - t_i)`: the platform stops at every
  waypoint (zero rate and acceleration there).

TOML (columns as arrays; ``name`` and ``kind`` optional, ``kind`` defaults to ``"poses"``)::

    name = "pick and place"
    kind = "waypoints"
    t = [0.0, 1.5, 3.0]                 # [s], from 0, strictly increasing
    x = [0.0, 0.02, 0.0]                # [m]
    y = [0.0, 0.0, 0.0]
    z = [-0.60, -0.58, -0.60]
    alpha = [0.0, 0.02, 0.0]            # [rad]
    beta = [0.0, 0.0, 0.0]

CSV: a header ``t,x,y,z,alpha,beta`` (any column order), one row per sample, and optionally
comment lines ``# name = ...`` and ``# kind = waypoints`` before it.

:func:`load_trajectory` validates a file against the robot before anything uses it: the
times (finite, from 0, strictly increasing), every value finite, the file's samples and the
path between them (sampled every :data:`CHECK_DT`) inside the workspace (reach, rail stroke,
singularity: :func:`pusupu.description.kinematics.check_workspace`) and every slider below the speed
limit (:func:`max_slider_speed`). Each failure is a :class:`~pusupu.errors.TrajectoryFileError`
naming the file, the sample (or the time and the samples around it) and the legs.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import InputError, TrajectoryFileError, WorkspaceError
from ..io import atomic_write_text
from .kinematics import platform_motion
from .robot import Robot
from .trajectory import (
    POSE_NAMES,
    TRAJECTORY_SPECS,
    Trajectory,
    sample_trajectory,
    scale_trajectory,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: The two kinds of trajectory file.
KINDS = ("poses", "waypoints")
#: Columns of a trajectory file, in order: time [s], then the pose (m, rad).
COLUMNS = ("t", *POSE_NAMES)
#: Sampling period of the path check between the file's samples [s] (the control period).
CHECK_DT = 1e-3
#: Motor speed limit [rpm] behind :func:`max_slider_speed`: an engineering estimate (the paper
#: gives no speed), the rated speed of AC servo motors of the paper's size (rotor inertia
#: 1.88e-4 kg m^2, 0.617 N m/A: a 1-2 kW class motor, rated 2000-3000 rpm).
MAX_MOTOR_RPM = 3000.0
#: Largest file [bytes] read (10^6 samples of six numbers fit in about 100 MB).
MAX_FILE_BYTES = 200_000_000


def max_slider_speed(robot: Robot) -> float:
    """Slider speed limit [m/s]: :data:`MAX_MOTOR_RPM` through the ball screw (0.5 m/s)."""
    return MAX_MOTOR_RPM / 60.0 * robot.params.motor.screw_lead


@dataclass(frozen=True, eq=False)
class FileTrajectory:
    """A trajectory read from a user's file (checked against a robot by :func:`load_trajectory`).

    Attributes:
        name: Label (the file's ``name``, else its stem).
        kind: ``"poses"`` or ``"waypoints"``.
        t: Times (N,) [s], from 0, strictly increasing.
        poses: Poses (N, 5) [m, rad].
        source: The file it was read from ("" when built in memory).
        sha256: SHA-256 (hex) of the file's bytes ("" when built in memory).
    """

    name: str
    kind: str
    t: np.ndarray = field(repr=False)
    poses: np.ndarray = field(repr=False)
    source: str = ""
    sha256: str = ""
    _spline: Any = field(init=False, repr=False, default=None, compare=False)

    def __post_init__(self) -> None:
        where = self.source or f"trajectory {self.name!r}"
        t, poses = _checked_columns(where, self.t, self.poses)
        if self.kind not in KINDS:
            raise TrajectoryFileError(where, f"kind: expected one of {list(KINDS)}, got "
                                      f"{self.kind!r}")
        t.setflags(write=False)
        poses.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "poses", poses)
        spline = (CubicSpline(t, poses, axis=0, bc_type="clamped") if self.kind == "poses"
                  else None)
        object.__setattr__(self, "_spline", spline)

    @property
    def duration(self) -> float:
        """Length [s]: the last sample's time."""
        return float(self.t[-1])

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose, velocity and acceleration at times ``t`` [s], each of shape (len(t), 5).

        Times outside [0, duration] hold the end pose at rest.

        Raises:
            InputError: ``t`` holds NaN or inf.
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        if not np.isfinite(tt).all():
            k = int(np.flatnonzero(~np.isfinite(tt))[0])
            raise InputError(f"t: non-finite time {tt[k]} at sample {k}")
        inside = ((tt > 0.0) & (tt < self.duration))[:, None]
        tc = np.clip(tt, 0.0, self.duration)
        if self._spline is not None:
            sp = self._spline
            return sp(tc), sp(tc, 1) * inside, sp(tc, 2) * inside
        i = np.clip(np.searchsorted(self.t, tc, side="right") - 1, 0, self.t.size - 2)
        h = (self.t[i + 1] - self.t[i])[:, None]
        tau = ((tc - self.t[i])[:, None] / h)
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        sd = 30.0 * tau**2 * (1.0 - tau) ** 2 / h
        sdd = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * tau**2) / h**2
        delta = self.poses[i + 1] - self.poses[i]
        return self.poses[i] + delta * s, delta * sd * inside, delta * sdd * inside

    def segment(self, time: float) -> int:
        """Index i of the file samples (i, i + 1) around ``time`` [s]."""
        return int(np.clip(np.searchsorted(self.t, time, side="right") - 1, 0, self.t.size - 2))


def _checked_columns(where: str, t: Any, poses: Any) -> tuple[np.ndarray, np.ndarray]:
    """Times (N,) and poses (N, 5) as float arrays, finite, from 0, strictly increasing."""
    try:
        t = np.array(t, dtype=float)
        poses = np.array(poses, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryFileError(where, f"expected numbers ({exc})") from None
    if t.ndim != 1 or poses.shape != (t.size, 5):
        raise TrajectoryFileError(where, f"expected times (N,) and poses (N, 5), got "
                                  f"{t.shape} and {poses.shape}")
    if t.size < 2:
        raise TrajectoryFileError(where, f"expected at least 2 samples, got {t.size}")
    values = np.column_stack([t, poses])
    bad = ~np.isfinite(values)
    if bad.any():
        k, j = (int(x) for x in np.argwhere(bad)[0])
        raise TrajectoryFileError(where, f"sample {k}: {COLUMNS[j]} is {values[k, j]} (every "
                                  f"value must be a finite number)", sample=k)
    if t[0] != 0.0:
        raise TrajectoryFileError(where, f"sample 0: t = {t[0]:g} s, the first sample must be "
                                  f"at t = 0", sample=0)
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise TrajectoryFileError(where, f"sample {k}: t = {t[k]:g} s is not after sample "
                                  f"{k - 1}'s t = {t[k - 1]:g} s (times must increase strictly)",
                                  sample=k)
    return t, poses


def _read_toml(path: Path, text: str) -> tuple[dict[str, Any], dict[str, list]]:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TrajectoryFileError(path, f"not valid TOML ({exc})") from None
    meta = {k: data.pop(k) for k in ("name", "kind") if k in data}
    return meta, data


def _read_csv(path: Path, text: str) -> tuple[dict[str, Any], dict[str, list]]:
    meta: dict[str, Any] = {}
    lines = text.splitlines()
    body = []
    for line in lines:
        stripped = line.strip()
        if stripped.startswith("#"):
            key, sep, value = stripped.lstrip("#").partition("=")
            if sep and key.strip() in ("name", "kind"):
                meta[key.strip()] = value.strip()
            continue
        if stripped:
            body.append(line)
    if not body:
        raise TrajectoryFileError(path, f"no header line (expected {','.join(COLUMNS)})")
    rows = list(csv.reader(io.StringIO("\n".join(body))))
    header = [h.strip() for h in rows[0]]
    columns: dict[str, list] = {h: [] for h in header}
    if len(columns) != len(header):
        raise TrajectoryFileError(path, f"duplicate column in the header {header}")
    for k, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise TrajectoryFileError(path, f"sample {k}: {len(row)} values, expected "
                                      f"{len(header)} ({','.join(header)})", sample=k)
        for h, cell in zip(header, row, strict=True):
            try:
                columns[h].append(float(cell))
            except ValueError:
                raise TrajectoryFileError(path, f"sample {k}: {h} = {cell.strip()!r} is not a "
                                          f"number", sample=k) from None
    return meta, columns


def read_trajectory(path: str | Path) -> FileTrajectory:
    """Read a trajectory file (format by suffix: ``.toml`` or ``.csv``), without a robot check.

    Raises:
        TrajectoryFileError: Unreadable file, unknown suffix, missing or unknown columns,
            columns of unequal length, a value that is not a finite number, times that do not
            start at 0 or do not increase strictly (the message names the sample).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".toml", ".csv"):
        raise TrajectoryFileError(p, "expected a .toml or .csv trajectory file")
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise TrajectoryFileError(p, f"{size} bytes; at most {MAX_FILE_BYTES} are read")
        raw = p.read_bytes()
    except OSError as exc:
        raise TrajectoryFileError(p, f"cannot read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TrajectoryFileError(p, f"not UTF-8 text (byte {exc.start})") from None
    meta, columns = (_read_toml if suffix == ".toml" else _read_csv)(p, text)
    missing = [c for c in COLUMNS if c not in columns]
    unknown = sorted(c for c in columns if c not in COLUMNS)
    if missing or unknown:
        parts = ([f"missing {missing}"] if missing else []) + (
            [f"unknown {unknown}"] if unknown else [])
        raise TrajectoryFileError(p, f"columns: {'; '.join(parts)} (expected exactly "
                                  f"{list(COLUMNS)})")
    for c in COLUMNS:
        if not isinstance(columns[c], list):
            raise TrajectoryFileError(p, f"{c}: expected a list of numbers, got "
                                      f"{type(columns[c]).__name__}")
        for k, v in enumerate(columns[c]):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise TrajectoryFileError(p, f"sample {k}: {c} = {v!r} is not a number",
                                          sample=k)
    lengths = {c: len(columns[c]) for c in COLUMNS}
    if len(set(lengths.values())) != 1:
        raise TrajectoryFileError(p, f"columns of unequal length {lengths}")
    kind = meta.get("kind", "poses")
    name = meta.get("name", p.stem)
    if not isinstance(name, str) or not isinstance(kind, str):
        raise TrajectoryFileError(p, "name and kind must be strings")
    return FileTrajectory(name=name, kind=kind, t=np.asarray(columns["t"], dtype=float),
                          poses=np.column_stack([columns[c] for c in POSE_NAMES]),
                          source=str(p), sha256=hashlib.sha256(raw).hexdigest())


def check_trajectory(traj: FileTrajectory, robot: Robot, max_speed: float | None = None) -> None:
    """Check a trajectory against the robot: workspace at and between its samples, speeds.

    Args:
        traj: The trajectory.
        robot: The robot.
        max_speed: Slider speed limit [m/s] (default :func:`max_slider_speed`).

    Raises:
        TrajectoryFileError: A sample or a point of the path between two samples outside the
            workspace (the sample, or the time and the samples around it, and the legs), or a
            slider faster than the limit (the time, the samples around it, the legs, the
            speed).
    """
    where = traj.source or f"trajectory {traj.name!r}"
    limit = max_slider_speed(robot) if max_speed is None else float(max_speed)
    try:
        robot.check_workspace(traj.poses)
    except WorkspaceError as exc:
        raise TrajectoryFileError(where, f"sample {exc.sample}: {_reason(exc)}",
                                  sample=exc.sample, legs=exc.legs) from None
    n = max(int(math.ceil(traj.duration / CHECK_DT)), 1)
    times = np.linspace(0.0, traj.duration, n + 1)
    pose, vel, _ = traj.evaluate(times)
    try:
        robot.check_workspace(pose)
    except WorkspaceError as exc:
        k = int(exc.sample or 0)
        i = traj.segment(times[k])
        raise TrajectoryFileError(where, f"between samples {i} and {i + 1}, at t = "
                                  f"{times[k]:.4f} s: {_reason(exc)}", sample=i, legs=exc.legs,
                                  time=float(times[k])) from None
    speed = np.abs(platform_motion(robot, pose, vel).sliders_dot)
    if speed.max() > limit:
        k = int(np.argmax(speed.max(axis=1)))
        legs = tuple(int(j) + 1 for j in np.flatnonzero(speed[k] > limit))
        i = traj.segment(times[k])
        raise TrajectoryFileError(
            where, f"between samples {i} and {i + 1}, at t = {times[k]:.4f} s: slider(s) "
            f"{list(legs)} at {speed[k].max():.3f} m/s, faster than the limit {limit:.3f} m/s "
            f"({MAX_MOTOR_RPM:g} rpm through the {1e3 * robot.params.motor.screw_lead:g} mm "
            f"lead): give the motion more time", sample=i, legs=legs, time=float(times[k]))


def _reason(exc: WorkspaceError) -> str:
    """A WorkspaceError's message without its own 'sample k, pose ...:' prefix."""
    text = str(exc)
    return text.split(": ", 1)[1] if text.startswith("sample ") and ": " in text else text


def load_trajectory(path: str | Path, robot: Robot,
                    max_speed: float | None = None) -> FileTrajectory:
    """Read a trajectory file and check it against the robot (:func:`check_trajectory`).

    Raises:
        TrajectoryFileError: See :func:`read_trajectory` and :func:`check_trajectory`.
    """
    traj = read_trajectory(path)
    check_trajectory(traj, robot, max_speed)
    return traj


def save_trajectory(traj: FileTrajectory, path: str | Path) -> Path:
    """Write a trajectory as TOML or CSV (by suffix), every number exactly (its repr).

    Raises:
        TrajectoryFileError: A suffix other than ``.toml`` or ``.csv``.
        OutputError: The file cannot be written.
    """
    p = Path(path)
    cols = {"t": traj.t, **{n: traj.poses[:, j] for j, n in enumerate(POSE_NAMES)}}
    if p.suffix.lower() == ".toml":
        lines = [f"name = {_toml_string(traj.name)}", f"kind = {_toml_string(traj.kind)}"]
        lines += [f"{c} = [{', '.join(repr(float(x)) for x in v)}]" for c, v in cols.items()]
        text = "\n".join(lines) + "\n"
    elif p.suffix.lower() == ".csv":
        rows = [f"# name = {traj.name}", f"# kind = {traj.kind}", ",".join(COLUMNS)]
        rows += [",".join(repr(float(cols[c][k])) for c in COLUMNS) for k in range(traj.t.size)]
        text = "\n".join(rows) + "\n"
    else:
        raise TrajectoryFileError(p, "expected a .toml or .csv trajectory file")
    atomic_write_text(p, text)
    return p


def _toml_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def is_trajectory_file(name: str) -> bool:
    """Whether a ``trajectory`` setting names a file (not one of the shipped trajectories)."""
    return name not in TRAJECTORY_SPECS


def desired_path(robot: Robot, trajectory: str, speed_scale: float = 1.0,
                 amplitude_scale: float = 1.0) -> Any:
    """The desired path of a ``trajectory`` setting: a shipped name or a file, then scaled.

    Args:
        robot: The robot.
        trajectory: ``"reference"``, ``"validation"``, ``"hold"``, or a trajectory file.
        speed_scale: Speed factor [-] (:func:`pusupu.description.trajectory.scale_trajectory`).
        amplitude_scale: Amplitude factor about home [-].

    Returns:
        An object with ``name``, ``duration`` [s] and ``evaluate(t)`` (pose, rate,
        acceleration).

    Raises:
        TrajectoryFileError: A file that cannot be read or leaves the robot's limits.
    """
    spec = (load_trajectory(trajectory, robot) if is_trajectory_file(trajectory)
            else TRAJECTORY_SPECS[trajectory](robot))
    return scale_trajectory(spec, robot, speed_scale, amplitude_scale)


def file_trajectory_data(traj: FileTrajectory, robot: Robot,
                         sample_dt: float = 0.005) -> Trajectory:
    """A trajectory file sampled every ``sample_dt`` seconds (the paper's 200 Hz), checked."""
    n = max(int(round(traj.duration / sample_dt)), 2)
    return sample_trajectory(traj, robot, n)
