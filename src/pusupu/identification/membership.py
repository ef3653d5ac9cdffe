r"""Symmetric triangular membership functions on a uniform grid, Eq. (37).

On an input normalised to :math:`u \in [0, 1]`, the :math:`K` fuzzy sets of one input are

.. math:: \mu_j(u) = \max\{0,\ 1 - |u - a_j| / b\},\quad a_j = \frac{j}{K-1},\quad
          b = \frac{1}{K-1},\quad j = 0, \dots, K-1

(Eq. (37) with 0-based :math:`j`; the paper's ``max`` omits the 0). At most two adjacent sets
are nonzero at any :math:`u`, and they sum to 1. A grid over :math:`n` inputs therefore fires
at most :math:`2^n` rules per sample: the corners of the grid cell that holds the sample.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .exceptions import IdentificationError

TNORMS: tuple[str, ...] = ("minimum", "product")


def triangular_memberships(u: np.ndarray | float, k: int) -> np.ndarray:
    """Evaluate all ``k`` triangles of Eq. (37) at normalised points.

    This is the dense reference form; the models use :func:`cell_coordinates` instead.

    Args:
        u: Normalised input(s) in [0, 1], any shape ``S``.
        k: Number of fuzzy sets, at least 2.

    Returns:
        Membership degrees in [0, 1], of shape ``S + (k,)``.
    """
    k = check_partitions(k, 1)[0]
    centres = np.arange(k) / (k - 1)  # a_j
    width = 1.0 / (k - 1)  # b
    u = np.asarray(u, dtype=float)[..., None]
    return np.maximum(0.0, 1.0 - np.abs(u - centres) / width)


def cell_coordinates(u: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Locate normalised points in the grid: lower set index and position in the cell.

    Args:
        u: Normalised inputs in [0, 1], of shape (N, n).
        sizes: Fuzzy sets per input ``K_i``, integer array of shape (n,).

    Returns:
        ``(j0, t)``, both of shape (N, n): ``j0`` (int64) is the 0-based index of the lower of
        the two active sets, in [0, K_i - 2]; ``t`` in [0, 1] is the position between their
        centres, so that :math:`\mu_{j0} = 1 - t` and :math:`\mu_{j0+1} = t`.
    """
    s = u * (sizes - 1)
    j0 = np.minimum(s.astype(np.int64), sizes - 2)  # s >= 0, so truncation is floor
    return j0, s - j0


def corner_bits(n: int) -> np.ndarray:
    """Offsets of the :math:`2^n` corners of a grid cell.

    Args:
        n: Number of inputs.

    Returns:
        Array of 0/1 of shape (2**n, n); row ``c`` holds the bits of ``c``, most significant
        first, so corner 0 is the lower corner.
    """
    c = np.arange(2**n)[:, None]
    return ((c >> np.arange(n - 1, -1, -1)) & 1).astype(np.int64)


def corner_memberships(t: np.ndarray, bits: np.ndarray) -> np.ndarray:
    """Per-input membership degrees of each cell corner.

    Args:
        t: Positions in the cells, of shape (..., n).
        bits: Corner offsets from :func:`corner_bits`, of shape (C, n).

    Returns:
        Degrees of shape (..., C, n): ``t`` where the corner is the upper set, ``1 - t`` else.
    """
    t = t[..., None, :]
    return np.where(bits.astype(bool), t, 1.0 - t)


def combine(memberships: np.ndarray, tnorm: str) -> np.ndarray:
    """Rule firing strengths from per-input degrees (the AND of Eq. (38)).

    Args:
        memberships: Degrees of shape (..., n).
        tnorm: ``"product"`` or ``"minimum"``.

    Returns:
        Firing strengths :math:`w_i` of shape (...,).
    """
    if tnorm == "product":
        return memberships.prod(axis=-1)
    return memberships.min(axis=-1)


def check_tnorm(tnorm: str) -> str:
    """Validate a t-norm name.

    Args:
        tnorm: ``"product"`` (default of the models) or ``"minimum"``.

    Returns:
        The validated name.

    Raises:
        IdentificationError: If the name is unknown.
    """
    if tnorm not in TNORMS:
        raise IdentificationError(
            f"unknown t-norm {tnorm!r}; expected one of {', '.join(map(repr, TNORMS))}")
    return tnorm


def check_partitions(partitions: int | Sequence[int], n: int,
                     names: Sequence[str] | None = None) -> tuple[int, ...]:
    """Validate fuzzy-set counts and expand a single count to every input.

    Args:
        partitions: ``K`` for every input, or one ``K_i`` per input.
        n: Number of inputs.
        names: Input names, used in messages.

    Returns:
        Tuple of ``n`` Python ints, each at least 2.

    Raises:
        IdentificationError: If a count is not an integer, is below 2, or the sequence does
            not have ``n`` entries.
    """
    seq = [partitions] * n if np.ndim(partitions) == 0 else list(partitions)  # type: ignore[arg-type]
    if len(seq) != n:
        raise IdentificationError(
            f"partitions has {len(seq)} entries but there are {n} inputs; give one K per "
            "input or a single int")
    out = []
    for i, k in enumerate(seq):
        label = f"input {names[i]!r}" if names is not None else f"input {i}"
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
            raise IdentificationError(f"partitions for {label} must be an int, got {k!r}")
        if k < 2:
            raise IdentificationError(
                f"partitions for {label} is {k}; a grid needs at least K = 2 fuzzy sets")
        out.append(int(k))
    return tuple(out)
