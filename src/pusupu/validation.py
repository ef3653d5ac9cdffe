"""Argument checks shared by every layer: shapes and finiteness of array inputs, memory."""

from __future__ import annotations

import os

import numpy as np

from .errors import InputError, SettingError


def as_batch(value: object, width: int, name: str) -> tuple[np.ndarray, bool]:
    """Return ``value`` as a float array of shape (N, width) and whether it was a single row.

    Args:
        value: Array-like of shape (width,) or (N, width).
        width: Required number of columns.
        name: Argument name quoted in errors.

    Raises:
        InputError: Complex or non-numeric data, wrong shape, or a NaN/inf entry (the message
            names the sample and column).
    """
    try:
        arr = np.asarray(value)
    except ValueError as exc:  # a ragged list
        raise InputError(f"{name}: cannot convert to a float array ({exc})") from exc
    if arr.dtype.kind == "c":  # a float conversion would keep the real part, only warning
        raise InputError(f"{name}: complex values; expected real numbers")
    try:
        arr = arr.astype(float, copy=False)
    except (TypeError, ValueError) as exc:  # text, None, objects that are not numbers
        raise InputError(f"{name}: cannot convert to a float array ({exc})") from exc
    given_shape = arr.shape
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InputError(f"{name}: expected shape ({width},) or (N, {width}), got "
                         f"{given_shape}")
    if arr.shape[0] == 0:
        raise InputError(f"{name}: empty batch (0 samples)")
    check_finite(arr, name)
    return arr, single


def check_finite(arr: np.ndarray, name: str) -> None:
    """Raise :class:`InputError` naming the first non-finite entry of a 2-D array."""
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = np.argwhere(bad)[0]
        where = f"sample {idx[0]}, column {idx[1]}" if arr.ndim == 2 else f"index {tuple(idx)}"
        raise InputError(f"{name}: non-finite value {arr[tuple(idx)]} at {where}")


def available_memory() -> int | None:
    """Memory this process may still allocate [bytes] (``MemAvailable``), or ``None``."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def require_memory(count: int, bytes_each: float, field: str, what: str,
                   hint: str = "") -> None:
    """Refuse, before allocating, a batch that needs more memory than is available.

    Args:
        count: Items in the batch (samples, steps, ...).
        bytes_each: Peak memory per item [bytes] (measured; the callers say how).
        field: The argument that sets ``count`` (named in the error).
        what: The items, e.g. ``"trajectory samples"``.
        hint: What to do instead (appended to the message).

    Raises:
        SettingError: ``count * bytes_each`` exceeds the available memory (when known).
    """
    need = count * bytes_each
    free = available_memory()
    if free is not None and need > free:
        raise SettingError(field, f"{count} {what} need about {need / 1e9:.3g} GB, more than "
                           f"the {free / 1e9:.3g} GB available" + (f": {hint}" if hint else ""))
