"""Workspace: limits at their boundaries, a closed-form volume, conditioning, forces, QP range."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from proxsuite import proxqp

from pusupu.cli import main
from pusupu.description.robot import Robot
from pusupu.dynamics import KaneModel, distribute, line_optimum
from pusupu.studies.robot_info import robot_info
from pusupu.studies.workspace import home_conditioning, workspace_study
from pusupu.workspace import (
    LIMIT_NAMES,
    GeometryVariation,
    WorkspaceLimits,
    classify,
    constant_orientation_volume,
    hinge_azimuths,
    literal_paper_params,
    rail_azimuths,
    workspace_map,
)

#: Step across a boundary [m or rad]: far above round-off, far below any cell size.
EPS = 1e-7
#: Relative agreement of two computations of one condition number (SVD against eigvalsh).
COND_RTOL = 1e-9
#: Bisection tolerance of a boundary found by an independent function [m].
BISECT_TOL = 1e-10
#: Force agreement between the proxsuite QP and the closed-form range [N].
QP_TOL_N = 1e-4


def _design(robot: Robot, **geometry) -> Robot:
    g = dataclasses.replace(robot.params.geometry, **geometry)
    return Robot.from_params(dataclasses.replace(robot.params, geometry=g))


def _c(robot: Robot) -> np.ndarray:
    """Centres rail_i - r_i (xy) of the reach discs at zero tilt, (6, 2) [m], from the params."""
    g = robot.params.geometry
    phi, psi = np.radians(g.rail_azimuths_deg), np.radians(g.hinge_azimuths_deg)
    return (g.rail_radius * np.stack([np.cos(phi), np.sin(phi)], 1)
            - g.platform_radius * np.stack([np.cos(psi), np.sin(psi)], 1))


def _pose(robot: Robot, **coords: float) -> np.ndarray:
    p = robot.home_pose.copy()
    for k, v in coords.items():
        p["x y z alpha beta".split().index(k)] = v
    return p


def _bisect(f, lo: float, hi: float) -> float:
    """Root of f on [lo, hi] (f(lo) > 0 >= f(hi)) by bisection."""
    assert f(lo) > 0 >= f(hi)
    while hi - lo > BISECT_TOL:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


def _boundary(robot: Robot, limit: str):
    """(robot, limits, pose on the boundary, outward direction) from an independent formula."""
    g = robot.params.geometry
    lim = WorkspaceLimits.from_geometry(g)
    c = _c(robot)
    h = np.sqrt(g.link_length**2 - (c * c).sum(axis=1))  # link heights at x = y = 0, no tilt
    up = np.array([0, 0, 1.0, 0, 0])
    if limit == "reach":  # along +x at home height: leaving the first reach disc
        rho = g.link_length - g.min_reach_margin
        x = float(np.min(c[:, 0] + np.sqrt(rho**2 - c[:, 1] ** 2)))
        return robot, lim, _pose(robot, x=x), np.array([1.0, 0, 0, 0, 0])
    if limit == "stroke_high":
        return robot, lim, _pose(robot, z=g.slider_max - h.max()), up
    if limit == "middle_long":
        return robot, lim, _pose(robot, z=-g.middle_max_length), -up
    if limit == "stroke_low":  # a longer lower middle link, so the rail end comes first
        r2 = _design(robot, middle_lower_length=0.6)
        return (r2, WorkspaceLimits.from_geometry(r2.params.geometry),
                _pose(r2, z=g.slider_min - h.min()), -up)
    if limit == "middle_short":  # a much longer lower link: its minimum length comes first
        r2 = _design(robot, middle_lower_length=0.9)
        g2 = r2.params.geometry
        return r2, WorkspaceLimits.from_geometry(g2), _pose(r2, z=-g2.middle_min_length), up
    if limit == "condition":  # a tighter bound, crossed along +x (kinematics' own cond)
        r2 = _design(robot, max_condition=3.5)

        def margin(x: float) -> float:
            return 3.5 - float(r2.workspace_report(_pose(r2, x=x)).condition[0])

        x = _bisect(margin, 0.0, 0.14)
        return (r2, WorkspaceLimits.from_geometry(r2.params.geometry), _pose(r2, x=x),
                np.array([1.0, 0, 0, 0, 0]))
    if limit == "joint_angle":  # 20 deg articulation, crossed along +x (closed-form links)
        lim2 = dataclasses.replace(lim, max_joint_angle_deg=20.0)
        z0, L = robot.home_pose[2], g.link_length

        def links(x: float) -> np.ndarray:
            d = np.array([x, 0.0]) - c
            return np.concatenate([d, -np.sqrt(L * L - (d * d).sum(1))[:, None]], 1) / L

        n0 = links(0.0)

        def margin(x: float) -> float:
            cos = np.clip((links(x) * n0).sum(1), -1, 1)
            return 20.0 - float(np.degrees(np.arccos(cos)).max())

        assert z0 == robot.home_pose[2]
        return robot, lim2, _pose(robot, x=_bisect(margin, 0.0, 0.14)), np.array([1.0, 0, 0,
                                                                                    0, 0])
    if limit == "above_base":
        return robot, lim, _pose(robot, z=0.0), up
    raise AssertionError(limit)


@pytest.mark.parametrize("limit", LIMIT_NAMES)
def test_pose_just_inside_and_just_outside_each_limit(robot, limit):
    """EPS inside a limit's boundary (found by a formula of its own) a pose is in; EPS out, not."""
    r, lim, p, out = _boundary(robot, limit)
    inside, outside = p - EPS * out, p + EPS * out
    cls = classify(r, np.stack([inside, outside]), lim)
    if limit == "above_base":  # z = 0 is far outside reach: only the verdict on the base
        assert cls.binding[0] != LIMIT_NAMES.index(limit)
    else:
        assert cls.valid[0], {k: v[0] for k, v in cls.margins.items()}
    assert not cls.valid[1]
    assert LIMIT_NAMES[cls.binding[1]] == limit


def test_classification_agrees_with_the_simulation_check(robot):
    """Without the middle-branch stroke, verdict and cond(J_H) are kinematics.workspace_report's."""
    rng = np.random.default_rng(3)
    poses = robot.home_pose + rng.uniform(-1, 1, (3000, 5)) * np.array([0.2, 0.2, 0.25, 0.6, 0.6])
    lim = dataclasses.replace(WorkspaceLimits.from_geometry(robot.params.geometry),
                              middle_min_length=None, middle_max_length=None)
    mine, ref = classify(robot, poses, lim), robot.workspace_report(poses)
    assert 0.1 < mine.valid.mean() < 0.9  # both verdicts occur
    assert np.array_equal(mine.valid, ref.valid)
    v = mine.valid
    np.testing.assert_allclose(mine.condition[v], ref.condition[v], rtol=COND_RTOL)


def test_volume_of_a_cylindrical_workspace_converges_to_its_closed_form(robot):
    """Rails at the hinges (R_A = r, same azimuths): the workspace is a cylinder pi rho^2 stroke."""
    g = robot.params.geometry
    r = _design(robot, rail_radius=g.platform_radius, hinge_azimuths_deg=g.rail_azimuths_deg,
                home_pose=(0.05, 0.0, -0.5, 0.0, 0.0))
    # Every leg sees the same reach disc |P_xy| <= L - margin and the same slider z + h(|P_xy|):
    # the z interval is the rail stroke at every (x, y). J_H is singular there (cond off).
    lim = dataclasses.replace(WorkspaceLimits.from_geometry(r.params.geometry),
                              middle_min_length=None, middle_max_length=None,
                              max_condition=None)
    exact = math.pi * (g.link_length - g.min_reach_margin) ** 2 * (g.slider_max - g.slider_min)
    errors = [abs(constant_orientation_volume(r, n, limits=lim).volume_l / (1e3 * exact) - 1)
              for n in (12, 24, 48)]
    assert errors[2] < 0.005 and errors[1] < 0.02 and errors[2] < errors[0], errors


def test_our_volume_converges_under_refinement(robot):
    """Our layout's volume changes by under 2 % from a 24- to a 48-cell grid."""
    v24, v48 = (constant_orientation_volume(robot, n).volume_l for n in (24, 48))
    assert abs(v24 / v48 - 1) < 0.02 and v48 > 1.0


def test_home_condition_equals_pusupu_info(capsys):
    """`pusupu workspace --json` reports cond(J_H) at home equal to `pusupu info --json`'s."""
    assert main(["info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)["home"]["cond_JH"]
    assert main(["workspace", "--cells", "6", "--slice-cells", "7", "--json"]) == 0
    ws = json.loads(capsys.readouterr().out)
    assert ws["layouts"]["ours"]["home"]["cond_JH"] == pytest.approx(info, rel=COND_RTOL)


def test_home_conditioning_matches_robot_info_and_classify(robot):
    """The study's home cond(J_H), the classification's and robot_info's are one number."""
    ref = robot_info(robot).home_cond_JH
    assert home_conditioning(robot).condition == pytest.approx(ref, rel=COND_RTOL)
    assert classify(robot, robot.home_pose).condition[0] == pytest.approx(ref, rel=COND_RTOL)


def _valid_poses(robot, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    P = robot.home_pose + rng.uniform(-1, 1, (8 * n, 5)) * np.array([0.12, 0.12, 0.15, 0.3, 0.3])
    return P[classify(robot, P).valid][:n]


def _qp_endpoint(G, rhs, target, lo, hi) -> np.ndarray:
    """proxsuite: the closest point to ``target`` with G u = rhs and lo <= u <= hi."""
    qp = proxqp.dense.QP(6, 5, 0, True)
    qp.settings.eps_abs = 1e-10
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = 1000
    qp.settings.verbose = False
    qp.init(np.eye(6), -target, G, rhs, None, None, None, lo, hi)
    qp.solve()
    assert qp.results.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED
    return qp.results.x


def test_internal_force_range_is_the_qp_interval_and_holds_the_line_optimum(robot):
    """The map's [lam_lo, lam_hi] are proxsuite's extreme internal forces; balance lies inside."""
    bound = 400.0  # [N] tight enough that the bounds shape the interval
    P = _valid_poses(robot, 12, seed=5)
    m = workspace_map(robot, P, force_bound=bound)
    ident = KaneModel(robot).inverse_dynamics(P, np.zeros_like(P), np.zeros_like(P))
    np.testing.assert_allclose(m.static_forces, ident.forces, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(m.internal_direction, ident.internal_direction, atol=1e-12)
    assert m.force_feasible.all()
    lo_b, hi_b = np.full(6, -bound), np.full(6, bound)
    far = 1e4  # [N] a target far along +-n: its projection on the segment is the endpoint
    for k in range(P.shape[0]):
        u, n = ident.forces[k], ident.internal_direction[k]
        top = _qp_endpoint(ident.G[k], ident.rhs[k], u + far * n, lo_b, hi_b)
        low = _qp_endpoint(ident.G[k], ident.rhs[k], u - far * n, lo_b, hi_b)
        assert n @ top == pytest.approx(m.internal_high[k], abs=QP_TOL_N)
        assert n @ low == pytest.approx(m.internal_low[k], abs=QP_TOL_N)
    bal = distribute(ident, "balance", bound)
    np.testing.assert_allclose(bal.forces, line_optimum(ident, "balance", bound), atol=1e-6)
    assert np.all(bal.internal >= m.internal_low - QP_TOL_N)
    assert np.all(bal.internal <= m.internal_high + QP_TOL_N)


def test_static_forces_beyond_the_bound_are_infeasible(robot):
    """A bound below the static forces leaves no admissible internal force: feasible is False."""
    P = _valid_poses(robot, 5, seed=6)
    m = workspace_map(robot, P, force_bound=50.0)  # the platform weighs ~1140 N on 6 sliders
    assert not m.force_feasible.any()
    assert np.all(m.internal_low > m.internal_high)


def test_peak_force_is_attained_and_bounds_every_acceleration(robot):
    """No acceleration of scaled size a needs more than the peak force; the worst one needs it."""
    a = 1.5  # [m/s^2]
    P = _valid_poses(robot, 4, seed=7)
    m = workspace_map(robot, P, accel=a)
    kane = KaneModel(robot)
    S = robot.jacobian_scale
    rng = np.random.default_rng(8)
    zero = np.zeros((1, 5))
    for k in range(P.shape[0]):
        p = P[k:k + 1]
        u0 = kane.inverse_dynamics(p, zero, zero).forces[0]
        K = np.stack([kane.inverse_dynamics(p, zero, (S * e)[None]).forces[0] - u0
                      for e in np.eye(5)], axis=1)  # slider forces per unit scaled acceleration
        dirs = rng.normal(size=(200, 5))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        f = kane.inverse_dynamics(np.repeat(p, 200, 0), np.zeros((200, 5)),
                                  a * dirs * S).forces
        assert np.abs(f).max() <= m.peak_force[k] * (1 + 1e-9)
        i = int(np.argmax(np.abs(u0) + a * np.linalg.norm(K, axis=1)))
        worst = a * np.sign(u0[i]) * K[i] / np.linalg.norm(K[i])
        f_worst = kane.inverse_dynamics(p, zero, (worst * S)[None]).forces[0]
        assert np.abs(f_worst).max() == pytest.approx(m.peak_force[k], rel=1e-9)


def test_literal_layout_has_no_workspace_and_a_null_motion_at_home(robot):
    """Table 3 literally: 0 L under our limits, a sliver without them; home J_H has rank 3."""
    lit = Robot.from_params(literal_paper_params(robot.params))
    assert constant_orientation_volume(lit, 16).volume_l == 0.0
    relaxed = dataclasses.replace(WorkspaceLimits.from_geometry(lit.params.geometry),
                                  min_reach_margin=0.0, max_condition=None)
    v = constant_orientation_volume(lit, 24, limits=relaxed)
    assert 0.0 < v.volume_l < 0.2  # [L]
    h = home_conditioning(lit)
    assert h.rank == 3 and h.null_motions.shape == (2, 5)
    J = lit.motion(lit.home_pose, check=False).jacobian[0]
    for motion in h.null_motions:  # (mm, deg) -> (m, rad): no slider moves
        q = np.concatenate([1e-3 * motion[:3], np.radians(motion[3:])])
        assert np.linalg.norm(J @ q) < 1e-12 * np.linalg.norm(J) * np.linalg.norm(q)


def test_design_family_reproduces_the_shipped_and_the_literal_layouts(robot):
    """Offsets 10 and 20 deg give robot.toml's azimuths; R = R_A and offset 50 give Table 3's."""
    g = robot.params.geometry
    assert rail_azimuths(10.0) == pytest.approx(g.rail_azimuths_deg)
    assert hinge_azimuths(20.0) == pytest.approx(g.hinge_azimuths_deg)
    lit = GeometryVariation(rail_radius=g.frame_radius, hinge_offset_deg=50.0).apply(robot.params)
    assert lit.geometry == literal_paper_params(robot.params).geometry
    assert GeometryVariation().apply(robot.params) is robot.params


def test_study_json_is_finite_and_names_every_layout(robot):
    """The study's dict round-trips through JSON with finite numbers and ours inside."""
    s = workspace_study(robot, volume_cells=8, slice_cells=9)
    d = json.loads(json.dumps(s.to_dict(), allow_nan=False))
    assert set(d["layouts"]) == {"ours", "literal", "literal_relaxed"}
    assert d["layouts"]["ours"]["volume"]["volume_L"] > 1.0
    assert d["layouts"]["literal"]["volume"]["volume_L"] == 0.0
    assert d["layouts"]["ours"]["reference_trajectory"]["inside"] == 1400
    assert len(s.sentences()) == 2 and all(x.endswith(".") for x in s.sentences())


def test_workspace_cli_writes_figures_and_json(tmp_path, capsys):
    """`pusupu workspace --out DIR` writes three figures and workspace.json and prints the table."""
    assert main(["workspace", "--cells", "6", "--slice-cells", "9", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "constant-orientation volume [L]" in text and "paper's literal layout" in text
    data = json.loads((tmp_path / "workspace.json").read_text())
    assert len(data["figures"]) == 3
    for f in data["figures"]:
        assert (tmp_path / f.split("/")[-1]).stat().st_size > 10_000
    assert main(["workspace", "--cells", "1"]) == 2
    assert "--cells: expected an integer >= 2" in capsys.readouterr().err


def test_workspace_figures_are_pngs_and_leak_no_pyplot_figure(robot, tmp_path):
    """The three workspace figures are PNGs with content; none is registered with pyplot."""
    import matplotlib.pyplot as plt
    from matplotlib.image import imread

    from pusupu.report.figures import FIGURE_FILES, workspace_figures

    before = plt.get_fignums()
    paths = workspace_figures(workspace_study(robot, volume_cells=8, slice_cells=11), tmp_path)
    assert plt.get_fignums() == before
    assert [p.name for p in paths] == [FIGURE_FILES[k] for k in
                                       ("workspace_slices", "workspace_maps", "workspace_volume")]
    for p in paths:
        img = imread(p)[..., :3]
        assert img.std() > 0.05 and len(np.unique(img.reshape(-1, 3), axis=0)) > 50, p


def test_workspace_plots_module_imports_no_matplotlib():
    """Importing pusupu.report.workspace_plots does not import matplotlib."""
    code = "import sys, pusupu.report.workspace_plots; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "False"


def test_singularity_distances_vanish_at_their_own_singularities(robot):
    """d_II is 0 where J_H loses rank (literal home); d_I is the flattest link's sine."""
    g = robot.params.geometry
    lit = Robot.from_params(literal_paper_params(robot.params))
    off = dataclasses.replace(WorkspaceLimits.from_geometry(g), min_reach_margin=0.0,
                              max_condition=None)
    home = classify(lit, lit.home_pose, off)
    assert home.valid[0] and home.parallel_distance[0] < 1e-12
    h = math.sqrt(g.link_length**2 - (g.frame_radius - g.platform_radius) ** 2)
    assert home.serial_distance[0] == pytest.approx(h / g.link_length, rel=1e-12)
    # Ours, 0.1 mm inside full reach along +x (100 mm above home, so the flat link's slider
    # stays on its rail): one link nearly flat, the platform still held.
    c = _c(robot)
    reach = c[:, 0] + np.sqrt(g.link_length**2 - c[:, 1] ** 2)
    x = float(reach.min()) - 1e-4
    near = classify(robot, _pose(robot, x=x, z=robot.home_pose[2] + 0.1), off)
    d = np.hypot(x - c[:, 0], c[:, 1]).max()
    assert near.valid[0]
    assert near.serial_distance[0] == pytest.approx(math.sqrt(g.link_length**2 - d * d)
                                                    / g.link_length, rel=1e-9)
    assert near.serial_distance[0] < 0.03 and near.parallel_distance[0] > 0.1
