"""Build the Meshcat scene and animation of a robot motion, with every body placed by Pinocchio.

The URDF visuals are loaded by :class:`pinocchio.visualize.MeshcatVisualizer`; each animation
frame's body placements come from ``pin.forwardKinematics`` + ``pin.updateGeometryPlacements``
at the tree configuration :meth:`pusupu.description.robot.Robot.tree_state` gives for that frame's
pose,
so what is drawn is the model that is simulated. The six driving forces are arrows beside the
rails, in two groups the page toggles between: the *deviation* of each actual force from its
theoretical value (its own scale and colour map: 2-8 N apart out of 200 N are visible), and the
*total* forces (the actual and the theoretical force side by side). The platform centre's path
is a line drawn over everything, a dark arrow is gravity, the camera frames the whole robot
over the whole motion, and a small motion can be magnified about its first pose (stated in the
legend).

Nothing here opens a server: the scene is recorded as Meshcat commands that
:mod:`pusupu.visualization.static_html` writes into a page or
:mod:`pusupu.visualization.server` sends to a live viewer.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..description.robot import SLIDER_JOINTS, Robot
from ..description.urdf import urdf_text
from ..errors import InputError
from ..options import ARROW_MODES
from .interrupts import interrupts_kept
from .result_file import check_series

if TYPE_CHECKING:
    import meshcat

#: Meshcat node (under ``/meshcat``) of the robot's visuals: ``robot/visuals/<link>_<k>``.
ROBOT_NODE = "robot"
#: Meshcat node of the force arrows: ``forces/<actual|theory>/slider_<i>``.
FORCES_NODE = "forces"
#: Meshcat node of the platform-centre path.
TRACE_NODE = "trace/platform"
#: Server-side node that holds the ``set_animation`` command (see :class:`LastSetAnimation`).
ANIMATION_NODE = "/pusupu_animation"
#: Joint whose frame is the platform frame.
PLATFORM_JOINT = "m_u5"

ARROW_MAX_LENGTH = 0.20  # [m] arrow of the largest force magnitude in the data (each group)
ARROW_RADIAL_OFFSET = 0.07  # [m] arrows stand this far outside the rail, clear of the slider
ARROW_SIDE_OFFSET = 0.022  # [m] half gap between the actual and the theoretical arrow
ARROW_MIN_SCALE = 1e-4  # [-] a zero force keeps a non-singular (invisible) arrow
# [m] an arrow shorter than this is also thinner, in proportion: a short arrow is a small arrow
# and a zero one a point (at full width its head would be a flat disc: the head is 0.3 of the
# length but ~2 cm wide)
ARROW_FULL_WIDTH_LENGTH = 0.08
BRANCH_LABEL_OUT = 0.06  # [m] branch numbers stand this far outside the rail's top
BRANCH_LABEL_UP = 0.03  # [m] and this far above it
#: The force-controlled branch (1-based), marked in the view.
FORCE_BRANCH = 6
MAX_FRAMES = 100_000  # [-] guard against an fps/time-scale typo that would fill the memory

#: Magnitude colour map stops (fraction of the largest force -> RGB): light cyan to dark teal,
#: no colour of the robot's (the URDF's grey, dark, blue, orange, green and red parts).
COLOR_STOPS = ((0.0, (0.0, 0.9, 0.9)), (0.5, (0.0, 0.6, 0.62)), (1.0, (0.0, 0.35, 0.45)))
#: Deviation colour map (fraction of the largest |actual - theory| -> RGB): yellow, pink, dark
#: purple (none of the robot's colours either; tests/test_viewer.py checks the distances).
DEVIATION_STOPS = ((0.0, (1.0, 0.95, 0.3)), (0.5, (0.95, 0.5, 0.8)), (1.0, (0.45, 0.0, 0.55)))
#: Style of each arrow kind: (side offset sign, opacity, shaft radius [m], head radius [m]).
FORCE_STYLE = {"actual": (-1.0, 1.0, 0.008, 0.02), "theory": (1.0, 0.45, 0.006, 0.016),
               "deviation": (0.0, 1.0, 0.009, 0.022)}
TRACE_COLOR = 0xD62FD6
#: Meshcat node of the gravity arrow, its colour and length [m].
GRAVITY_NODE = "gravity"
GRAVITY_COLOR = 0x303030
GRAVITY_LENGTH = 0.15
#: Camera direction from the orbit centre (world; the camera looks back along it).
CAMERA_DIRECTION = (0.95, -0.80, 0.50)
#: meshcat's camera: vertical field of view [deg]; the framing assumes this aspect [-].
CAMERA_FOV_DEG = 75.0
CAMERA_ASPECT = 1400 / 900
#: Fraction of the half-height (and half-width) the robot's bounding box may take.
FRAME_FILL = 0.92
#: Top band of the view kept for the legend, in half-heights (of 2) [-].
LEGEND_BAND = 0.3
#: Largest motion magnification [-].
MAX_MAGNIFY = 100.0


def import_meshcat() -> Any:
    """Import meshcat, silencing the pyzmq deprecation warning its server module triggers."""
    with warnings.catch_warnings(), interrupts_kept():
        warnings.filterwarnings("ignore", "zmq.eventloop.ioloop is deprecated",
                                DeprecationWarning)
        import meshcat
        import meshcat.animation
        import meshcat.commands
        import meshcat.geometry
    return meshcat


def import_meshcat_visualizer() -> Any:
    """Pinocchio's ``MeshcatVisualizer``, keeping a Ctrl-C that arrives while it imports.

    ``pinocchio.visualize`` imports trimesh, whose ``except BaseException`` around its optional
    imports would swallow the ``KeyboardInterrupt`` (:mod:`.interrupts`).
    """
    with interrupts_kept():
        from pinocchio.visualize import MeshcatVisualizer
    return MeshcatVisualizer


def magnitude_colors(fraction: np.ndarray, stops: tuple = COLOR_STOPS) -> np.ndarray:
    """RGB colours of shape (..., 3) for fractions of the largest magnitude in [0, 1]."""
    f = np.clip(np.asarray(fraction, dtype=float), 0.0, 1.0)
    xs = [s[0] for s in stops]
    return np.stack([np.interp(f, xs, [s[1][c] for s in stops]) for c in range(3)], axis=-1)


@dataclass(frozen=True)
class ArrowGroup:
    """One group of force arrows and how to read it.

    Attributes:
        kinds: The arrow kinds drawn (``"actual"``, ``"theory"`` or ``"deviation"``).
        max_value: Largest magnitude drawn [N].
        scale: Arrow length per newton [m/N] (0 when every value is 0).
    """

    kinds: tuple[str, ...]
    max_value: float
    scale: float


def camera_placement(points: np.ndarray, direction: tuple = CAMERA_DIRECTION,
                     fov_deg: float = CAMERA_FOV_DEG, aspect: float = CAMERA_ASPECT,
                     fill: float = FRAME_FILL, top_band: float = LEGEND_BAND
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Orbit centre and camera position that frame ``points`` (M, 3) (world, [m]).

    The camera looks along ``-direction`` (z up) at a point above the centre of the points'
    bounding box; its distance is the smallest at which every point projects within ``fill``
    of the half-width and between ``-fill`` and ``fill - top_band`` of the half-height of a
    ``fov_deg`` (vertical) perspective view of ``aspect``: the top band is the legend's.

    Returns:
        (orbit centre (3,), camera position (3,)) [m].
    """
    pts = np.asarray(points, dtype=float)
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
    d = np.asarray(direction, dtype=float)
    d /= np.linalg.norm(d)
    fwd = -d
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    tan_v = math.tan(math.radians(fov_deg) / 2)
    extent = float(np.ptp(pts, axis=0).max())

    def fits(dist: float, shift: float) -> bool:
        v = pts - (centre + shift * up + dist * d)
        depth = v @ fwd
        if np.any(depth <= 0.01):
            return False
        y = (v @ up) / (depth * tan_v)
        return bool(np.all(y >= -fill) and np.all(y <= fill - top_band)
                    and np.all(np.abs(v @ right) / (depth * tan_v * aspect) <= fill))

    def nearest(shift: float) -> float:
        near, far = 0.0, 1.0 + 10 * extent
        if not fits(far, shift):
            return math.inf
        for _ in range(50):
            mid = (near + far) / 2
            near, far = (near, mid) if fits(mid, shift) else (mid, far)
        return far

    shifts = np.linspace(0.0, 0.5, 26) * extent
    dists = [nearest(float(sh)) for sh in shifts]
    k = int(np.argmin(dists))
    target = centre + shifts[k] * up
    return target, target + dists[k] * d


def frame_times(t_start: float, t_end: float, fps: float, time_scale: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Playback and simulated time of each animation frame.

    Frames are ``1/fps`` apart in playback time; playback runs ``time_scale`` times as fast as
    the simulation (0.5 is slow motion). The last frame is clipped to the end of the data, so
    the animation lasts exactly ``(t_end - t_start) / time_scale`` seconds.

    Returns:
        (playback [s], simulated [s]), each of shape (F,) with
        F = ceil(duration * fps) + 1.
    """
    if not (math.isfinite(fps) and fps > 0):
        raise InputError(f"fps must be a positive number of frames per second, got {fps}")
    if not (math.isfinite(time_scale) and time_scale > 0):
        raise InputError(f"time_scale must be > 0 (1 = real time, 0.5 = half speed), got "
                         f"{time_scale}")
    duration = (t_end - t_start) / time_scale
    n = int(math.ceil(duration * fps - 1e-9)) + 1
    if n > MAX_FRAMES:
        raise InputError(f"{n} frames ({duration:.3g} s at {fps} fps) exceed {MAX_FRAMES}; lower "
                         "fps or raise time_scale")
    play = np.minimum(np.arange(n) / fps, duration)
    return play, t_start + play * time_scale


def arrow_mesh(shaft_radius: float, head_radius: float, head_length: float = 0.3,
               segments: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A unit arrow from z = 0 to z = 1: (vertices (V, 3), triangle faces (F, 3)).

    Args:
        shaft_radius: Shaft radius [m] (the arrow is scaled along z only).
        head_radius: Radius of the cone's base [m].
        head_length: Fraction of the unit length taken by the cone.
        segments: Facets around the axis.
    """
    a = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([np.cos(a), np.sin(a), np.zeros(segments)], axis=1)
    z0, z1 = np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0 - head_length])
    parts = [shaft_radius * ring + z0, shaft_radius * ring + z1,  # shaft side
             shaft_radius * ring + z0, z0[None],  # bottom cap: ring, centre
             head_radius * ring + z1, np.array([[0.0, 0.0, 1.0]]),  # cone: ring, tip
             head_radius * ring + z1, z1[None]]  # cone base cap: ring, centre
    offs = np.cumsum([0] + [len(p) for p in parts])
    j = np.arange(segments)
    jn = (j + 1) % segments
    o = offs
    faces = np.concatenate([
        np.stack([o[0] + j, o[0] + jn, o[1] + jn], axis=1),
        np.stack([o[0] + j, o[1] + jn, o[1] + j], axis=1),
        np.stack([o[2] + jn, o[2] + j, np.full(segments, o[3])], axis=1),
        np.stack([o[4] + j, o[4] + jn, np.full(segments, o[5])], axis=1),
        np.stack([o[6] + jn, o[6] + j, np.full(segments, o[7])], axis=1),
    ])
    return np.concatenate(parts), faces


class CommandRecorder:
    """A stand-in for meshcat's ``ViewerWindow`` that keeps the commands instead of sending them.

    ``meshcat.Visualizer(window=CommandRecorder())`` draws into it without starting meshcat's
    ZeroMQ server process.
    """

    def __init__(self) -> None:
        self.commands: list[Any] = []

    def send(self, command: Any) -> None:
        """Record one meshcat command (``SetObject``, ``SetTransform``, ...)."""
        self.commands.append(command)


class ExactSetProperty:
    """A ``set_property`` command with the property name as given.

    meshcat-python lower-cases property names, which is right for ``visible`` or ``position``
    but not for a three.js attribute such as ``renderOrder``.
    """

    def __init__(self, path: str, prop: str, value: Any):
        self.path, self.prop, self.value = path, prop, value

    def lower(self) -> dict[str, Any]:
        """The command as sent to the viewer."""
        return {"type": "set_property", "path": self.path, "property": self.prop,
                "value": self.value}


class LastSetAnimation:
    """meshcat's ``SetAnimation`` command, filed under its own top-level node.

    meshcat's server files ``set_animation`` at the scene root, and replays its scene tree to a
    browser that connects later (and writes ``static_html()``) root first, so the animation
    arrives before the bodies. Clips on a ``<object>`` node (the arrows' scale and colour) then
    bind to a placeholder that ``set_object`` replaces, and stay still. Under a node of its own,
    created last, the command is replayed last. The viewer ignores a ``set_animation``'s path.
    """

    def __init__(self, command: Any):
        self.command = command

    def lower(self) -> dict[str, Any]:
        """The wrapped command's message, with its path moved to :data:`ANIMATION_NODE`."""
        data = self.command.lower()
        data["path"] = ANIMATION_NODE
        return data


@dataclass(frozen=True)
class RobotAnimation:
    """A robot motion as Meshcat commands: the scene, then one ``set_animation``.

    Attributes:
        commands: Meshcat command objects in the order to send them.
        animation: The ``meshcat.animation.Animation`` (also the last command's payload).
        frames: Number of animation frames.
        duration: Playback duration [s].
        fps: Frames per second of playback time.
        time_scale: Playback speed relative to the simulation (1 = real time).
        sim_time: Simulated time of each frame, shape (frames,) [s].
        body_nodes: Meshcat paths of the robot's visuals, one per URDF visual.
        force_max: Largest force magnitude drawn [N] (``None`` without forces).
        force_scale: Arrow length per force [m/N] (``None`` without forces).
        force_kinds: The force series drawn (``"actual"``, ``"theory"``).
        groups: The arrow groups drawn, by mode (``"total"``; ``"deviation"`` when both force
            series are given).
        arrows: The group shown first (``"deviation"`` or ``"total"``; ``None`` without
            forces).
        magnify: Motion magnification about the first pose [-] (1 = true motion).
        loop: Whether playback repeats.
        autoplay: Whether playback starts once the page has drawn its first frame.
        camera_target: Orbit centre (world) [m], the centre of the robot's bounding box over
            the motion; the scene under ``/meshcat`` is drawn shifted by minus this, so that
            meshcat's camera, which turns about its world origin, turns about it.
        camera_position: Camera position (world, unshifted) [m].
        bounds: The bounding box of the robot, arrows and path over the motion, (2, 3) [m].
        t_start: Simulated time of the first frame [s].
        branch_labels: Where the page writes each branch's number, (6, 3) world [m]: beside
            the top of its rail.
    """

    commands: tuple[Any, ...] = field(repr=False)
    animation: Any = field(repr=False)
    frames: int
    duration: float
    fps: float
    time_scale: float
    sim_time: np.ndarray = field(repr=False)
    body_nodes: tuple[str, ...] = field(repr=False)
    force_max: float | None
    force_scale: float | None
    force_kinds: tuple[str, ...]
    groups: dict[str, ArrowGroup] = field(default_factory=dict)
    arrows: str | None = None
    magnify: float = 1.0
    loop: bool = False
    autoplay: bool = True
    camera_target: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)
    camera_position: np.ndarray = field(default_factory=lambda: np.ones(3), repr=False)
    bounds: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)), repr=False)
    t_start: float = 0.0
    branch_labels: np.ndarray = field(default_factory=lambda: np.zeros((6, 3)), repr=False)

    def send_to(self, vis: meshcat.Visualizer) -> None:
        """Draw the scene and load the animation in a live ``meshcat.Visualizer``."""
        for cmd in self.commands:
            vis.window.send(cmd)

    def static_html(self, title: str = "pusupu: 6PUS-UPU") -> str:
        """The standalone page (see :func:`pusupu.visualization.static_html.scene_html`)."""
        from .static_html import scene_html

        return scene_html(self, title)


def _models(robot: Robot) -> tuple[Any, Any]:
    xml = urdf_text(robot)
    model = pin.buildModelFromXML(xml)
    visual = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.VISUAL)
    return model, visual


def _interp(sim: np.ndarray, t: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(sim, t, y[:, j]) for j in range(y.shape[1])], axis=-1)


def _check_options(arrows: str, magnify: float) -> None:
    if arrows not in ARROW_MODES:
        raise InputError(f"arrows must be one of {', '.join(ARROW_MODES)}, got {arrows!r}")
    if not (isinstance(magnify, (int, float)) and math.isfinite(magnify)
            and 1.0 <= magnify <= MAX_MAGNIFY):
        raise InputError(f"magnify must be a number in [1, {MAX_MAGNIFY:g}] (1 = true motion), "
                         f"got {magnify!r}")


def _outline_points(visual_model: Any, segments: int = 24) -> list[np.ndarray]:
    """Points on each visual's outline in its own frame, one (P, 3) array per visual [m].

    A cylinder's two rims (its bounding box's corners would frame a disc as a square), a
    sphere's six poles, any other shape's bounding-box corners.
    """
    out = []
    a = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    for g in visual_model.geometryObjects:
        shape = g.geometry
        if type(shape).__name__ == "Cylinder":
            r, h = float(shape.radius), float(shape.halfLength)
            ring = np.stack([r * np.cos(a), r * np.sin(a), np.zeros(segments)], axis=1)
            out.append(np.concatenate([ring + [0, 0, h], ring - [0, 0, h]]))
        elif type(shape).__name__ == "Sphere":
            out.append(float(shape.radius) * np.concatenate([np.eye(3), -np.eye(3)]))
        else:
            shape.computeLocalAABB()
            lo, hi = np.asarray(shape.aabb_local.min_), np.asarray(shape.aabb_local.max_)
            out.append(np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                                 for z in (lo[2], hi[2])]))
    return out


def animate(robot: Robot, t: np.ndarray, pose: np.ndarray,
            forces_actual: np.ndarray | None = None, forces_theory: np.ndarray | None = None,
            fps: float = 30.0, time_scale: float = 1.0, *, arrows: str = "deviation",
            magnify: float = 1.0, loop: bool = False, autoplay: bool = True) -> RobotAnimation:
    """Record the Meshcat scene and animation of a motion of ``robot``.

    Poses and forces are linearly interpolated at the frame times (see :func:`frame_times`);
    each frame's tree configuration comes from :meth:`~pusupu.description.robot.Robot.tree_state`.

    Args:
        robot: The robot to draw.
        t: Sample times of shape (N,) [s], strictly increasing.
        pose: Platform poses of shape (N, 5) (x, y, z [m], alpha, beta [rad]).
        forces_actual: Optional actual slider driving forces of shape (N, 6) [N].
        forces_theory: Optional theoretical slider driving forces of shape (N, 6) [N].
        fps: Animation frames per second of playback time.
        time_scale: Playback speed relative to the simulation (0.5 = half speed).
        arrows: The arrow group shown first: ``"deviation"`` (actual - theory, when both
            series are given) or ``"total"``. The page toggles between them.
        magnify: Draw the motion magnified about the first pose: pose(t) is drawn at
            ``pose[0] + magnify * (pose(t) - pose[0])`` (1 = the true motion; the legend states
            any other factor). The forces are not magnified.
        loop: Repeat the playback.
        autoplay: Start playing once the page has drawn its first frame.

    Returns:
        The recorded scene; send it to a viewer or write it as a page.

    Raises:
        InputError: Bad shapes, non-finite values, a pose no tree configuration reaches (with
            ``magnify``: a magnified pose), a bad ``fps``/``time_scale``/``arrows``/``magnify``.
    """
    meshcat = import_meshcat()
    MeshcatVisualizer = import_meshcat_visualizer()  # noqa: N806 - a class

    mg = meshcat.geometry

    _check_options(arrows, magnify)
    t, pose, fa, ft = check_series(t, pose, forces_actual, forces_theory)
    play, sim = frame_times(float(t[0]), float(t[-1]), float(fps), float(time_scale))
    n = play.shape[0]
    shown = _interp(sim, t, pose)
    if magnify != 1.0:
        shown = pose[0] + magnify * (shown - pose[0])
    q = robot.tree_state(shown, check=False)[0]
    bad = ~np.isfinite(q).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        why = (f"magnified {magnify:g}x about the first pose; use a smaller magnify" if
               magnify != 1.0 else "check the pose units [m, rad]")
        raise InputError(f"the pose at t = {sim[k]:.4f} s has no tree configuration (a leg "
                         f"cannot reach its hinge): {why}")
    forces = {kind: _interp(sim, t, f) for kind, f in (("actual", fa), ("theory", ft))
              if f is not None}

    model, visual_model = _models(robot)
    rec = CommandRecorder()
    vis = meshcat.Visualizer(window=rec)
    viz = MeshcatVisualizer(model, None, visual_model)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=ROBOT_NODE)
    viz.display(q[0])
    vis_type = pin.GeometryType.VISUAL
    body_nodes = tuple(viz.getViewerNodeName(g, vis_type) for g in visual_model.geometryObjects)
    # Bodies on the fixed base never move: they get no animation track.
    moving = [(gid, body_nodes[gid]) for gid, g in enumerate(visual_model.geometryObjects)
              if g.parentJoint != 0]

    anim = meshcat.animation.Animation(default_framerate=fps)
    data, gdata = viz.data, viz.visual_data
    platform = model.getJointId(PLATFORM_JOINT)
    sliders = [model.getJointId(name) for name in SLIDER_JOINTS]
    centre = np.empty((n, 3))
    slider_pos = np.empty((n, 6, 3))
    outlines = _outline_points(visual_model)
    seen: list[np.ndarray] = []  # outline points of the bodies over the motion (world)
    for k in range(n):
        pin.forwardKinematics(model, data, q[k])
        pin.updateGeometryPlacements(model, data, visual_model, gdata)
        frame = anim.at_frame(vis, float(play[k] * fps))
        for gid, node in moving:
            frame[node].set_transform(gdata.oMg[gid].homogeneous)
        centre[k] = data.oMi[platform].translation
        for i, jid in enumerate(sliders):
            slider_pos[k, i] = data.oMi[jid].translation
        if k == 0 or k == n - 1 or k % 10 == 0:
            seen += [pts @ g.rotation.T + g.translation for pts, g in zip(outlines, gdata.oMg,
                                                                          strict=True)]

    groups: dict[str, ArrowGroup] = {}
    if forces:
        groups["total"] = _draw_group(vis, anim, robot, "total", forces, slider_pos, play * fps,
                                      COLOR_STOPS, mg)
        if "actual" in forces and "theory" in forces:
            dev = {"deviation": forces["actual"] - forces["theory"]}
            groups["deviation"] = _draw_group(vis, anim, robot, "deviation", dev, slider_pos,
                                              play * fps, DEVIATION_STOPS, mg)
        # The arrows stand on the sliders, up to ARROW_MAX_LENGTH above or below them.
        ends = slider_pos.reshape(-1, 3)
        seen += [ends + [0.0, 0.0, ARROW_MAX_LENGTH], ends - [0.0, 0.0, ARROW_MAX_LENGTH]]
    shown_first = None if not groups else arrows if arrows in groups else "total"
    for mode in groups:
        vis[f"{FORCES_NODE}/{mode}"].set_property("visible", mode == shown_first)

    trace = vis[TRACE_NODE]
    trace.set_object(mg.Line(mg.PointsGeometry(centre.T.astype(np.float32)),
                             mg.LineBasicMaterial(color=TRACE_COLOR, transparent=True,
                                                  depthTest=False)))
    # Drawn last, over the bodies (meshcat's own set_property lower-cases the name).
    rec.send(ExactSetProperty(f"/meshcat/{TRACE_NODE}/<object>", "renderOrder", 10))
    cloud = np.concatenate(seen)
    lo, hi = cloud.min(axis=0), cloud.max(axis=0)
    tip = _draw_gravity(vis, hi, mg)
    target, position = camera_placement(np.concatenate([cloud, tip]))
    # meshcat's orbit controls turn about the world origin (and its camera looks at it): the
    # scene under /meshcat is shifted so that the framing centre is there.
    shift = np.eye(4)
    shift[:3, 3] = -target
    vis.set_transform(shift)
    x, y, z = position - target  # the camera node is y-up: (x, z, -y)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])
    vis["/Grid"].set_property("visible", False)  # a floor far below the rails adds no cue
    vis["/Axes"].set_property("visible", False)  # the world axes: z is up, gravity is drawn
    rec.send(LastSetAnimation(meshcat.commands.SetAnimation(anim, play=False, repetitions=1)))
    total = groups.get("total")
    radial = robot.rail_xy / np.linalg.norm(robot.rail_xy, axis=1, keepdims=True)
    rail_r = robot.params.geometry.frame_radius  # the drawn rails stand on the frame circle
    labels = np.concatenate([(rail_r + BRANCH_LABEL_OUT) * radial,
                             np.full((6, 1), BRANCH_LABEL_UP)], axis=1)
    return RobotAnimation(commands=tuple(rec.commands), animation=anim, frames=n,
                          duration=float(play[-1]), fps=float(fps),
                          time_scale=float(time_scale), sim_time=sim, body_nodes=body_nodes,
                          force_max=None if total is None else total.max_value,
                          force_scale=None if total is None else total.scale,
                          force_kinds=tuple(forces), groups=groups, arrows=shown_first,
                          magnify=float(magnify), loop=bool(loop), autoplay=bool(autoplay),
                          camera_target=target, camera_position=position,
                          bounds=np.stack([lo, hi]), t_start=float(t[0]), branch_labels=labels)


def _draw_gravity(vis: Any, corner: np.ndarray, mg: Any) -> np.ndarray:
    """A dark arrow pointing down (-z, gravity) beside the top corner ``corner`` [m].

    Returns:
        Its top and tip (2, 3) [m].
    """
    verts, faces = arrow_mesh(0.006, 0.018)
    node = vis[GRAVITY_NODE]
    node.set_object(mg.TriangularMeshGeometry(verts, faces),
                    mg.MeshLambertMaterial(color=GRAVITY_COLOR))
    m = np.diag([1.0, 1.0, -GRAVITY_LENGTH, 1.0])  # the unit arrow flipped: tip down
    m[:3, 3] = corner + [0.05, 0.05, 0.0]
    node.set_transform(m)
    return np.stack([m[:3, 3], m[:3, 3] - [0.0, 0.0, GRAVITY_LENGTH]])


def _draw_group(vis: Any, anim: Any, robot: Robot, mode: str, forces: dict[str, np.ndarray],
                slider_pos: np.ndarray, keys: np.ndarray, stops: tuple, mg: Any) -> ArrowGroup:
    """One arrow group along the rails: base at the slider's height, +z for a positive value.

    Each group has its own scale: its largest magnitude is :data:`ARROW_MAX_LENGTH` long.
    """
    g = robot.params.geometry
    radial = robot.rail_xy / np.linalg.norm(robot.rail_xy, axis=1, keepdims=True)
    radial = np.concatenate([radial, np.zeros((6, 1))], axis=1)
    tangent = np.stack([-radial[:, 1], radial[:, 0], np.zeros(6)], axis=1)
    outward = g.frame_radius - g.rail_radius + ARROW_RADIAL_OFFSET
    biggest = float(max(np.abs(f).max() for f in forces.values()))
    scale = ARROW_MAX_LENGTH / biggest if biggest > 0 else 0.0
    for kind, f in forces.items():
        side, opacity, r_shaft, r_head = FORCE_STYLE[kind]
        verts, faces = arrow_mesh(r_shaft, r_head)
        colors = magnitude_colors(np.abs(f) / biggest if biggest > 0 else np.zeros_like(f),
                                  stops)
        length = f * scale
        width = np.clip(np.abs(length) / ARROW_FULL_WIDTH_LENGTH, ARROW_MIN_SCALE, 1.0)
        length = np.where(np.abs(length) < ARROW_MIN_SCALE,
                          np.where(length < 0, -ARROW_MIN_SCALE, ARROW_MIN_SCALE), length)
        sub = f"{FORCES_NODE}/{mode}" + ("" if kind == mode else f"/{kind}")
        for i in range(6):
            node = f"{sub}/slider_{i + 1}"
            vis[node].set_object(mg.TriangularMeshGeometry(verts, faces),
                                 mg.MeshLambertMaterial(color=0xFFFFFF, opacity=opacity))
            base = slider_pos[:, i] + outward * radial[i] + side * ARROW_SIDE_OFFSET * tangent[i]
            mesh = vis[node + "/<object>"]
            for k in range(keys.shape[0]):
                frame = anim.at_frame(mesh, float(keys[k]))
                frame.set_property("position", "vector3", base[k].tolist())
                w = float(width[k, i])
                frame.set_property("scale", "vector3", [w, w, float(length[k, i])])
                frame.set_property("material.color", "color", colors[k, i].tolist())
    return ArrowGroup(kinds=tuple(forces), max_value=biggest, scale=scale)
