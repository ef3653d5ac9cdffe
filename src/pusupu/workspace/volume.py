"""The constant-orientation workspace of one design: its volume and the worst values inside it.

The poses of the home orientation (alpha, beta of the home pose; the spin gamma follows from
the middle branch) fill a 3-D region of (x, y, z). It is sampled on a cell-centred grid over a
box that provably contains it (:func:`~pusupu.workspace.grid.orientation_box`), so the count of
valid cells times the cell volume is a midpoint-rule estimate of its volume; the maps
(:func:`~pusupu.workspace.maps.workspace_map`) give the worst conditioning and the force ranges
over the same cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..description.trajectory import POSE_NAMES
from .grid import PoseGrid, orientation_box, pose_grid
from .limits import WorkspaceLimits
from .maps import DEFAULT_ACCEL, WorkspaceMap, workspace_map

#: Cells per axis of the volume grid: the report's coarse grid and the command line's default.
COARSE_CELLS = 20
FINE_CELLS = 48
#: cond(J_H) below which a pose counts as well conditioned (``volume_cond10_L``) [-].
WELL_CONDITIONED = 10.0
_LITRES_PER_M3 = 1e3


@dataclass(frozen=True)
class WorkspaceVolume:
    """A design's constant-orientation workspace on a 3-D grid.

    Attributes:
        limits: The limits it was classified against.
        grid: The x-y-z grid, or ``None`` when the bounding box is empty (no pose can reach).
        map: The maps on the grid's poses, or ``None`` with the grid.
        volume_l: Volume of the valid cells [L] (0 without a grid).
    """

    limits: WorkspaceLimits
    grid: PoseGrid | None
    map: WorkspaceMap | None
    volume_l: float

    def area_profile(self) -> tuple[np.ndarray, np.ndarray]:
        """Cross-section area of the workspace at each z of the grid: (z [m], area [m^2])."""
        if self.grid is None or self.map is None:
            return np.zeros(0), np.zeros(0)
        valid = self.grid.reshape(self.map.valid)  # (nx, ny, nz)
        dx, dy, _ = self.grid.spacing
        return self.grid.axes[2].copy(), valid.sum(axis=(0, 1)) * dx * dy

    @property
    def well_conditioned_l(self) -> float:
        """Volume of the valid cells with cond(J_H) < :data:`WELL_CONDITIONED` [L]."""
        if self.grid is None or self.map is None:
            return 0.0
        good = self.map.valid & (self.map.condition < WELL_CONDITIONED)
        return float(good.sum()) * self.grid.cell_measure * _LITRES_PER_M3

    def stats(self) -> dict[str, float | None]:
        """Summary over the valid cells (``None`` where there is none): see :func:`map_stats`.

        Adds ``volume_L`` and ``volume_cond10_L`` (the part with cond(J_H) < 10) [L].
        """
        out: dict[str, float | None] = {"volume_L": self.volume_l,
                                        "volume_cond10_L": self.well_conditioned_l}
        out.update(map_stats(self.map, self.grid))
        return out


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _nanext(f, a: np.ndarray) -> float | None:
    """``f`` (nanmin or nanmax) of the finite entries of ``a``, or ``None`` if there is none."""
    a = np.asarray(a, dtype=float)
    return _num(float(f(a))) if np.isfinite(a).any() else None


def map_stats(m: WorkspaceMap | None, grid: PoseGrid | None = None) -> dict[str, float | None]:
    """Worst and extreme values of a map over its valid poses (``None`` when there is none).

    Keys: ``valid_poses``, ``cond_max``, ``cond_median``, ``cond_min`` [-],
    ``singularity_distance_min``, ``parallel_distance_min``, ``serial_distance_min`` [-] (the
    smallest distances to a singularity, :mod:`pusupu.workspace.maps`),
    ``static_force_min_N``/``static_force_max_N`` (extreme u*_i), ``static_force_abs_max_N``,
    ``internal_low_max_N``/``internal_high_min_N`` (the internal-force range admissible at
    every valid pose), ``internal_width_min_N``,
    ``peak_force_max_N``, ``force_feasible_fraction``, ``peak_within_bound_fraction``,
    ``u_joint_angle_max_deg``, ``s_joint_angle_max_deg``, the ``<coord>_min``/``<coord>_max``
    of the valid cell centres of every varied grid coordinate, and ``outside_<limit>`` counts.
    """
    keys = ("cond_max", "cond_median", "cond_min", "singularity_distance_min",
            "parallel_distance_min", "serial_distance_min", "static_force_min_N",
            "static_force_max_N", "static_force_abs_max_N", "internal_low_max_N",
            "internal_high_min_N", "internal_width_min_N", "peak_force_max_N",
            "force_feasible_fraction", "peak_within_bound_fraction", "u_joint_angle_max_deg",
            "s_joint_angle_max_deg")
    out: dict[str, float | None] = {"valid_poses": 0.0 if m is None else float(m.valid.sum())}
    if m is None or not m.valid.any():
        out.update(dict.fromkeys(keys))
        if grid is not None:
            for name in grid.names:
                out[f"{name}_min"] = out[f"{name}_max"] = None
        if m is not None:
            out.update({f"outside_{k}": float(v)
                        for k, v in m.classification.binding_counts().items()})
        return out
    v = m.valid
    c = m.condition[v]
    u = m.static_forces[v]
    mapped = np.isfinite(m.peak_force[v])  # forces exist (J_H not singular)
    out.update({
        "cond_max": _num(c.max()), "cond_median": _num(float(np.median(c))),
        "cond_min": _num(c.min()),
        "singularity_distance_min": _nanext(np.nanmin, m.singularity_distance[v]),
        "parallel_distance_min": _nanext(np.nanmin, m.parallel_distance[v]),
        "serial_distance_min": _nanext(np.nanmin, m.serial_distance[v]),
        "static_force_min_N": _nanext(np.nanmin, u), "static_force_max_N": _nanext(np.nanmax, u),
        "static_force_abs_max_N": _nanext(np.nanmax, np.abs(u)),
        "internal_low_max_N": _nanext(np.nanmax, m.internal_low[v]),
        "internal_high_min_N": _nanext(np.nanmin, m.internal_high[v]),
        "internal_width_min_N": _nanext(np.nanmin, m.internal_width[v]),
        "peak_force_max_N": _nanext(np.nanmax, m.peak_force[v]),
        "force_feasible_fraction": float(m.force_feasible[v].mean()),
        "peak_within_bound_fraction": float((m.peak_force[v][mapped] <= m.force_bound).sum()
                                            / v.sum()),
        "u_joint_angle_max_deg": _nanext(np.nanmax, m.u_joint_angle_deg[v]),
        "s_joint_angle_max_deg": _nanext(np.nanmax, m.s_joint_angle_deg[v]),
    })
    if grid is not None:
        P = grid.poses[v]
        for name in grid.names:
            col = P[:, POSE_NAMES.index(name)]
            out[f"{name}_min"], out[f"{name}_max"] = float(col.min()), float(col.max())
    out.update({f"outside_{k}": float(n) for k, n in m.classification.binding_counts().items()})
    return out


def constant_orientation_volume(robot: Robot, cells: int = COARSE_CELLS,
                                accel: float = DEFAULT_ACCEL,
                                limits: WorkspaceLimits | None = None,
                                grid: PoseGrid | None = None) -> WorkspaceVolume:
    """Volume and maps of the workspace at the home orientation.

    Args:
        robot: The robot.
        cells: Cells per axis of the x-y-z grid (``cells**3`` poses), >= 1.
        accel: Acceleration of the peak-force map [m/s^2].
        limits: The limits (default: the robot's parameters').
        grid: An x-y-z grid to use instead (it must hold the whole workspace, e.g. the grid of
            the same robot under looser limits); ``cells`` is then ignored.

    Returns:
        The volume [L] and the maps over the grid (no grid when no pose can reach).
    """
    lim = WorkspaceLimits.from_geometry(robot.params.geometry) if limits is None else limits
    home = robot.home_pose
    if grid is None:
        box = orientation_box(robot, lim, float(home[3]), float(home[4]))
        if box is None:
            return WorkspaceVolume(limits=lim, grid=None, map=None, volume_l=0.0)
        grid = pose_grid(("x", "y", "z"), box, cells, home)
    m = workspace_map(robot, grid.poses, accel, lim)
    return WorkspaceVolume(limits=lim, grid=grid, map=m,
                           volume_l=float(m.valid.sum()) * grid.cell_measure * _LITRES_PER_M3)
