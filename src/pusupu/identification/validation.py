"""Shape and finiteness checks of the arrays handed to the identification layer."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InputError


def as_matrix(array: object, what: str, n_columns: int | None = None,
              column_names: Sequence[str] | None = None) -> np.ndarray:
    """Return ``array`` as a finite float64 matrix, or raise a precise :class:`InputError`.

    Args:
        array: Array-like of shape (N, n_columns).
        what: Name of the argument, used in messages (e.g. ``"poses"``).
        n_columns: Expected number of columns, or ``None`` for any.
        column_names: Column names, used in messages.

    Returns:
        A float64 array of shape (N, n_columns) (a view when no conversion is needed).

    Raises:
        InputError: If the array is complex or not numbers (see :func:`real_array`), is not
            2-D, has the wrong number of columns, has no row, or holds NaN or inf (the message
            names the first bad sample and column).
    """
    a = real_array(array, what)
    expected = f"(N, {n_columns})" if n_columns is not None else "(N, n)"
    if a.ndim != 2 or (n_columns is not None and a.shape[1] != n_columns):
        raise InputError(f"{what} must have shape {expected}, got {a.shape}")
    if a.shape[0] == 0:
        raise InputError(f"{what} must have at least one sample, got shape {a.shape}")
    check_finite(a, what, column_names)
    return a


def real_array(array: object, what: str) -> np.ndarray:
    """Return ``array`` as float64, refusing complex and non-numeric data by name.

    NumPy's own float conversion drops an imaginary part with only a ``ComplexWarning``, and
    fails on text or ragged lists with a bare ``TypeError``/``ValueError`` that does not say
    which argument was wrong.

    Args:
        array: Array-like of any shape.
        what: Name of the argument, used in messages (e.g. ``"poses"``).

    Returns:
        A float64 array of the same shape (the array itself when it already is float64).

    Raises:
        InputError: If the data are complex, or are not numbers.
    """
    try:
        a = np.asarray(array)
    except ValueError as exc:  # a ragged list
        raise InputError(f"{what} must be an array of real numbers ({exc})") from None
    if a.dtype.kind == "c":
        raise InputError(f"{what} must be real numbers, got complex values")
    try:
        return a.astype(float, copy=False)
    except (TypeError, ValueError) as exc:  # text, or objects that are not real numbers
        raise InputError(f"{what} must be an array of real numbers ({exc})") from None


def check_finite(a: np.ndarray, what: str, column_names: Sequence[str] | None) -> None:
    """Raise :class:`InputError` naming the first NaN or inf entry of a matrix.

    Args:
        a: Float array of shape (N, n).
        what: Name of the argument, used in messages.
        column_names: Column names, used in messages.

    Raises:
        InputError: If an entry is NaN or inf.
    """
    bad = ~np.isfinite(a)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        name = f"{column_names[col]!r}" if column_names is not None else str(col)
        raise InputError(f"{what} holds {a[row, col]} at sample {row}, column {name} "
                         f"({int(bad.sum())} non-finite entries in all); remove or repair "
                         "those samples")


def check_pair(inputs: np.ndarray, outputs: np.ndarray, input_what: str,
               output_what: str) -> None:
    """Check that inputs and outputs have the same number of samples.

    Args:
        inputs: Array of shape (N, n).
        outputs: Array of shape (M, ...).
        input_what: Name of the inputs argument.
        output_what: Name of the outputs argument.

    Raises:
        InputError: If N != M.
    """
    if inputs.shape[0] != outputs.shape[0]:
        raise InputError(f"{input_what} has {inputs.shape[0]} samples but {output_what} has "
                         f"{outputs.shape[0]}; they must have the same number of rows")
