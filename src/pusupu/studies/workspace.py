"""Where the platform can go, and how conditioned and loaded it is there (``pusupu workspace``).

Our layout and the paper's Table 3 layout read literally, side by side: the constant-orientation
volume, slices (x-y at three heights, x-z, the tilt plane alpha-beta at the home position) with
cond(J_H), the distance to a singularity, the static and peak forces and the internal-force
range on each, the home conditioning (rank, null motions) and the reference trajectory inside.
The literal layout is evaluated twice: under our limits, and with the reach margin and the
conditioning bound removed, to show how little it has even then.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..description.trajectory import POSE_NAMES, reference_trajectory
from ..workspace import (
    COARSE_CELLS,
    DEFAULT_ACCEL,
    LIMIT_NAMES,
    PoseGrid,
    WorkspaceLimits,
    WorkspaceMap,
    WorkspaceVolume,
    classify,
    constant_orientation_volume,
    literal_paper_params,
    map_stats,
    pose_grid,
    workspace_map,
)

#: Cells per side of each slice: the report's coarse grid (the command line passes finer).
SLICE_CELLS = 31
#: Padding of the slice windows beyond the workspace's bounding box [fraction of its span].
SLICE_PAD = 0.12
#: Smallest padding of a slice window [m] (a workspace one cell thick still gets a window).
SLICE_MIN_PAD = 1e-3
#: Tilt-plane search: directions, step [rad] and largest tilt tried [rad].
TILT_DIRECTIONS = 24
TILT_STEP = math.radians(1.0)
TILT_MAX = math.radians(80.0)
#: Relative size under which a singular value of J_H diag(1, 1, 1, 1/r, 1/r) counts as zero.
RANK_RTOL = 1e-9
#: Subsampling of the reference trajectory in the scale search, and bisection steps.
TRAJECTORY_STRIDE = 10
SCALE_STEPS = 16
SCALE_MAX = 64.0
_DEG = 180.0 / math.pi


def _clean(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _f(x: float | None, spec: str, scale: float = 1.0) -> str:
    """``x * scale`` formatted with ``spec``, or ``"n/a"`` when there is no value."""
    return "n/a" if x is None or not math.isfinite(x) else format(scale * x, spec)


@dataclass(frozen=True, eq=False)
class WorkspaceSlice:
    """A 2-D slice of the workspace with its maps.

    Attributes:
        name: Key, e.g. ``"xy_z-0.600"``, ``"xz_y+0.000"``, ``"tilt"``.
        title: Human-readable, e.g. ``"x-y at z = -0.600 m"``.
        grid: The 2-D pose grid.
        map: Maps on its poses.
    """

    name: str
    title: str
    grid: PoseGrid
    map: WorkspaceMap

    @property
    def area(self) -> float:
        """Area of the valid cells, in the grid's units ([m^2], or [rad^2] for the tilt plane)."""
        return float(self.map.valid.sum()) * self.grid.cell_measure

    def to_dict(self) -> dict:
        """JSON-friendly dict: grid, area (m^2 or deg^2) and the map statistics."""
        tilt = self.grid.names == ("alpha", "beta")
        out: dict[str, object] = {"title": self.title, "grid": self.grid.to_dict()}
        out["area_deg2" if tilt else "area_m2"] = self.area * (_DEG**2 if tilt else 1.0)
        out["stats"] = map_stats(self.map, self.grid)
        return out


@dataclass(frozen=True)
class HomeConditioning:
    """J_H at the home pose.

    Attributes:
        condition: Length-consistent cond(J_H) [-], whatever the limits (for a robot whose
            home is inside them, the number ``pusupu info`` prints).
        singular_values: Of J_H diag(1, 1, 1, 1/r, 1/r), descending (5,) [-].
        rank: Singular values above :data:`RANK_RTOL` times the largest.
        null_motions: Platform motions (dx, dy, dz [mm], dalpha, dbeta [deg]) that move no
            slider (to first order), each scaled to 1 mm of largest translation (or 1 deg of
            tilt when it has none), shape (5 - rank, 5).
        reach_margin_m: Smallest reach margin over the legs [m].
        link_elevation_deg: Smallest link angle above the horizontal [deg].
    """

    condition: float
    singular_values: np.ndarray
    rank: int
    null_motions: np.ndarray
    reach_margin_m: float
    link_elevation_deg: float

    def to_dict(self) -> dict:
        """JSON-friendly dict."""
        return {"cond_JH": _clean(self.condition), "singular_values": self.singular_values.tolist(),
                "rank": self.rank, "null_motions_mm_deg": self.null_motions.tolist(),
                "reach_margin_m": self.reach_margin_m,
                "link_elevation_deg": self.link_elevation_deg}


@dataclass(frozen=True, eq=False)
class TrajectoryFit:
    """The reference trajectory against a layout's workspace.

    Attributes:
        poses: Its poses (N, 5) [m, rad].
        inside: How many are inside the workspace.
        min_margins: Smallest margin of each limit over the samples ([m], condition [-]).
        cond_max: Largest cond(J_H) over the samples [-].
        scale_max: Largest k such that home + k (pose - home) stays inside for every sample
            (the trajectory's room to grow), or ``None`` when it is not inside at k = 1.
    """

    poses: np.ndarray
    inside: int
    min_margins: dict[str, float]
    cond_max: float
    scale_max: float | None

    def to_dict(self) -> dict:
        """JSON-friendly dict."""
        return {"samples": int(self.poses.shape[0]), "inside": self.inside,
                "min_margins": {k: _clean(v) for k, v in self.min_margins.items()},
                "cond_max": _clean(self.cond_max), "scale_max": self.scale_max}


@dataclass(frozen=True, eq=False)
class LayoutWorkspace:
    """One layout's workspace under one set of limits.

    Attributes:
        name: Key (``"ours"``, ``"literal"``, ``"literal_relaxed"``).
        label: Legend text.
        robot: The robot.
        limits: The limits used.
        volume: The constant-orientation volume and its maps.
        slices: The 2-D slices (empty when the layout has no pose inside).
        home: Conditioning at home.
        trajectory: The reference trajectory against it.
    """

    name: str
    label: str
    robot: Robot
    limits: WorkspaceLimits
    volume: WorkspaceVolume
    slices: tuple[WorkspaceSlice, ...]
    home: HomeConditioning
    trajectory: TrajectoryFit

    def slice(self, name: str) -> WorkspaceSlice | None:
        """The slice of that name, if computed."""
        return next((s for s in self.slices if s.name == name), None)

    def to_dict(self) -> dict:
        """JSON-friendly dict."""
        g = self.robot.params.geometry
        return {"label": self.label, "limits": self.limits.to_dict(),
                "geometry": {"rail_radius_m": g.rail_radius,
                             "platform_radius_m": g.platform_radius,
                             "link_length_m": g.link_length,
                             "rail_azimuths_deg": list(g.rail_azimuths_deg),
                             "hinge_azimuths_deg": list(g.hinge_azimuths_deg)},
                "volume": {"grid": None if self.volume.grid is None else
                           self.volume.grid.to_dict(), **self.volume.stats()},
                "slices": {s.name: s.to_dict() for s in self.slices},
                "home": self.home.to_dict(), "reference_trajectory": self.trajectory.to_dict()}


@dataclass(frozen=True, eq=False)
class WorkspaceStudy:
    """Our layout and the paper's literal one, on the same slices and limits.

    Attributes:
        ours: Our layout under its limits.
        literal: The literal layout under the same limits.
        literal_relaxed: The literal layout with no reach margin and no conditioning bound.
        literal_conditioned_l: The literal layout's volume with no reach margin but our
            conditioning bound [L].
        accel: Acceleration of the peak-force maps [m/s^2].
        volume_cells: Cells per axis of the volume grids.
        slice_cells: Cells per side of the slices.
        poses: Poses classified in the whole study.
        wall_s: Wall time of the study [s].
        speed: Evaluation speed of our volume grid: ``classify_poses_per_s``,
            ``maps_poses_per_s`` (every pose classified and the valid ones mapped),
            ``dynamics_poses_per_s`` (valid poses per second of force maps).
    """

    ours: LayoutWorkspace
    literal: LayoutWorkspace
    literal_relaxed: LayoutWorkspace
    literal_conditioned_l: float
    accel: float
    volume_cells: int
    slice_cells: int
    poses: int
    wall_s: float
    speed: dict[str, float]

    def sentences(self) -> tuple[str, str]:
        """Two sentences for the report, every number from this study."""
        o = self.ours.volume.stats()
        lr = self.literal_relaxed.volume.stats()
        tr = self.ours.trajectory
        grow = ("" if tr.scale_max is None else
                f"; the reference trajectory could be scaled by {tr.scale_max:.1f} about home "
                f"before leaving it")
        first = (f"Our layout's constant-orientation workspace is {_f(o['volume_L'], '.1f')} L "
                 f"(x {_f(o['x_min'], '.0f', 1e3)} to {_f(o['x_max'], '.0f', 1e3)} mm, y "
                 f"{_f(o['y_min'], '.0f', 1e3)} to {_f(o['y_max'], '.0f', 1e3)} mm, z "
                 f"{_f(o['z_min'], '.0f', 1e3)} to {_f(o['z_max'], '.0f', 1e3)} mm), with "
                 f"cond(J_H) {_f(o['cond_min'], '.2f')}-{_f(o['cond_max'], '.2f')}, static slider "
                 f"forces {_f(o['static_force_min_N'], '.0f')}-"
                 f"{_f(o['static_force_max_N'], '.0f')} N and at most "
                 f"{_f(o['peak_force_max_N'], '.0f')} N for any {self.accel:g} m/s^2 start"
                 f"{grow}.")
        h = self.literal.home
        null = h.null_motions
        wobble = ""
        if null.shape[0]:
            v = null[0]
            wobble = (f"; at home J_H has rank {h.rank} of 5, so a motion of "
                      f"({v[0]:+.2f}, {v[1]:+.2f}, {v[2]:+.2f}) mm with a tilt of "
                      f"({v[3]:+.2f}, {v[4]:+.2f}) deg moves no slider")
        width = (None if lr["x_max"] is None or lr["x_min"] is None
                 else lr["x_max"] - lr["x_min"])
        second = (f"The paper's literal layout (U-joints on R = "
                  f"{self.literal.robot.params.geometry.rail_radius:.3f} m, hinges on the rails' "
                  f"azimuths) has {self.literal.volume.volume_l:.1f} L under the same limits: "
                  f"its largest reach margin is {1e3 * self.literal_best_reach_m:.1f} mm (we ask "
                  f"{1e3 * self.ours.limits.min_reach_margin:.0f} mm); with no margin and no "
                  f"conditioning bound it has {_f(lr['volume_L'], '.1f', 1e3)} mL, "
                  f"{_f(width, '.0f', 1e3)} mm wide, where cond(J_H) is "
                  f"{_f(lr['cond_min'], '.0f')} or more{wobble}.")
        return first, second

    def table(self) -> str:
        """Markdown table: our layout beside the literal one (under our limits and relaxed)."""
        lays = (self.ours, self.literal, self.literal_relaxed)
        st = [lay.volume.stats() for lay in lays]

        def row(label: str, cell) -> str:
            return f"| {label} | " + " | ".join(cell(lay, s) for lay, s in zip(lays, st,
                                                                             strict=True)) + " |"

        def rng(s, lo: str, hi: str, spec: str, scale: float = 1.0) -> str:
            if s[lo] is None or s[hi] is None:
                return "-"
            return f"{_f(s[lo], spec, scale)} .. {_f(s[hi], spec, scale)}"

        def traj(lay: LayoutWorkspace) -> str:
            t = lay.trajectory
            grow = "" if t.scale_max is None else f", scale x{t.scale_max:.1f} fits"
            return f"{t.inside}/{t.poses.shape[0]} inside{grow}"

        head = ("| | ours | paper's layout (literal) | literal, no reach margin, no cond bound |\n"
                "|---|---|---|---|")
        rows = [
            row("constant-orientation volume [L]", lambda lay, s: _f(s["volume_L"], ".3g")),
            row("of it with cond(J_H) < 10 [L]", lambda lay, s: _f(s["volume_cond10_L"], ".3g")),
            row("x range [mm]", lambda lay, s: rng(s, "x_min", "x_max", ".0f", 1e3)),
            row("y range [mm]", lambda lay, s: rng(s, "y_min", "y_max", ".0f", 1e3)),
            row("z range [mm]", lambda lay, s: rng(s, "z_min", "z_max", ".0f", 1e3)),
            row("cond(J_H) range [-]", lambda lay, s: rng(s, "cond_min", "cond_max", ".3g")),
            row("min distance to a singularity (serial / parallel) [-]",
                lambda lay, s: "-" if s["serial_distance_min"] is None else
                f"{_f(s['serial_distance_min'], '.3f')} / {_f(s['parallel_distance_min'], '.3f')}"),
            row("static min-norm forces u* [N]",
                lambda lay, s: rng(s, "static_force_min_N", "static_force_max_N", ".0f")),
            row("internal force admissible everywhere [N]",
                lambda lay, s: rng(s, "internal_low_max_N", "internal_high_min_N", ".0f")),
            row(f"peak force, any {self.accel:g} m/s^2 start [N]",
                lambda lay, s: "-" if s["peak_force_max_N"] is None else
                _f(s["peak_force_max_N"], ".0f")),
            row("largest U-joint / hinge articulation [deg]",
                lambda lay, s: "-" if s["u_joint_angle_max_deg"] is None else
                f"{_f(s['u_joint_angle_max_deg'], '.1f')} / "
                f"{_f(s['s_joint_angle_max_deg'], '.1f')}"),
            row("home: cond(J_H), rank of J_H",
                lambda lay, s: f"{lay.home.condition:.3g}, {lay.home.rank} of 5"),
            row("home: reach margin [mm], lowest link elevation [deg]",
                lambda lay, s: f"{1e3 * lay.home.reach_margin_m:.1f}, "
                f"{lay.home.link_elevation_deg:.1f}"),
            row("reference trajectory", lambda lay, s: traj(lay)),
        ]
        return "\n".join([head, *rows])

    @property
    def literal_best_reach_m(self) -> float:
        """Largest reach margin of the literal layout, at home or on its volume grid [m]."""
        best = self.literal.home.reach_margin_m
        m = self.literal_relaxed.volume.map
        if m is not None and np.isfinite(m.classification.margins["reach"]).any():
            best = max(best, float(np.nanmax(m.classification.margins["reach"])))
        return best

    def to_dict(self) -> dict:
        """JSON-friendly dict of every number (``pusupu workspace --json``)."""
        return {"accel_m_s2": self.accel, "volume_cells": self.volume_cells,
                "slice_cells": self.slice_cells,
                "layouts": {lay.name: lay.to_dict() for lay in
                            (self.ours, self.literal, self.literal_relaxed)},
                "literal_conditioned_volume_L": self.literal_conditioned_l,
                "literal_best_reach_margin_m": self.literal_best_reach_m,
                "poses_evaluated": self.poses, "wall_s": self.wall_s, "speed": dict(self.speed),
                "sentences": list(self.sentences())}


# --------------------------------------------------------------------------- pieces


def home_conditioning(robot: Robot) -> HomeConditioning:
    """Rank, singular values and null motions of J_H at the home pose."""
    home = robot.home_pose
    mot = robot.motion(home, check=False)
    JS = mot.jacobian[0] * robot.jacobian_scale
    _, s, Vt = np.linalg.svd(JS)
    rank = int((s > RANK_RTOL * s[0]).sum())
    null = []
    for v in Vt[rank:]:
        phys = v * robot.jacobian_scale  # (m, m, m, rad, rad) per unit scaled motion
        out = np.concatenate([1e3 * phys[:3], _DEG * phys[3:]])
        ref = np.abs(out[:3]).max() if np.abs(out[:3]).max() > 1e-9 else np.abs(out[3:]).max()
        out = out / ref
        k = int(np.argmax(np.abs(out)))
        null.append(out * np.sign(out[k]))
    g = robot.params.geometry
    dx = mot.B[0, :, 0] - robot.rail_xy[:, 0]
    dy = mot.B[0, :, 1] - robot.rail_xy[:, 1]
    reach = g.link_length - np.sqrt(dx * dx + dy * dy)
    with np.errstate(invalid="ignore"):
        elev = float(np.nanmin(np.degrees(np.arcsin(-mot.n[0, :, 2]))))
    cond = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
    return HomeConditioning(condition=cond, singular_values=s, rank=rank,
                            null_motions=np.array(null).reshape(-1, 5),
                            reach_margin_m=float(reach.min()), link_elevation_deg=elev)


def trajectory_fit(robot: Robot, poses: np.ndarray, limits: WorkspaceLimits) -> TrajectoryFit:
    """The trajectory's margins in a workspace and how far it could be scaled about home."""
    cls = classify(robot, poses, limits)
    mins = {n: float(np.nanmin(cls.margins[n])) if np.isfinite(cls.margins[n]).any()
            else float("nan") for n in LIMIT_NAMES}
    cond = float(np.max(cls.condition))
    scale: float | None = None
    if cls.valid.all():
        home = robot.home_pose
        dev = poses[::TRAJECTORY_STRIDE] - home

        def inside(k: float) -> bool:
            return bool(classify(robot, home + k * dev, limits).valid.all())

        lo, hi = 1.0, 2.0
        while hi < SCALE_MAX and inside(hi):
            lo, hi = hi, 2.0 * hi
        if hi >= SCALE_MAX and inside(hi):
            scale = SCALE_MAX
        else:
            for _ in range(SCALE_STEPS):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if inside(mid) else (lo, mid)
            scale = lo
    return TrajectoryFit(poses=np.asarray(poses), inside=int(cls.valid.sum()), min_margins=mins,
                         cond_max=cond, scale_max=scale)


def _padded(lo: float, hi: float) -> tuple[float, float]:
    pad = SLICE_PAD * (hi - lo) + SLICE_MIN_PAD
    return lo - pad, hi + pad


def tilt_extent(robot: Robot, position: np.ndarray, limits: WorkspaceLimits) -> float:
    """Largest tilt [rad] from the home tilt, along rays in the alpha-beta plane, still inside.

    Each of :data:`TILT_DIRECTIONS` rays is walked in steps of :data:`TILT_STEP` up to
    :data:`TILT_MAX`; the result is the largest radius reached before the first step outside
    (0 when the position itself is outside).
    """
    home = robot.home_pose
    phi = np.linspace(0.0, 2 * np.pi, TILT_DIRECTIONS, endpoint=False)
    radii = np.arange(1, int(TILT_MAX / TILT_STEP) + 1) * TILT_STEP
    P = np.tile(np.concatenate([position[:3], home[3:]]), (phi.size * radii.size, 1))
    P[:, 3] += (np.cos(phi)[:, None] * radii[None, :]).ravel()
    P[:, 4] += (np.sin(phi)[:, None] * radii[None, :]).ravel()
    ok = classify(robot, P, limits).valid.reshape(phi.size, radii.size)
    first_out = np.where(ok.all(axis=1), radii.size, np.argmin(ok, axis=1))
    return float(radii[first_out - 1].max()) if first_out.max() > 0 else 0.0


def _slice_specs(vol: WorkspaceVolume, robot: Robot) -> list[tuple[str, str, tuple, dict]]:
    """(name, title, varied coordinates, fixed coordinates) of the standard slices."""
    home = robot.home_pose
    st = vol.stats()
    z_lo, z_hi = st.get("z_min"), st.get("z_max")
    zh = float(home[2])
    levels = [zh] if z_lo is None or z_hi is None else [0.5 * (z_lo + zh), zh, 0.5 * (zh + z_hi)]
    specs = [(f"xy_z{z:+.3f}", f"x-y at z = {z:.3f} m", ("x", "y"), {"z": z}) for z in levels]
    specs.append((f"xz_y{home[1]:+.3f}", f"x-z at y = {home[1]:.3f} m", ("x", "z"),
                  {"y": float(home[1])}))
    specs.append(("tilt", "alpha-beta at the home position", ("alpha", "beta"), {}))
    return specs


def _slices(robot: Robot, vol: WorkspaceVolume, limits: WorkspaceLimits, cells: int,
            accel: float, specs: list[tuple[str, str, tuple, dict]]) -> tuple[WorkspaceSlice, ...]:
    if vol.grid is None or vol.map is None or not vol.map.valid.any():
        return ()
    st = vol.stats()
    bounds = {}
    for n in ("x", "y", "z"):
        lo, hi = st[f"{n}_min"], st[f"{n}_max"]
        assert lo is not None and hi is not None  # some cell is valid
        bounds[n] = _padded(lo, hi)
    home = robot.home_pose
    out = []
    for name, title, names, fixed in specs:
        base = home.copy()
        for k, v in fixed.items():
            base[POSE_NAMES.index(k)] = v
        if names == ("alpha", "beta"):
            ext = max(tilt_extent(robot, base, limits), TILT_STEP) * (1.0 + SLICE_PAD)
            b = [(home[3] - ext, home[3] + ext), (home[4] - ext, home[4] + ext)]
        else:
            b = [bounds[n] for n in names]
        grid = pose_grid(names, b, cells, base)
        out.append(WorkspaceSlice(name=name, title=title, grid=grid,
                                  map=workspace_map(robot, grid.poses, accel, limits)))
    return tuple(out)


def layout_workspace(name: str, label: str, robot: Robot, limits: WorkspaceLimits,
                     volume_cells: int, slice_cells: int, accel: float,
                     trajectory: np.ndarray,
                     specs: list[tuple[str, str, tuple, dict]] | None = None,
                     grid: PoseGrid | None = None) -> LayoutWorkspace:
    """Volume, slices, home conditioning and trajectory fit of one layout under one set of limits.

    Args:
        name: Key of the layout.
        label: Legend text.
        robot: The robot.
        limits: The limits.
        volume_cells: Cells per axis of the volume grid.
        slice_cells: Cells per side of the slices.
        accel: Acceleration of the peak-force maps [m/s^2].
        trajectory: Poses (N, 5) of the reference trajectory [m, rad].
        specs: The slices to draw (default: this layout's standard ones).
        grid: The volume grid to use (default: one over this layout's bounding box).
    """
    vol = constant_orientation_volume(robot, volume_cells, accel, limits, grid)
    specs = _slice_specs(vol, robot) if specs is None else specs
    return LayoutWorkspace(name=name, label=label, robot=robot, limits=limits, volume=vol,
                           slices=_slices(robot, vol, limits, slice_cells, accel, specs),
                           home=home_conditioning(robot),
                           trajectory=trajectory_fit(robot, trajectory, limits))


def _count(lay: LayoutWorkspace) -> int:
    n = 0 if lay.volume.grid is None else lay.volume.grid.size
    return n + sum(s.grid.size for s in lay.slices)


def workspace_study(robot: Robot, volume_cells: int = COARSE_CELLS,
                    slice_cells: int = SLICE_CELLS, accel: float = DEFAULT_ACCEL,
                    max_joint_angle_deg: float | None = None) -> WorkspaceStudy:
    """Our layout's workspace and the paper's literal layout's, on the same slices.

    Args:
        robot: Our robot (the literal layout is derived from its parameters).
        volume_cells: Cells per axis of the volume grids (``volume_cells**3`` poses each).
        slice_cells: Cells per side of each slice.
        accel: Scaled acceleration of the peak-force maps [m/s^2].
        max_joint_angle_deg: A what-if bound on every U-joint and hinge articulation [deg]
            (the parameters have none: ``None`` leaves the limit off).

    Returns:
        The study.
    """
    t0 = time.perf_counter()
    limits = dataclasses.replace(WorkspaceLimits.from_geometry(robot.params.geometry),
                                 max_joint_angle_deg=max_joint_angle_deg)
    traj = reference_trajectory(robot).pose
    ours = layout_workspace("ours", "our layout", robot, limits, volume_cells, slice_cells,
                            accel, traj)
    specs = _slice_specs(ours.volume, robot)
    lit_robot = Robot.from_params(literal_paper_params(robot.params))
    relaxed = dataclasses.replace(limits, min_reach_margin=0.0, max_condition=None)
    literal_relaxed = layout_workspace(
        "literal_relaxed", "paper Table 3, literal, no reach margin or cond bound", lit_robot,
        relaxed, volume_cells, slice_cells, accel, traj, specs)
    # The relaxed grid holds every pose of the stricter limits too.
    lit_grid = literal_relaxed.volume.grid
    literal = layout_workspace("literal", "paper Table 3, literal", lit_robot, limits,
                               volume_cells, slice_cells, accel, traj, specs, lit_grid)
    conditioned = constant_orientation_volume(
        lit_robot, volume_cells, accel, dataclasses.replace(limits, min_reach_margin=0.0),
        lit_grid)
    m = ours.volume.map
    speed = {} if m is None else {"classify_poses_per_s": m.classify_poses_per_s,
                                  "maps_poses_per_s": m.poses_per_s,
                                  "dynamics_poses_per_s": m.dynamics_poses_per_s,
                                  "volume_grid_poses": float(m.valid.size),
                                  "volume_grid_valid": float(m.valid.sum())}
    poses = sum(_count(x) for x in (ours, literal, literal_relaxed))
    poses += 0 if conditioned.grid is None else conditioned.grid.size
    return WorkspaceStudy(ours=ours, literal=literal, literal_relaxed=literal_relaxed,
                          literal_conditioned_l=conditioned.volume_l, accel=float(accel),
                          volume_cells=int(volume_cells), slice_cells=int(slice_cells),
                          poses=int(poses), wall_s=time.perf_counter() - t0, speed=speed)
