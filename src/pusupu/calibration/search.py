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

With ``basins = 2`` the zoom runs twice: around the best point, and around the best point of
the initial design that lies at least :data:`BASIN_SEPARATION` away from it (max-norm in
the unit cube): a second basin with nearly the same objective is then refined too, and the
calibration reports it (:func:`far_alternative`), since a profile through one best point cannot
see it.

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


#: Two points are in different basins when some coordinate differs by more than this (unit
#: cube, max-norm): a quarter of a parameter's range.
BASIN_SEPARATION = 0.25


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


def far_alternative(u: np.ndarray, objective: np.ndarray, best: np.ndarray, best_f: float,
                    within: float) -> int | None:
    """The point farthest from ``best`` whose objective is within ``within`` of ``best_f``.

    Args:
        u: Evaluated coordinates (n, d).
        objective: Their objectives (n,) [-].
        best: The best point's coordinates (d,).
        best_f: Its objective [-].
        within: The tolerance on the objective [-].

    Returns:
        Its index in ``u`` when it lies more than :data:`BASIN_SEPARATION` from ``best``
        (max-norm), else ``None``: no second basin nearly as good was found.
    """
    if u.shape[0] == 0:
        return None
    near = np.flatnonzero(objective <= best_f + within)
    if near.size == 0:
        return None
    dist = np.abs(u[near] - best[None, :]).max(axis=1)
    k = int(near[np.argmax(dist)])
    return k if float(np.abs(u[k] - best).max()) > BASIN_SEPARATION else None


def family_seed(seed: int, name: str) -> tuple[int, int]:
    """The design seed of a family: (the spec's seed, CRC-32 of its name)."""
    return seed, zlib.crc32(name.encode("utf-8"))


def search(evaluate: Evaluator, d: int, initial: int, rounds: int, per_round: int,
           seed: tuple[int, int], start: np.ndarray | None = None,
           basins: int = 1) -> SearchTrace:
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
        basins: 1, or 2 to zoom also around the best initial point at least
            :data:`BASIN_SEPARATION` from the best (when there is one).
    """
    u = _sobol(d, initial, (*seed, 0))
    if start is not None and len(start):
        u = np.vstack([u, np.clip(np.asarray(start, dtype=float).reshape(-1, d), 0.0, 1.0)])
    f = np.asarray(evaluate(u), dtype=float)
    centers = [int(np.argmin(f))]
    if basins > 1:
        far = np.flatnonzero(np.abs(u - u[centers[0]][None, :]).max(axis=1) > BASIN_SEPARATION)
        if far.size and np.isfinite(f[far]).any():
            centers.append(int(far[np.argmin(f[far])]))
    for b, c in enumerate(centers):
        mine = [c]  # this basin's points: its start and its zoom
        for r in range(rounds):
            center = u[mine[int(np.argmin(f[mine]))]]
            half = 0.25 * 0.5 ** r
            box = _sobol(d, per_round, (*seed, r + 1) if b == 0 else (*seed, r + 1, b))
            new = np.clip(center + (2.0 * box - 1.0) * half, 0.0, 1.0)
            mine += list(range(u.shape[0], u.shape[0] + per_round))
            u = np.vstack([u, new])
            f = np.concatenate([f, np.asarray(evaluate(new), dtype=float)])
    return SearchTrace(u=u, objective=f, best=int(np.argmin(f)))


def profile_coordinates(best: np.ndarray, j: int, n: int) -> np.ndarray:
    """The ``n`` coordinates of parameter ``j``'s profile through ``best`` (n, d)."""
    u = np.repeat(best[None, :], n, axis=0)
    u[:, j] = np.linspace(0.0, 1.0, n)
    return u
