"""Recorded signals of one closed-loop run (:class:`SimulationResult`) and its file format."""

from __future__ import annotations

import json
import math
import tokenize
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, SettingError
from ..io import atomic_open, dumps
from .settings import SimulationSettings

_ARRAY_FIELDS = ("t", "pose_desired", "pose_actual", "slider_ref", "sliders", "forces_actual",
                 "forces_theory", "internal_direction", "command6", "currents",
                 "closure_residual")


@dataclass(frozen=True)
class SimulationResult:
    """Recorded signals of one run, sampled every ``settings.record_dt`` seconds.

    Attributes:
        t: Times of shape (M,) [s].
        pose_desired: Desired poses (M, 5) [m, rad].
        pose_actual: Platform poses of the plant (M, 5) [m, rad].
        slider_ref: Slider references from the inverse kinematics of the desired pose (M, 6)
            [m] (branch 6 is force controlled; its reference is only for comparison).
        sliders: Slider positions of the plant (M, 6) [m].
        forces_actual: Ball-screw forces on the sliders (M, 6) [N].
        forces_theory: Kane minimum-norm forces along the desired trajectory (M, 6) [N].
        internal_direction: Unit internal-force direction along the desired path (M, 6).
        command6: Branch-6 force command as it reaches the actuator (after the delay) (M,) [N].
        currents: q-axis currents (M, 6) [A].
        closure_residual: Largest loop-closure gap (M,) [m].
        settings: The run's settings.
        robot_fingerprint: :func:`robot_fingerprint` of the simulated robot.
        wall_s: Wall time of the run [s].
        completed: False when the run stopped on divergence (then ``error`` says why).
        error: The divergence message, or "".
        feedback_clamped_steps: Control periods whose T–S feedback input (the measured pose)
            was outside the model's training range and was clamped (fuzzy-PI only).
        feedback_uncovered_steps: Control periods whose T–S input fired no stored rule.
        saturated_steps: Control periods in which each drive sat on its current or voltage
            limit (6 ints; zeros without ``settings.saturation``).
        first_saturation: Time of each drive's first saturated step [s], ``None`` if never
            (6 values).
    """

    t: np.ndarray
    pose_desired: np.ndarray = field(repr=False)
    pose_actual: np.ndarray = field(repr=False)
    slider_ref: np.ndarray = field(repr=False)
    sliders: np.ndarray = field(repr=False)
    forces_actual: np.ndarray = field(repr=False)
    forces_theory: np.ndarray = field(repr=False)
    internal_direction: np.ndarray = field(repr=False)
    command6: np.ndarray = field(repr=False)
    currents: np.ndarray = field(repr=False)
    closure_residual: np.ndarray = field(repr=False)
    settings: SimulationSettings = field(default_factory=SimulationSettings)
    robot_fingerprint: str = ""
    wall_s: float = 0.0
    completed: bool = True
    error: str = ""
    feedback_clamped_steps: int = 0
    feedback_uncovered_steps: int = 0
    saturated_steps: tuple[int, ...] = (0,) * 6
    first_saturation: tuple[float | None, ...] = (None,) * 6

    @property
    def realtime_factor(self) -> float:
        """Simulated time per wall time [-]."""
        sim = float(self.t[-1] - self.t[0]) + self.settings.record_dt if self.t.size else 0.0
        return sim / self.wall_s if self.wall_s > 0 else math.inf

    def save(self, path: str | Path) -> Path:
        """Write a lossless ``.npz`` (arrays bit-exact; settings as JSON), atomically.

        Raises:
            OutputError: The file cannot be written (the message names it).
        """
        p = Path(path)
        if p.suffix != ".npz":
            p = p.with_suffix(".npz")
        meta = {"settings": self.settings.to_dict(), "robot_fingerprint": self.robot_fingerprint,
                "wall_s": self.wall_s, "completed": self.completed, "error": self.error,
                "feedback_clamped_steps": self.feedback_clamped_steps,
                "feedback_uncovered_steps": self.feedback_uncovered_steps,
                "saturated_steps": list(self.saturated_steps),
                "first_saturation": list(self.first_saturation),
                "format": "pusupu.SimulationResult/1"}
        arrays = {k: getattr(self, k) for k in _ARRAY_FIELDS}
        # The viewer reads `pose` and `robot_fingerprint` directly.
        with atomic_open(p) as f:
            np.savez(f, meta=np.array(dumps(meta, indent=None)), pose=self.pose_actual,
                     robot_fingerprint=np.array(self.robot_fingerprint), **arrays)
        return p

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Read a file written by :meth:`save`.

        Raises:
            InputError: Missing or unreadable file, not a pusupu result, a missing field, an
                array of the wrong shape or type, or settings with missing, unknown or invalid
                keys (the message names the file and the field).
        """
        p = Path(path)
        try:
            z = np.load(p, allow_pickle=False)
            if not isinstance(z, np.lib.npyio.NpzFile):  # a .npy file: no context manager
                raise InputError(f"{p}: holds one array, not a pusupu simulation result")
            with z:
                if "meta" not in z:
                    raise InputError(f"{p}: not a pusupu simulation result (no 'meta' entry)")
                meta_text = str(z["meta"])
                missing = [k for k in _ARRAY_FIELDS if k not in z]
                if missing:
                    raise InputError(f"{p}: missing field(s) {missing}")
                arrays = {k: np.array(z[k]) for k in _ARRAY_FIELDS}
        # A damaged .npy header makes numpy's literal parser raise SyntaxError or TokenError.
        except (OSError, ValueError, EOFError, SyntaxError, tokenize.TokenError,
                zipfile.BadZipFile) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f"{p}: cannot read simulation result ({exc})") from exc
        meta = _read_meta(p, meta_text)
        try:
            settings = SimulationSettings.from_dict(meta["settings"], source="settings")
        except SettingError as exc:
            raise InputError(f"{p}: {exc}") from None
        _check_arrays(p, arrays)
        steps, first = _saturation_meta(p, meta)
        fields: dict[str, Any] = dict(arrays)
        return cls(**fields, settings=settings, robot_fingerprint=meta["robot_fingerprint"],
                   wall_s=meta["wall_s"], completed=meta["completed"], error=meta["error"],
                   feedback_clamped_steps=meta["feedback_clamped_steps"],
                   feedback_uncovered_steps=meta["feedback_uncovered_steps"],
                   saturated_steps=steps, first_saturation=first)


#: Metadata entries of a result file: type, and whether an older file may lack it (default).
_META = {"settings": (dict, None), "robot_fingerprint": (str, None), "wall_s": (float, None),
         "completed": (bool, None), "error": (str, None),
         "feedback_clamped_steps": (int, 0), "feedback_uncovered_steps": (int, 0)}
#: Columns of each array field (``None``: a 1-D series); every field has M rows.
_COLUMNS = {"t": None, "pose_desired": 5, "pose_actual": 5, "slider_ref": 6, "sliders": 6,
            "forces_actual": 6, "forces_theory": 6, "internal_direction": 6, "command6": None,
            "currents": 6, "closure_residual": None}


def _saturation_meta(p: Path, meta: dict[str, Any]) -> tuple[tuple[int, ...],
                                                               tuple[float | None, ...]]:
    """The saturation counts of a result file (zeros and ``None`` for a file without them)."""
    steps = meta.get("saturated_steps", [0] * 6)
    first = meta.get("first_saturation", [None] * 6)
    if not (isinstance(steps, list) and len(steps) == 6
            and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in steps)):
        raise InputError(f"{p}: field 'meta.saturated_steps': expected 6 counts >= 0, got "
                         f"{steps!r:.60}")
    if not (isinstance(first, list) and len(first) == 6 and all(
            v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)
                          and math.isfinite(v) and v >= 0) for v in first)):
        raise InputError(f"{p}: field 'meta.first_saturation': expected 6 times >= 0 [s] or "
                         f"null, got {first!r:.60}")
    return tuple(steps), tuple(None if v is None else float(v) for v in first)


def _read_meta(p: Path, text: str) -> dict[str, Any]:
    """The checked metadata of a result file (every entry of :data:`_META`, typed)."""
    try:
        meta = json.loads(text)
    except ValueError as exc:
        raise InputError(f"{p}: field 'meta': not JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise InputError(f"{p}: field 'meta': expected a JSON object, got "
                         f"{type(meta).__name__}")
    out: dict[str, Any] = {}
    for key, (kind, default) in _META.items():
        if key not in meta:
            if default is None:
                raise InputError(f"{p}: field 'meta.{key}': missing")
            out[key] = default
            continue
        v = meta[key]
        ok = (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
              if kind is float else isinstance(v, int) and not isinstance(v, bool) and v >= 0
              if kind is int else isinstance(v, kind))
        if not ok:
            raise InputError(f"{p}: field 'meta.{key}': expected {kind.__name__}, got {v!r:.60}")
        out[key] = float(v) if kind is float else v
    out.update({k: meta[k] for k in ("saturated_steps", "first_saturation") if k in meta})
    return out


def _check_arrays(p: Path, arrays: dict[str, np.ndarray]) -> None:
    """Every array numeric, of M rows and its field's columns."""
    m = arrays["t"].shape[0] if arrays["t"].ndim == 1 else -1
    for key, cols in _COLUMNS.items():
        a = arrays[key]
        want = (m,) if cols is None else (m, cols)
        if not np.issubdtype(a.dtype, np.number) or np.issubdtype(a.dtype, np.complexfloating):
            raise InputError(f"{p}: field '{key}': expected a real array, got dtype {a.dtype}")
        if m < 0 or a.shape != want:
            raise InputError(f"{p}: field '{key}': expected shape "
                             f"{('M',) if cols is None else ('M', cols)} with M = len(t), got "
                             f"{a.shape} (t has shape {arrays['t'].shape})")
