"""Figures of the workspace study: slices, maps on the home slice, and the volume.

Each function draws one figure of a :class:`~pusupu.studies.workspace.WorkspaceStudy`, writes it
as a PNG and returns the path:

* :func:`workspace_slices_figure` -- x-y at three heights, x-z, and the tilt plane at the home
  position: cond(J_H) inside, the binding limit outside, the paper's literal layout (no reach
  margin, no conditioning bound) outlined in red, the reference trajectory in black;
* :func:`workspace_maps_figure` -- on the x-y slice at the home height: cond(J_H), the distance
  to a singularity, the static and peak forces, the internal-force range, the joint
  articulation;
* :func:`workspace_volume_figure` -- the constant-orientation workspace in 3-D (its outline at
  each height of the grid) and its cross-section area against height, ours and the literal
  layout's.

matplotlib is imported inside the functions; figures live on their own Agg canvas
(:func:`pusupu.canvas.new_figure`, the :mod:`pusupu.report.plots` conventions), laid out by
hand: the constrained layout engine took half of the drawing time of these many-panel figures.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..canvas import new_figure
from ..description.trajectory import POSE_NAMES
from ..studies.workspace import LayoutWorkspace, WorkspaceSlice, WorkspaceStudy
from ..workspace import LIMIT_NAMES
from .plots import FIGURE_WIDTH_IN, LEGEND_FONT_PT, MIN_FONT_PT, _finish, _title

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: Display scale and unit of each coordinate (mm for positions, deg for tilts).
_SCALE = {"x": (1e3, "mm"), "y": (1e3, "mm"), "z": (1e3, "mm"),
          "alpha": (180.0 / np.pi, "deg"), "beta": (180.0 / np.pi, "deg")}
#: Colours of the cells outside, by binding limit.
_LIMIT_COLOURS = {"above_base": "#eeeeee", "reach": "#f4cccc", "stroke_low": "#fce5cd",
                  "stroke_high": "#fff2cc", "middle_short": "#d9ead3", "middle_long": "#d0e0e3",
                  "condition": "#cfe2f3", "joint_angle": "#d9d2e9"}
_LITERAL_STYLE: dict[str, Any] = {"colors": "red", "linewidths": 1.6}
_TRAJ_STYLE: dict[str, Any] = {"color": "black", "linewidth": 1.0}
#: Articulation contours drawn on the tilt plane [deg].
JOINT_CONTOURS_DEG = (15.0, 30.0, 45.0)


def _extent(sl: WorkspaceSlice) -> tuple[float, float, float, float]:
    (a, b), (sa, _), (sb, _) = sl.grid.axes, _SCALE[sl.grid.names[0]], _SCALE[sl.grid.names[1]]
    ha, hb = sl.grid.spacing
    return (float(sa * (a[0] - ha / 2)), float(sa * (a[-1] + ha / 2)),
            float(sb * (b[0] - hb / 2)), float(sb * (b[-1] + hb / 2)))


def _image(sl: WorkspaceSlice, values: np.ndarray) -> np.ndarray:
    """Per-pose values as an image (rows: second coordinate)."""
    return np.asarray(sl.grid.reshape(values), dtype=float).T


def _label_axes(ax: Axes, sl: WorkspaceSlice) -> None:
    a, b = sl.grid.names
    ax.set_xlabel(f"{a} [{_SCALE[a][1]}]")
    ax.set_ylabel(f"{b} [{_SCALE[b][1]}]")


def _draw_outside(ax: Axes, sl: WorkspaceSlice) -> list[Any]:
    """The cells outside, coloured by their binding limit; legend handles of those shown."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    binding = sl.map.classification.binding
    img = np.where(binding < 0, np.nan, binding).astype(float)
    cmap = ListedColormap([_LIMIT_COLOURS[n] for n in LIMIT_NAMES])
    ax.imshow(_image(sl, img), origin="lower", extent=_extent(sl), aspect="auto", cmap=cmap,
              vmin=-0.5, vmax=len(LIMIT_NAMES) - 0.5, interpolation="nearest")
    shown = sorted({int(b) for b in binding if b >= 0})
    return [Patch(color=_LIMIT_COLOURS[LIMIT_NAMES[i]], label=f"outside: {LIMIT_NAMES[i]}")
            for i in shown]


def _draw_literal(ax: Axes, sl: WorkspaceSlice | None) -> bool:
    """Outline of the literal layout's region on the same slice; whether there was one."""
    if sl is None or not sl.map.valid.any():
        return False
    a, b = sl.grid.axes
    sa, sb = _SCALE[sl.grid.names[0]][0], _SCALE[sl.grid.names[1]][0]
    mask = _image(sl, sl.map.valid.astype(float))
    if min(mask.shape) >= 2 and 1 < mask.sum() < mask.size:
        ax.contour(sa * a, sb * b, mask, levels=[0.5], **_LITERAL_STYLE)
    else:  # too few cells for an outline
        inside = sl.grid.poses[sl.map.valid]
        ia, ib = (POSE_NAMES.index(n) for n in sl.grid.names)
        ax.plot(sa * inside[:, ia], sb * inside[:, ib], "s", ms=2, color="red")
    return True


def _draw_trajectory(ax: Axes, sl: WorkspaceSlice, poses: np.ndarray) -> bool:
    """The reference trajectory projected on the slice, when the slice goes through it."""
    fixed = [j for j, n in enumerate(POSE_NAMES) if n not in sl.grid.names]
    lo, hi = poses[:, fixed].min(axis=0), poses[:, fixed].max(axis=0)
    base = sl.grid.base[fixed]
    spacing = min(sl.grid.spacing)
    near = bool(np.all((base >= lo - spacing) & (base <= hi + spacing)))
    if sl.grid.names == ("alpha", "beta"):
        near = True  # the tilt plane at the home position
    if not near:
        return False
    ia, ib = (POSE_NAMES.index(n) for n in sl.grid.names)
    ax.plot(_SCALE[sl.grid.names[0]][0] * poses[:, ia], _SCALE[sl.grid.names[1]][0] * poses[:, ib],
            **_TRAJ_STYLE)
    return True


def workspace_slices_figure(study: WorkspaceStudy, path: str | Path,
                            title: str = "Workspace slices: cond(J_H) inside, the binding limit "
                            "outside") -> Path:
    """x-y at three heights, x-z and the tilt plane at home, ours beside the literal layout.

    Args:
        study: The workspace study.
        path: Output file; its suffix is replaced by ``.png``.
        title: Figure title.

    Returns:
        The PNG path.
    """
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.lines import Line2D

    ours, lit = study.ours, study.literal_relaxed
    fig = new_figure((FIGURE_WIDTH_IN, 8.0), left=0.07, right=0.86, bottom=0.07, top=0.91,
                     wspace=0.32, hspace=0.32)
    axes = fig.subplots(2, 3).ravel()
    conds = [s.map.condition[s.map.valid] for s in ours.slices]
    finite = np.concatenate([c[np.isfinite(c)] for c in conds])
    # The colour bar spans the data drawn (cond >= 1 always; a flat map gets a 1 % band).
    lo = float(finite.min()) if finite.size else 1.0
    hi = float(finite.max()) if finite.size else 2.0
    lo, hi = max(1.0, lo), max(hi, 1.01 * max(1.0, lo))
    norm = LogNorm(vmin=lo, vmax=hi) if hi > 10 * lo else Normalize(vmin=lo, vmax=hi)
    handles: dict[str, Any] = {}
    im = None
    for ax, sl in zip(axes, ours.slices, strict=False):
        for h in _draw_outside(ax, sl):
            handles[h.get_label()] = h
        cond = np.where(sl.map.valid, sl.map.condition, np.nan)
        im = ax.imshow(_image(sl, cond), origin="lower", extent=_extent(sl), aspect="auto",
                       cmap="viridis", norm=norm, interpolation="nearest")
        if sl.grid.names == ("alpha", "beta"):
            art = np.fmax(sl.map.u_joint_angle_deg, sl.map.s_joint_angle_deg)
            a, b = sl.grid.axes
            grid_img = _image(sl, art)
            if np.isfinite(grid_img).sum() > 4:
                cs = ax.contour(_SCALE["alpha"][0] * a, _SCALE["beta"][0] * b, grid_img,
                                levels=list(JOINT_CONTOURS_DEG), colors="white",
                                linewidths=0.8, linestyles="--")
                ax.clabel(cs, fmt="%g°", fontsize=MIN_FONT_PT)
                handles["joint"] = Line2D([], [], color="0.4", linestyle="--",
                                          label="joint articulation [deg]")
        if _draw_literal(ax, lit.slice(sl.name)):
            handles["literal"] = Line2D([], [], color="red",
                                        label="paper's literal layout (no margin, no cond bound)")
        if _draw_trajectory(ax, sl, ours.trajectory.poses):
            handles["trajectory"] = Line2D([], [], **_TRAJ_STYLE, label="reference trajectory")
        ext = _extent(sl)
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        _title(ax, f"{sl.title}: {_area_text(sl)}", fontsize=9)
        _label_axes(ax, sl)
    spare = axes[len(ours.slices):]
    for ax in spare:
        ax.axis("off")
    if im is not None:
        cax = fig.add_axes((0.915, 0.15, 0.015, 0.7))
        fig.colorbar(im, cax=cax, label="cond(J_H) [-]")  # length-consistent: the caption
    legend_ax = spare[0] if len(spare) else axes[-1]
    legend_ax.legend(handles=list(handles.values()), loc="center", fontsize=LEGEND_FONT_PT)
    fig.suptitle(title)
    return _finish(fig, path, False)  # type: ignore[return-value]


def _area_text(sl: WorkspaceSlice) -> str:
    if sl.grid.names == ("alpha", "beta"):
        return f"{sl.area * (180.0 / np.pi) ** 2:.0f} deg²"
    return f"{sl.area * 1e4:.0f} cm²"


def workspace_maps_figure(study: WorkspaceStudy, path: str | Path,
                          title: str | None = None) -> Path:
    """Conditioning, singularity distance, forces and internal-force range at the home height.

    Args:
        study: The workspace study.
        path: Output file; its suffix is replaced by ``.png``.
        title: Figure title (default names the slice and the acceleration).

    Returns:
        The PNG path.
    """
    ours = study.ours
    home_name = f"xy_z{ours.robot.home_pose[2]:+.3f}"
    sl = ours.slice(home_name) or ours.slices[0]
    m = sl.map
    with np.errstate(invalid="ignore"):
        panels = [
            ("cond(J_H) [-]", m.condition, "viridis"),
            ("distance to a singularity min(d_I, d_II) [-]", m.singularity_distance, "magma"),
            ("static max |u*| under gravity [N]", m.max_static_force, "cividis"),
            ("admissible internal-force range [kN]", 1e-3 * m.internal_width, "plasma"),
            (f"peak force for any {study.accel:g} m/s² start [N]", m.peak_force, "cividis"),
            ("largest joint articulation [deg]",
             np.fmax(m.u_joint_angle_deg, m.s_joint_angle_deg), "viridis"),
        ]
    # wspace leaves each panel's y label clear of the colour bar of the panel on its left.
    fig = new_figure((FIGURE_WIDTH_IN, 7.5), left=0.07, right=0.96, bottom=0.08, top=0.9,
                     wspace=0.55, hspace=0.35)
    axes = fig.subplots(2, 3).ravel()
    for ax, (label, values, cmap) in zip(axes, panels, strict=True):
        v = np.where(m.valid, values, np.nan)
        im = ax.imshow(_image(sl, v), origin="lower", extent=_extent(sl), aspect="auto",
                       cmap=cmap, interpolation="nearest")
        fig.colorbar(im, ax=ax, fraction=0.05, pad=0.03)
        _draw_trajectory(ax, sl, ours.trajectory.poses)
        _draw_literal(ax, study.literal_relaxed.slice(sl.name))
        ext = _extent(sl)
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        _title(ax, label, fontsize=9)
        _label_axes(ax, sl)
    fig.suptitle(title or f"Our layout on the {sl.title} slice (black: reference trajectory, "
                 f"red: paper's literal layout)")
    return _finish(fig, path, False)  # type: ignore[return-value]


def _outline_3d(ax: Any, lay: LayoutWorkspace, colour: str) -> None:
    """The valid region's outline at each height of the volume grid, in mm."""
    vol = lay.volume
    if vol.grid is None or vol.map is None or not vol.map.valid.any():
        return
    valid = vol.grid.reshape(vol.map.valid)
    x, y, z = (1e3 * a for a in vol.grid.axes)
    for k in range(valid.shape[2]):
        layer = valid[:, :, k].astype(float)
        if layer.sum() == 0:
            continue
        if min(layer.shape) >= 2 and layer.sum() < layer.size:
            ax.contour(x, y, layer.T, levels=[0.5], zdir="z", offset=z[k], colors=colour,
                       linewidths=0.8)
        else:
            ax.scatter(*np.meshgrid(x, y, indexing="ij"), zs=z[k], s=2, color=colour)


def workspace_volume_figure(study: WorkspaceStudy, path: str | Path,
                            title: str = "Constant-orientation workspace (home tilt)") -> Path:
    """The workspace in 3-D and its cross-section area against height, ours and the literal.

    Args:
        study: The workspace study.
        path: Output file; its suffix is replaced by ``.png``.
        title: Figure title.

    Returns:
        The PNG path.
    """
    ours, lit = study.ours, study.literal_relaxed
    fig = new_figure((FIGURE_WIDTH_IN, 6.0), left=0.02, right=0.97, bottom=0.27, top=0.88,
                     wspace=0.15)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    _outline_3d(ax3, ours, "tab:blue")
    _outline_3d(ax3, lit, "red")
    tr = 1e3 * ours.trajectory.poses
    ax3.plot(tr[:, 0], tr[:, 1], tr[:, 2], **_TRAJ_STYLE)
    zs = [1e3 * lay.volume.grid.axes[2] for lay in (ours, lit) if lay.volume.grid is not None]
    if zs:
        ax3.set_zlim(min(z.min() for z in zs), max(z.max() for z in zs))
    from matplotlib.ticker import MaxNLocator

    for axis, name in ((ax3.xaxis, "x"), (ax3.yaxis, "y"), (ax3.zaxis, "z")):
        axis.set_major_locator(MaxNLocator(5))
        axis.set_label_text(f"{name} [mm]")
        axis.labelpad = 10
    _title(ax3, f"outlines at each grid height: ours (blue, {ours.volume.volume_l:.1f} L), "
                  f"literal (red)", fontsize=9)
    ax = fig.add_subplot(1, 2, 2)
    for lay, colour, label in (
            (ours, "tab:blue", f"ours: {ours.volume.volume_l:.2f} L"),
            (lit, "red", f"literal, no margin or cond bound: {1e3 * lit.volume.volume_l:.1f} mL"),
    ):
        z, area = lay.volume.area_profile()
        if z.size:
            a = np.where(area > 0, 1e4 * area, np.nan)
            ax.semilogx(a, 1e3 * z, "o-", ms=3, color=colour, label=label)
    ax.plot([], [], " ", label=f"literal under our limits: {study.literal.volume.volume_l:.1f} L")
    ax.axhline(1e3 * ours.robot.home_pose[2], color="0.5", linestyle=":", label="home height")
    ax.set_xlabel("cross-section area [cm²] (log)")
    ax.set_ylabel("z [mm]")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=LEGEND_FONT_PT, loc="upper center", bbox_to_anchor=(0.5, -0.14),
              ncols=2, frameon=False)  # below the axes, never over the profile
    _title(ax, "cross-section area against height (its integral is the volume)", fontsize=9)
    fig.suptitle(title)
    return _finish(fig, path, False)  # type: ignore[return-value]
