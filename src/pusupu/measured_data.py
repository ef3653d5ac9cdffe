r"""Measured identification data: one schema for CSV and Parquet logs, checked before use.

A log is a table with a time column ``t``, the platform pose ``x, y, z, alpha, beta`` **or** the
six slider positions ``s1 .. s6`` (encoders; the pose by least-squares forward kinematics), and
the six slider forces ``F1 .. F6`` (load cells, screw force) **or** the six q-axis currents
``i1 .. i6`` (turned into forces with the robot's torque constant and lead,
``MotorParams.force_per_amp`` = K_e 2 pi / lead). Other columns are ignored.

Units go in the header in brackets, ``x[mm]``, ``alpha[deg]``, ``F1[kN]``; without brackets a
column is in the SI default of :data:`DEFAULT_UNITS` (s, m, rad, N, A). A unit the column's
quantity does not take (``x[deg]``) is an error.

Checks, each a :class:`MeasuredDataError` naming the file, the row (1-based data row, the
header not counted) and the column: missing columns, a value that is not a number, NaN or inf,
time not strictly increasing. Non-uniform time steps (more than :data:`UNIFORM_RTOL` from the
median step) are resampled linearly onto the median step, and the result says so
(``MeasuredData.resampled``). Nothing is returned, or written by a caller, on error.

Velocities and accelerations come from the logged positions by a Savitzky–Golay filter
(:data:`SG_WINDOW` samples, polynomial order :data:`SG_ORDER`; the pose itself and the forces
are smoothed by the same filter so that every signal sees the same frequency response). The
filter is centred, so it has no delay (zero phase); its -3 dB bandwidth, from its frequency
response (:func:`sg_bandwidth`), is 14.3 Hz at 200 Hz with the defaults. The first and last M
samples (the window is 2M + 1), where the filter would extrapolate, are dropped.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .description.robot import Robot
from .errors import InputError
from .force_data import TrainingData

#: The quantity of each column family and its default (SI) unit.
DEFAULT_UNITS = {"time": "s", "length": "m", "angle": "rad", "force": "N", "current": "A"}
#: Accepted units per quantity and their factor to the SI default.
UNIT_FACTORS = {
    "time": {"s": 1.0, "ms": 1e-3},
    "length": {"m": 1.0, "mm": 1e-3, "um": 1e-6},
    "angle": {"rad": 1.0, "mrad": 1e-3, "deg": math.pi / 180.0},
    "force": {"N": 1.0, "kN": 1e3},
    "current": {"A": 1.0, "mA": 1e-3},
}
POSE_COLUMNS = ("x", "y", "z", "alpha", "beta")
SLIDER_COLUMNS = tuple(f"s{k}" for k in range(1, 7))
FORCE_COLUMNS = tuple(f"F{k}" for k in range(1, 7))
CURRENT_COLUMNS = tuple(f"i{k}" for k in range(1, 7))
_QUANTITY = {"t": "time", **{c: "length" for c in ("x", "y", "z", *SLIDER_COLUMNS)},
             "alpha": "angle", "beta": "angle", **{c: "force" for c in FORCE_COLUMNS},
             **{c: "current" for c in CURRENT_COLUMNS}}
#: Relative deviation of a time step from the median above which the log is resampled.
UNIFORM_RTOL = 1e-3
#: Savitzky–Golay window [samples] (odd) and polynomial order. Window 15 at 200 Hz (-3 dB at
#: 14 Hz): the closed loop's forces and motion have content at 5-20 Hz that a narrower filter
#: distorts differently in the smoother and the differentiators. On a 10 s log of the
#: mismatched plant with ideal sensors the physics model's held-out residual was 0.45 N with
#: window 61, 0.24 N with 31, 0.15 N with 21 and 0.10 N with 15 (docs/identification.md).
SG_WINDOW = 15
SG_ORDER = 3
_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[\s*([^\]]*?)\s*\])?\s*$")


class MeasuredDataError(InputError):
    """A measured-data file breaks the schema.

    Attributes:
        path: The file.
        row: 1-based data row (header not counted), or ``None`` for a file-level problem.
        column: The column's name, or ``None``.
    """

    def __init__(self, path: str | Path, message: str, row: int | None = None,
                 column: str | None = None):
        where = "".join([f", row {row}" if row is not None else "",
                         f", column {column!r}" if column is not None else ""])
        super().__init__(f"{path}{where}: {message}")
        self.path = str(path)
        self.row = row
        self.column = column


@dataclass(frozen=True)
class MeasuredData:
    """One checked log, in SI units, with filtered rates and accelerations.

    Attributes:
        name: Label (the file's stem).
        t: Times (N,) [s], uniform.
        poses: Platform poses (N, 5) [m, rad] (smoothed).
        vel: Task rates (N, 5) [m/s, rad/s] (Savitzky–Golay derivative).
        acc: Task accelerations (N, 5) [m/s^2, rad/s^2].
        forces: Slider forces (N, 6) [N] (smoothed), as logged or from the currents.
        source: ``"forces"`` (F columns) or ``"currents"`` (i columns).
        position_source: ``"pose"`` or ``"sliders"``.
        resampled: Whether the time steps were non-uniform and the log was resampled.
        filter: The filter's description (window, order, step, bandwidth, trimmed samples).
    """

    name: str
    t: np.ndarray = field(repr=False)
    poses: np.ndarray = field(repr=False)
    vel: np.ndarray = field(repr=False)
    acc: np.ndarray = field(repr=False)
    forces: np.ndarray = field(repr=False)
    source: str
    position_source: str
    resampled: bool
    filter: dict = field(repr=False)

    def as_training_data(self) -> TrainingData:
        """The log as identification data (:class:`~pusupu.force_data.TrainingData`)."""
        return TrainingData(name=self.name, t=self.t, poses=self.poses, forces=self.forces,
                            vel=self.vel, acc=self.acc)

    def describe(self) -> dict:
        """JSON-friendly description (no arrays)."""
        return {"name": self.name, "samples": int(self.t.size), "source": self.source,
                "position_source": self.position_source, "resampled": self.resampled,
                "filter": self.filter}


def _read_table(path: Path) -> tuple[list[str], list[list[str]] | dict[str, np.ndarray]]:
    if path.suffix.lower() == ".parquet":
        try:
            import pyarrow.parquet as pq
        except ImportError as exc:  # pragma: no cover - pyarrow is an optional dependency
            raise MeasuredDataError(path, "reading Parquet needs pyarrow (pip install "
                                    "pyarrow), or write the log as CSV") from exc
        table = pq.read_table(path)
        return list(table.column_names), {n: table.column(n).to_numpy(zero_copy_only=False)
                                          for n in table.column_names}
    if path.suffix.lower() != ".csv":
        raise MeasuredDataError(path, "expected a .csv or .parquet file")
    with path.open(newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise MeasuredDataError(path, "the file is empty (no header)")
    return [h.strip() for h in rows[0]], rows[1:]


def _columns(path: Path, header: list[str]) -> dict[str, tuple[int, float, str]]:
    """Known column name -> (index, factor to SI, header text)."""
    out: dict[str, tuple[int, float, str]] = {}
    for i, text in enumerate(header):
        m = _HEADER.match(text)
        if m is None or m.group(1) not in _QUANTITY:
            continue
        name, unit = m.group(1), m.group(2)
        qty = _QUANTITY[name]
        unit = DEFAULT_UNITS[qty] if unit is None or unit == "" else unit
        if unit not in UNIT_FACTORS[qty]:
            raise MeasuredDataError(path, f"unit {unit!r} is not a {qty} unit; use one of "
                                    f"{', '.join(UNIT_FACTORS[qty])}", column=text)
        if name in out:
            raise MeasuredDataError(path, "column given twice", column=text)
        out[name] = (i, UNIT_FACTORS[qty][unit], text)
    return out


def _values(path: Path, table, cols: dict, names: tuple[str, ...]) -> np.ndarray:
    """The named columns (N, k) in SI units, every entry a finite number."""
    out = []
    for name in names:
        i, factor, text = cols[name]
        if isinstance(table, dict):
            raw = table[list(table)[i]]
            try:
                v = np.asarray(raw, dtype=float)
            except (TypeError, ValueError):
                r0 = next(r for r, x in enumerate(raw) if not _is_number(x))
                raise MeasuredDataError(path, f"{raw[r0]!r} is not a number", r0 + 1,
                                        text) from None
        else:
            v = np.empty(len(table))
            for r, row in enumerate(table):
                if i >= len(row):
                    raise MeasuredDataError(path, "the row has too few fields", r + 1, text)
                try:
                    v[r] = float(row[i])
                except ValueError:
                    raise MeasuredDataError(path, f"{row[i]!r} is not a number", r + 1,
                                            text) from None
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise MeasuredDataError(path, f"{v[bad[0]]} (NaN or inf); drop or fill the row",
                                    int(bad[0]) + 1, text)
        out.append(v * factor)
    return np.stack(out, axis=1)


def _is_number(x: object) -> bool:
    try:
        float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return False
    return True


def _pose_from_sliders(robot: Robot, s: np.ndarray, iterations: int = 12) -> np.ndarray:
    """Least-squares forward kinematics (Gauss–Newton): encoders disagree by their quantum."""
    x = np.tile(np.asarray(robot.params.geometry.home_pose, dtype=float), (s.shape[0], 1))
    for _ in range(iterations):
        mot = robot.motion(x, check=False)
        J = mot.jacobian
        JT = np.swapaxes(J, 1, 2)
        rhs = np.einsum("nij,nj->ni", JT, s - mot.sliders)[..., None]
        x = x + np.linalg.solve(JT @ J, rhs)[..., 0]
    robot.motion(x, check=True)  # the named workspace error if a pose is outside
    return x


def sg_bandwidth(window: int, order: int, dt: float) -> float:
    """The -3 dB bandwidth [Hz] of the Savitzky–Golay smoother, from its frequency response.

    (Schafer's closed form (p + 1) / (3.2 M - 4.6), which this module used to quote, read as a
    fraction of the sampling rate gives 18.4 Hz for the defaults at 200 Hz; the response
    itself crosses -3 dB at 6.9 Hz.)

    Args:
        window: Window [samples] (odd).
        order: Polynomial order.
        dt: Sampling period [s].
    """
    from scipy.signal import freqz, savgol_coeffs

    f, h = freqz(savgol_coeffs(window, order), worN=1 << 14, fs=1.0 / dt)
    below = np.flatnonzero(np.abs(h) < 1.0 / math.sqrt(2.0))
    return float(f[below[0]]) if below.size else 0.5 / dt


def load_measured_data(path: str | Path, robot: Robot, window: int = SG_WINDOW,
                       order: int = SG_ORDER) -> MeasuredData:
    """Read, check and filter one log (CSV or Parquet) of the schema above.

    Args:
        path: The file.
        robot: The model robot (forward kinematics, force per ampere).
        window: Savitzky–Golay window [samples], odd, > order + 1.
        order: Polynomial order (>= 2: the accelerations are its second derivative).

    Returns:
        The checked data in SI units.

    Raises:
        MeasuredDataError: A schema violation (the message names the row and column).
        WorkspaceError: A pose outside the workspace.
    """
    from scipy.signal import savgol_filter

    p = Path(path)
    if not p.is_file():
        raise MeasuredDataError(p, "no such file")
    if window % 2 == 0 or order < 2 or window <= order + 1:
        raise MeasuredDataError(p, f"Savitzky–Golay window {window} must be odd and above "
                                f"order + 1 with order >= 2 (order {order})")
    header, table = _read_table(p)
    cols = _columns(p, header)
    if "t" not in cols:
        raise MeasuredDataError(p, "missing the time column 't'", column="t")
    pos_names = POSE_COLUMNS if all(c in cols for c in POSE_COLUMNS) else SLIDER_COLUMNS
    for names, what in ((pos_names, "the pose x, y, z, alpha, beta or the sliders s1..s6"),):
        missing = [c for c in names if c not in cols]
        if missing:
            raise MeasuredDataError(p, f"missing {what}", column=missing[0])
    force_names = FORCE_COLUMNS if all(c in cols for c in FORCE_COLUMNS) else CURRENT_COLUMNS
    missing = [c for c in force_names if c not in cols]
    if missing:
        raise MeasuredDataError(p, "missing the forces F1..F6 or the currents i1..i6",
                                column=missing[0])
    n_rows = len(table[list(table)[0]]) if isinstance(table, dict) else len(table)
    if n_rows < window + 2:
        raise MeasuredDataError(p, f"{n_rows} rows; the filter needs at least {window + 2}")
    t = _values(p, table, cols, ("t",))[:, 0]
    dt_all = np.diff(t)
    if np.any(dt_all <= 0):
        r = int(np.argmax(dt_all <= 0)) + 2
        raise MeasuredDataError(p, f"time is not strictly increasing ({t[r - 2]:g} then "
                                f"{t[r - 1]:g} s)", r, cols["t"][2])
    pos = _values(p, table, cols, pos_names)
    F = _values(p, table, cols, force_names)
    if force_names == CURRENT_COLUMNS:
        F = F * robot.params.motor.force_per_amp
    dt = float(np.median(dt_all))
    resampled = bool(np.max(np.abs(dt_all - dt)) > UNIFORM_RTOL * dt)
    if resampled:
        tu = t[0] + dt * np.arange(int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1)
        pos = np.stack([np.interp(tu, t, c) for c in pos.T], axis=1)
        F = np.stack([np.interp(tu, t, c) for c in F.T], axis=1)
        t = tu
    pose = _pose_from_sliders(robot, pos) if pos_names == SLIDER_COLUMNS else pos
    kw = {"window_length": window, "polyorder": order, "axis": 0, "delta": dt}
    smooth = savgol_filter(pose, deriv=0, **kw)
    vel = savgol_filter(pose, deriv=1, **kw)
    acc = savgol_filter(pose, deriv=2, **kw)
    Fs = savgol_filter(F, deriv=0, **kw)
    m = window // 2
    keep = slice(m, t.size - m)
    flt = {"kind": "savitzky-golay", "window": window, "order": order, "step_s": dt,
           "bandwidth_hz": sg_bandwidth(window, order, dt), "delay_s": 0.0,
           "trimmed_each_end": m, "forces_smoothed": True}
    return MeasuredData(name=p.stem, t=t[keep], poses=smooth[keep], vel=vel[keep],
                        acc=acc[keep], forces=Fs[keep],
                        source="forces" if force_names == FORCE_COLUMNS else "currents",
                        position_source="pose" if pos_names == POSE_COLUMNS else "sliders",
                        resampled=resampled, filter=flt)
