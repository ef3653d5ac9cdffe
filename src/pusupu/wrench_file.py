r"""An external wrench on the platform as a time profile: a TOML or CSV file.

The wrench is in the fixed frame A: the force [N] acts at the platform origin O_B, the moment
[N m] is about O_B (the convention of :class:`pusupu.dynamics.PlatformWrench` and of the paper's
F and M). Between samples it is interpolated linearly; before the first and after the last
sample it holds the end value.

TOML (columns as arrays)::

    t = [0.0, 1.0, 1.01, 7.0]      # [s], from 0, strictly increasing
    fx = [0.0, 0.0, 50.0, 50.0]    # [N]
    fy = [0.0, 0.0, 0.0, 0.0]
    fz = [0.0, 0.0, -20.0, -20.0]
    mx = [0.0, 0.0, 0.0, 0.0]      # [N m]
    my = [0.0, 0.0, 0.0, 0.0]
    mz = [0.0, 0.0, 5.0, 5.0]

CSV: a header ``t,fx,fy,fz,mx,my,mz`` (any column order) and one row per sample. Every failure
is an :class:`~pusupu.errors.InputError` naming the file, the column and the row.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Columns of a wrench file: time [s], force at O_B [N], moment about O_B [N m], frame A.
COLUMNS = ("t", "fx", "fy", "fz", "mx", "my", "mz")
#: Largest wrench file read [bytes].
MAX_FILE_BYTES = 50_000_000


@dataclass(frozen=True, eq=False)
class WrenchProfile:
    """A sampled external wrench on the platform.

    Attributes:
        t: Sample times (N,) [s], from 0, strictly increasing.
        wrench: Force (N, 0:3) [N] at O_B and moment (N, 3:6) [N m] about O_B, frame A.
        source: The file it was read from (quoted in errors), or ``""``.
    """

    t: np.ndarray
    wrench: np.ndarray
    source: str = ""

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """The wrench at times t (M,) [s]: (M, 6), linear between samples, held beyond."""
        t = np.asarray(t, dtype=float)
        return np.stack([np.interp(t, self.t, self.wrench[:, j]) for j in range(6)], axis=1)


def _columns_toml(path: Path, text: str) -> dict[str, list]:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
    unknown = sorted(set(data) - set(COLUMNS))
    if unknown:
        raise InputError(f"{path}: unknown key(s) {unknown}; expected the columns {COLUMNS}")
    cols = {}
    for name in COLUMNS:
        if name not in data:
            raise InputError(f"{path}: missing column {name!r} (expected {COLUMNS})")
        if not isinstance(data[name], list):
            raise InputError(f"{path}: column {name!r}: expected an array, got "
                             f"{type(data[name]).__name__}")
        cols[name] = data[name]
    return cols


def _columns_csv(path: Path, text: str) -> dict[str, list]:
    rows = list(csv.reader(io.StringIO(text)))
    rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise InputError(f"{path}: empty file (expected a header {','.join(COLUMNS)})")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in COLUMNS if c not in header]
    unknown = [h for h in header if h not in COLUMNS]
    if missing or unknown or len(set(header)) != len(header):
        raise InputError(f"{path}: header {header}: expected the columns {list(COLUMNS)} once "
                         f"each (missing {missing}, unknown {unknown})")
    cols: dict[str, list] = {c: [] for c in COLUMNS}
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(f"{path}: row {i}: expected {len(header)} values, got {len(row)}")
        for name, value in zip(header, row, strict=True):
            try:
                cols[name].append(float(value))
            except ValueError:
                raise InputError(f"{path}: row {i}, column {name!r}: not a number: "
                                 f"{value!r:.40}") from None
    return cols


def read_wrench(path: str | Path) -> WrenchProfile:
    """Read and validate a wrench file (TOML or CSV by its suffix).

    Raises:
        InputError: Unreadable file, unknown suffix, missing or unknown columns, columns of
            different lengths, a non-finite value (named by column and sample), or times that
            do not start at 0 or do not increase.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".toml", ".csv"):
        raise InputError(f"{p}: a wrench file is .toml or .csv, got {p.suffix!r}")
    try:
        if p.stat().st_size > MAX_FILE_BYTES:
            raise InputError(f"{p}: larger than {MAX_FILE_BYTES} bytes")
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read the wrench file ({exc})") from None
    cols = _columns_toml(p, text) if suffix == ".toml" else _columns_csv(p, text)
    n = len(cols["t"])
    if n < 1:
        raise InputError(f"{p}: no samples")
    arrays = {}
    for name in COLUMNS:
        values = cols[name]
        if len(values) != n:
            raise InputError(f"{p}: column {name!r} has {len(values)} values, 't' has {n}")
        for k, v in enumerate(values):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"{p}: column {name!r}, sample {k + 1}: expected a finite "
                                 f"number, got {v!r:.40}")
        arrays[name] = np.asarray(values, dtype=float)
    t = arrays["t"]
    if t[0] != 0.0:
        raise InputError(f"{p}: column 't' must start at 0 s, got {t[0]:g} s")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise InputError(f"{p}: column 't' must increase: sample {k + 1} ({t[k]:g} s) after "
                         f"sample {k} ({t[k - 1]:g} s)")
    w = np.stack([arrays[c] for c in COLUMNS[1:]], axis=1)
    t.setflags(write=False)
    w.setflags(write=False)
    return WrenchProfile(t=t, wrench=w, source=str(p))
