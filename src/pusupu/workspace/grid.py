"""Regular, cell-centred grids of poses, and a rigorous bounding box of the workspace.

A :class:`PoseGrid` varies one to three of the five task coordinates over cell centres and holds
the others at a base pose; its cell measure times the number of cells inside the workspace is a
midpoint-rule estimate of the region's size (a volume in [m^3] for an x-y-z grid, an area in
[rad^2] for a tilt grid), whose error shrinks with the cell size (tests check it against a closed
form).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..description.kinematics import rotation
from ..description.robot import Robot
from ..description.trajectory import POSE_NAMES
from ..errors import InputError
from .limits import WorkspaceLimits


@dataclass(frozen=True)
class PoseGrid:
    """Poses on the cell centres of a box in one to three task coordinates.

    Attributes:
        names: The varied coordinates, e.g. ``("x", "y")`` (from ``x y z alpha beta``).
        axes: Cell-centre values of each varied coordinate, each of shape (n_k,) [m or rad].
        base: The pose the other coordinates are held at, shape (5,) [m, rad].
    """

    names: tuple[str, ...]
    axes: tuple[np.ndarray, ...]
    base: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        """Cells along each varied coordinate."""
        return tuple(a.size for a in self.axes)

    @property
    def size(self) -> int:
        """Number of poses."""
        return math.prod(self.shape)

    @property
    def spacing(self) -> tuple[float, ...]:
        """Cell size along each varied coordinate [m or rad]."""
        return tuple(float(a[1] - a[0]) if a.size > 1 else 0.0 for a in self.axes)

    @property
    def cell_measure(self) -> float:
        """Product of the cell sizes [m^k rad^j]: volume of one cell for an x-y-z grid."""
        return math.prod(self.spacing)

    @property
    def poses(self) -> np.ndarray:
        """All poses of shape (N, 5), the last varied coordinate fastest (C order)."""
        mesh = np.meshgrid(*self.axes, indexing="ij")
        P = np.tile(self.base, (self.size, 1))
        for name, m in zip(self.names, mesh, strict=True):
            P[:, POSE_NAMES.index(name)] = m.ravel()
        return P

    def reshape(self, values: np.ndarray) -> np.ndarray:
        """Per-pose values (N, ...) as an array of shape ``self.shape + (...)``."""
        v = np.asarray(values)
        return v.reshape(self.shape + v.shape[1:])

    def to_dict(self) -> dict[str, object]:
        """JSON-friendly description (names, ranges of the cell centres, cells, base pose)."""
        return {"names": list(self.names), "cells": list(self.shape),
                "ranges": [[float(a[0]), float(a[-1])] for a in self.axes],
                "base_pose": self.base.tolist()}


def pose_grid(names: Sequence[str], bounds: Sequence[tuple[float, float]],
              cells: int | Sequence[int], base: np.ndarray) -> PoseGrid:
    """A cell-centred grid: ``cells`` cells of equal size across each ``(low, high)`` bound.

    Args:
        names: Varied coordinates (one to three of ``x y z alpha beta``, no repeats).
        bounds: (low, high) of each, [m] or [rad], low < high.
        cells: Cells per coordinate (one number for all, or one each), >= 1.
        base: The pose the other coordinates are held at, (5,) [m, rad].

    Raises:
        InputError: Unknown or repeated names, bad bounds or cell counts.
    """
    names = tuple(names)
    unknown = [n for n in names if n not in POSE_NAMES]
    if unknown or len(set(names)) != len(names) or not 1 <= len(names) <= 3:
        raise InputError(f"grid coordinates: expected 1-3 distinct names of {POSE_NAMES}, got "
                         f"{names}")
    counts = ([int(cells)] * len(names) if isinstance(cells, (int, np.integer))
              else [int(c) for c in cells])
    if len(counts) != len(names) or len(bounds) != len(names):
        raise InputError(f"grid: {len(names)} coordinates need as many bounds and cell counts, "
                         f"got {len(bounds)} and {len(counts)}")
    axes = []
    for name, (lo, hi), n in zip(names, bounds, counts, strict=True):
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InputError(f"grid {name}: expected finite low < high, got ({lo}, {hi})")
        if n < 1:
            raise InputError(f"grid {name}: expected >= 1 cells, got {n}")
        h = (hi - lo) / n
        axes.append(lo + h * (np.arange(n) + 0.5))
    b = np.asarray(base, dtype=float).reshape(5).copy()
    return PoseGrid(names=names, axes=tuple(axes), base=b)


def orientation_box(robot: Robot, limits: WorkspaceLimits, alpha: float = 0.0,
                    beta: float = 0.0) -> tuple[tuple[float, float], ...] | None:
    """A box in (x, y, z) [m] that holds every valid pose of the given orientation.

    For beta = 0 the spin gamma is 0 everywhere, the hinge offsets R r_i are fixed, and the box
    is the bounding box of the six reach discs' intersection (|P_xy - (A_i - R r_i)_xy| <=
    L - margin) times the z range that the rail stroke and the middle branch allow; otherwise
    each hinge offset is only known to lie within r of the platform centre and the box is
    widened by r. Limits switched off are ignored.

    Args:
        robot: The robot.
        limits: The limits.
        alpha: Constant tilt about x [rad].
        beta: Constant tilt about y [rad].

    Returns:
        ((x0, x1), (y0, y1), (z0, z1)), or ``None`` when no pose can satisfy the reach and
        stroke limits (e.g. the reach discs do not intersect).
    """
    g = robot.params.geometry
    L = g.link_length
    rho = L - limits.min_reach_margin  # largest horizontal reach [m]
    if rho <= 0:
        return None
    if beta == 0.0:
        off = (rotation(np.array([alpha]), np.array([0.0]), np.array([0.0]))[0]
               @ robot.hinge_local.T).T  # (6, 3)
        pad = 0.0
    else:
        off = np.zeros((6, 3))
        pad = g.platform_radius
    c = robot.rail_xy - off[:, :2]
    x0, x1 = c[:, 0].max() - rho - pad, c[:, 0].min() + rho + pad
    y0, y1 = c[:, 1].max() - rho - pad, c[:, 1].min() + rho + pad
    if x0 < x1 and y0 < y1:
        tight = _disc_intersection_box(c, rho + pad, (x0, x1), (y0, y1))
        if tight is None:
            return None
        (x0, x1), (y0, y1) = tight
    # Slider l_i = z + rho_iz + h_i with sqrt(L^2 - rho^2) <= h_i <= L.
    h_min = math.sqrt(max(L * L - rho * rho, 0.0))
    z0 = limits.slider_min - L - off[:, 2].max() - pad
    z1 = limits.slider_max - h_min - off[:, 2].min() + pad
    if limits.middle_max_length is not None:
        d = limits.middle_max_length
        x0, x1, y0, y1, z0 = max(x0, -d), min(x1, d), max(y0, -d), min(y1, d), max(z0, -d)
    z1 = min(z1, 0.0)
    if not (x0 < x1 and y0 < y1 and z0 < z1):
        return None
    return (float(x0), float(x1)), (float(y0), float(y1)), (float(z0), float(z1))


#: Samples per axis when tightening the bounding box of the reach discs' intersection.
_DISC_SAMPLES = 256


def _disc_intersection_box(c: np.ndarray, radius: float, xb: tuple[float, float],
                           yb: tuple[float, float]
                           ) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """Bounding box of the intersection of discs |p - c_i| <= radius inside the box (xb, yb).

    The intersection is convex: sampling it on a fine grid and widening the extents of the
    samples inside by two samples bounds it, unless it is thinner than a sample everywhere.
    Returns ``None`` when no sample is inside and the box is smaller than the grid can hold
    an empty cell of (the discs provably miss each other: their centres are further apart than
    2 radius), else the box.
    """
    centres = np.asarray(c, dtype=float)
    gap = np.max(np.linalg.norm(centres[:, None, :] - centres[None, :, :], axis=2))
    if gap > 2.0 * radius:
        return None  # two discs are disjoint
    xs = np.linspace(xb[0], xb[1], _DISC_SAMPLES)
    ys = np.linspace(yb[0], yb[1], _DISC_SAMPLES)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    inside = np.ones(X.shape, dtype=bool)
    for cx, cy in centres:
        inside &= (X - cx) ** 2 + (Y - cy) ** 2 <= radius * radius
    if not inside.any():
        return (xb, yb)  # thinner than a sample: keep the conservative box
    hx, hy = xs[1] - xs[0], ys[1] - ys[0]
    ix = np.flatnonzero(inside.any(axis=1))
    iy = np.flatnonzero(inside.any(axis=0))
    return ((max(xb[0], xs[ix[0]] - 2 * hx), min(xb[1], xs[ix[-1]] + 2 * hx)),
            (max(yb[0], ys[iy[0]] - 2 * hy), min(yb[1], ys[iy[-1]] + 2 * hy)))

