"""Argument checks shared by every layer: shapes and finiteness of array inputs."""

from __future__ import annotations

import numpy as np

from .errors import InputError


def as_batch(value: object, width: int, name: str) -> tuple[np.ndarray, bool]:
    """Return ``value`` as a float array of shape (N, width) and whether it was a single row.

    Args:
        value: Array-like of shape (width,) or (N, width).
        width: Required number of columns.
        name: Argument name quoted in errors.

    Raises:
        InputError: Wrong shape, or a NaN/inf entry (the message names the sample and column).
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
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
