"""The ``.npz`` file format of identified models (arrays + one JSON metadata string).

Floats are stored in binary (float64), so a load reproduces predictions bit for bit. No
pickles: files load with ``allow_pickle=False``.
"""

from __future__ import annotations

import json
import os
import tokenize
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..io import atomic_open, dumps
from .exceptions import IdentificationError
from .metrics import FitMetrics
from .rule_base import RuleBase

FORMAT = "pusupu.ts_fuzzy"
VERSION = 1


def npz_path(path: str | os.PathLike) -> Path:
    """The path numpy writes for ``path``: ``.npz`` appended when missing.

    Args:
        path: Requested file path.

    Returns:
        The actual path.
    """
    p = Path(path)
    return p if p.suffix == ".npz" else p.with_name(p.name + ".npz")


def save_models(path: str | os.PathLike, rule_base: RuleBase, consequents: np.ndarray,
                output_names: Sequence[str], output_units: Sequence[str],
                train_metrics: Sequence[FitMetrics | None], fit_time_s: float | None) -> Path:
    """Write models sharing one rule base to an ``.npz`` file.

    Args:
        path: File path (``.npz`` is appended when missing).
        rule_base: The shared rule base.
        consequents: Consequents of shape (R, n_active + 1, m).
        output_names: Names of the m outputs.
        output_units: Units of the m outputs.
        train_metrics: Training metrics per output (None entries allowed).
        fit_time_s: Wall time of the fit in [s], or None.

    Returns:
        The path written (atomically: a temporary file renamed over it).

    Raises:
        OutputError: The file cannot be written.
    """
    meta = {"format": FORMAT, "version": VERSION, **rule_base.to_metadata(),
            "output_names": list(output_names), "output_units": list(output_units),
            "train_metrics": [m.to_dict() if m is not None else None for m in train_metrics],
            "fit_time_s": fit_time_s}
    out = npz_path(path)
    with atomic_open(out) as f:
        np.savez(f, meta=np.array(dumps(meta, indent=None)), consequents=consequents,
                 **rule_base.to_arrays())  # type: ignore[arg-type]
    return out


def load_models(path: str | os.PathLike) -> tuple[RuleBase, np.ndarray, dict]:
    """Read a file written by :func:`save_models`.

    Args:
        path: File path.

    Returns:
        ``(rule_base, consequents of shape (R, n_active + 1, m), metadata)``; the metadata's
        ``train_metrics`` entries are :class:`FitMetrics` or None.

    Raises:
        IdentificationError: The file is missing or unreadable, is not a pusupu T-S model file
            of a known version, or is malformed (the message names the file).
    """
    p = npz_path(path)
    try:
        f = np.load(p, allow_pickle=False)
        if not isinstance(f, np.lib.npyio.NpzFile):  # a .npy file: an array, no context manager
            raise IdentificationError(f"{p}: holds one array, not a pusupu T-S model file")
        with f:
            arrays = {k: f[k] for k in f.files}
    except (OSError, ValueError, EOFError, SyntaxError, tokenize.TokenError,
            zipfile.BadZipFile) as exc:  # numpy's header parser raises the middle two
        if isinstance(exc, IdentificationError):
            raise
        raise IdentificationError(f"{p}: cannot read the T-S model file ({exc})") from exc
    try:
        meta = json.loads(str(arrays.pop("meta")))
        ok = isinstance(meta, dict) and meta.get("format") == FORMAT
    except (KeyError, ValueError):
        ok = False
    if not ok:
        raise IdentificationError(f"{p} is not a pusupu T-S fuzzy model file")
    if meta.get("version") != VERSION:
        raise IdentificationError(f"{p} has format version {meta.get('version')!r}; this pusupu "
                                  f"reads version {VERSION}")
    try:
        meta["train_metrics"] = [FitMetrics(**m) if m is not None else None
                                 for m in meta["train_metrics"]]
        return RuleBase.from_arrays(arrays, meta), arrays["consequents"], meta
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        if isinstance(exc, IdentificationError):
            raise
        raise IdentificationError(f"{p}: a malformed T-S model file ({type(exc).__name__}: "
                                  f"{exc})") from None
