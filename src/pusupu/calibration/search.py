r"""The batch global search of a family's parameters, deterministic.

A resumed fit asks for the same points and finds them stored. A family's parameters live in the
unit cube (:meth:`~pusupu.calibration.hypotheses.Parameter.value` maps a coordinate to a setting,
on a log scale where declared). The search evaluates a scrambled Sobol design of ``initial``
points, then ``rounds`` rounds of ``per_round`` Sobol points in a box around the best point so far,
the box's half-width halving each round (0.25, 0.125, ... of the range): a space-filling start that
cannot miss a basin wider than the design's spacing, then a zoom. Every batch is one call of the
evaluator, so the points of a batch run in parallel (on the Dask cluster). The designs are seeded
by (the spec's seed, CRC-32 of the family's name): two families do not share points by accident,
and the same spec always asks for the same points.

A family can also be given ``start`` points, evaluated with the initial design: the calibration
passes the best point of every family fitted before it whose parameters are a subset of its own
(the others at their neutral values, :func:`pusupu.calibration.run.sub_family_starts`), so that a
larger family's best is never worse than a sub-family's.

The profile of a parameter is the objective along it, the other parameters at the best point:
``profile_points`` values evenly spaced over its range (in its scale).
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

Evaluator = Callable[[np.ndarray], np.ndarray]


def _sobol(d: int, n: int, seed: Sequence[int]) -> np.ndarray:
    from scipy.stats import qmc

    rng = np.random.default_rng(list(seed))
    return qmc.Sobol(d, scramble=True, seed=rng).random(n)


@dataclass(frozen=True)
class SearchTrace:
    """Every point a search evaluated, in order.

    Attributes:
        u: Unit-cube coordinates (n, d).
        objective: Their objectives (n,) [-] (inf for a failed point).
        best: Index of the best point in ``u``.
    """

    u: np.ndarray
    objective: np.ndarray
    best: int


def family_seed(seed: int, name: str) -> tuple[int, int]:
    """The design seed of a family: (the spec's seed, CRC-32 of its name)."""
    return seed, zlib.crc32(name.encode("utf-8"))


def search(evaluate: Evaluator, d: int, initial: int, rounds: int, per_round: int,
           seed: tuple[int, int], start: np.ndarray | None = None) -> SearchTrace:
    """Minimise ``evaluate`` over the unit cube of dimension ``d`` (module doc).

    Args:
        evaluate: Objectives (n,) of a batch of coordinates (n, d); inf for a failure.
        d: Dimension.
        initial: Points of the initial design.
        rounds: Refinement rounds.
        per_round: Points per round.
        seed: The design seed (:func:`family_seed`).
        start: Points (m, d) in the unit cube evaluated with the initial design (after it), or
            ``None``.
    """
    u = _sobol(d, initial, (*seed, 0))
    if start is not None and len(start):
        u = np.vstack([u, np.clip(np.asarray(start, dtype=float).reshape(-1, d), 0.0, 1.0)])
    f = np.asarray(evaluate(u), dtype=float)
    for r in range(rounds):
        center = u[int(np.argmin(f))]
        half = 0.25 * 0.5 ** r
        box = _sobol(d, per_round, (*seed, r + 1))
        new = np.clip(center + (2.0 * box - 1.0) * half, 0.0, 1.0)
        u = np.vstack([u, new])
        f = np.concatenate([f, np.asarray(evaluate(new), dtype=float)])
    return SearchTrace(u=u, objective=f, best=int(np.argmin(f)))


def profile_coordinates(best: np.ndarray, j: int, n: int) -> np.ndarray:
    """The ``n`` coordinates of parameter ``j``'s profile through ``best`` (n, d)."""
    u = np.repeat(best[None, :], n, axis=0)
    u[:, j] = np.linspace(0.0, 1.0, n)
    return u
