"""The workspace limits and the classification of a batch of poses against them.

A pose (x, y, z, alpha, beta) is inside the workspace when, in this order of checking:

1. ``above_base``: the platform hangs below the fixed frame (z < 0);
2. ``reach``: every link reaches its hinge with more than ``min_reach_margin`` to spare
   (L minus the horizontal U-joint-to-hinge distance);
3. ``stroke_low`` / ``stroke_high``: every slider is inside its rail stroke
   (``slider_min`` < l_i < ``slider_max``);
4. ``middle_short`` / ``middle_long``: the telescopic middle UPU branch's length |A7 B7| is
   inside the stroke the URDF's prismatic joint ``m_slide`` gives it;
5. ``condition``: the length-consistent cond(J_H) (angular columns times 1/r,
   :attr:`pusupu.description.robot.Robot.jacobian_scale`) is below ``max_condition``;
6. ``joint_angle``: optional, off unless given: every U-joint and spherical hinge articulates
   less than ``max_joint_angle_deg`` from its neutral axis, taken as the link direction at home
   (in frame A for the U-joint on the slider, in the platform frame for the hinge). The robot
   parameters have no joint-angle limit (the paper gives none), so the default limits leave it
   off; the articulations are always computed and reported.

Limits 1-3 and 5 are :func:`pusupu.description.kinematics.workspace_report`'s (the simulation's
check);
limit 4 is the mechanism's own (the two middle tubes cannot separate) and is not part of that
check. Each margin is positive inside, in [m] (cond: [-], joint angle: [deg]); the "binding"
limit of a pose outside is the first violated one in the order above.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..description import kinematics as kin
from ..description.params import Geometry
from ..description.robot import Robot
from ..validation import as_batch

#: The limits in checking order; :attr:`Classification.binding` indexes this tuple.
LIMIT_NAMES = ("above_base", "reach", "stroke_low", "stroke_high", "middle_short",
               "middle_long", "condition", "joint_angle")
#: Unit of each margin.
LIMIT_UNITS = {"above_base": "m", "reach": "m", "stroke_low": "m", "stroke_high": "m",
               "middle_short": "m", "middle_long": "m", "condition": "-", "joint_angle": "deg"}
#: Poses per chunk of the vectorised evaluation (keeps the temporaries in cache).
CHUNK = 4096


@dataclass(frozen=True)
class WorkspaceLimits:
    """Bounds of the workspace; ``None`` switches a limit off.

    Attributes:
        min_reach_margin: Smallest admissible L minus horizontal reach [m].
        slider_min: Lower end of the rails (z of the U-joint centre) [m].
        slider_max: Upper end of the rails [m].
        middle_min_length: Shortest middle-branch length [m], or ``None``.
        middle_max_length: Longest middle-branch length [m], or ``None``.
        max_condition: Bound on the length-consistent cond(J_H) [-], or ``None``.
        max_joint_angle_deg: Bound on every U-joint and hinge articulation [deg], or ``None``
            (the default: the parameters have no joint-angle limit).
    """

    min_reach_margin: float
    slider_min: float
    slider_max: float
    middle_min_length: float | None
    middle_max_length: float | None
    max_condition: float | None
    max_joint_angle_deg: float | None = None

    @classmethod
    def from_geometry(cls, g: Geometry) -> WorkspaceLimits:
        """The limits of a robot's parameters (``robot.toml`` [geometry])."""
        return cls(min_reach_margin=g.min_reach_margin, slider_min=g.slider_min,
                   slider_max=g.slider_max, middle_min_length=g.middle_min_length,
                   middle_max_length=g.middle_max_length, max_condition=g.max_condition)

    def to_dict(self) -> dict[str, float | None]:
        """JSON-friendly dict."""
        return {"min_reach_margin_m": self.min_reach_margin, "slider_min_m": self.slider_min,
                "slider_max_m": self.slider_max, "middle_min_length_m": self.middle_min_length,
                "middle_max_length_m": self.middle_max_length,
                "max_condition": self.max_condition,
                "max_joint_angle_deg": self.max_joint_angle_deg}


@dataclass(frozen=True)
class Classification:
    """Margins of N poses against every limit, and which limit each outside pose breaks.

    Attributes:
        margins: Limit name -> margin of shape (N,), positive inside ([m], condition [-]); the
            smallest over the legs for per-leg limits; NaN where it could not be evaluated
            (e.g. the stroke of a leg that cannot reach); +inf for a limit switched off.
        condition: Length-consistent cond(J_H), shape (N,) [-]; evaluated where every other
            limit holds (the last check), inf elsewhere.
        singular_values: Singular values of J_H diag(1, 1, 1, 1/r, 1/r), descending, shape
            (N, 5) [-], where ``condition`` is evaluated (NaN elsewhere).
        parallel_distance: sigma_min(B S), the distance to a parallel (type II) singularity,
            shape (N,) [-], where ``condition`` is evaluated (see
            :mod:`pusupu.workspace.maps`).
        serial_distance: min_i |n_iz|, the distance to a serial (type I) singularity (a
            horizontal link), shape (N,) [-], where every leg reaches.
        u_joint_angle_deg: Largest U-joint articulation from its neutral axis over the legs,
            shape (N,) [deg] (NaN where reach fails).
        s_joint_angle_deg: Largest spherical-hinge articulation over the legs, (N,) [deg].
        valid: Inside every limit, shape (N,).
        binding: Index into :data:`LIMIT_NAMES` of the first violated limit, -1 inside, (N,).
    """

    margins: dict[str, np.ndarray]
    condition: np.ndarray
    singular_values: np.ndarray
    parallel_distance: np.ndarray
    serial_distance: np.ndarray
    u_joint_angle_deg: np.ndarray
    s_joint_angle_deg: np.ndarray
    valid: np.ndarray
    binding: np.ndarray

    @property
    def count(self) -> int:
        """Number of poses inside the workspace."""
        return int(self.valid.sum())

    def binding_counts(self) -> dict[str, int]:
        """Poses outside, per binding limit (every limit named, zeros included)."""
        return {name: int((self.binding == i).sum()) for i, name in enumerate(LIMIT_NAMES)}


def classify(robot: Robot, poses: np.ndarray, limits: WorkspaceLimits | None = None
             ) -> Classification:
    """Classify a batch of poses against the workspace limits (vectorised, chunked).

    Args:
        robot: The robot (geometry and J_H scaling).
        poses: Poses (x, y, z [m], alpha, beta [rad]) of shape (N, 5) or (5,).
        limits: The limits (default: the robot's parameters').

    Returns:
        The margins, conditioning and verdict of every pose.

    Raises:
        InputError: Wrong shape or non-finite poses.
    """
    P, _ = as_batch(poses, 5, "poses")
    lim = WorkspaceLimits.from_geometry(robot.params.geometry) if limits is None else limits
    N = P.shape[0]
    margins = {name: np.full(N, np.nan) for name in LIMIT_NAMES}
    margins["above_base"] = -P[:, 2]
    cond = np.full(N, np.inf)
    sv = np.full((N, 5), np.nan)
    dist = np.full((N, 2), np.nan)  # parallel, serial
    angles = np.full((N, 2), np.nan)
    below = np.flatnonzero(P[:, 2] < 0.0)
    neutral = neutral_axes(robot)
    for lo in range(0, below.size, CHUNK):
        idx = below[lo:lo + CHUNK]
        _classify_chunk(robot, P[idx], lim, idx, neutral, margins, cond, sv, dist, angles)
    for name, bound in (("middle_short", lim.middle_min_length),
                        ("middle_long", lim.middle_max_length),
                        ("condition", lim.max_condition),
                        ("joint_angle", lim.max_joint_angle_deg)):
        if bound is None:
            margins[name] = np.where(P[:, 2] < 0.0, np.inf, np.nan)
    ok = np.stack([margins[n] > 0 for n in LIMIT_NAMES], axis=1)  # NaN compares False
    valid = np.asarray(ok.all(axis=1))
    binding = np.where(valid, -1, np.argmin(ok, axis=1))
    return Classification(margins=margins, condition=cond, singular_values=sv,
                          parallel_distance=dist[:, 0], serial_distance=dist[:, 1],
                          u_joint_angle_deg=angles[:, 0], s_joint_angle_deg=angles[:, 1],
                          valid=valid, binding=binding)


@functools.lru_cache(maxsize=16)
def neutral_axes(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Neutral axes of the joints, shape (6, 3) each: the home link directions (A_i to B_i).

    Returns:
        (in frame A, the U-joints' on the sliders; in the platform frame, the hinges').
    """
    mot = kin.platform_motion(robot, robot.home_pose)
    n0 = mot.n[0]
    return n0, n0 @ mot.R[0]  # rows R_home^T n0_i


def joint_angles(motion: kin.PlatformMotion, neutral: tuple[np.ndarray, np.ndarray]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Articulation of every U-joint and hinge from its neutral axis [deg], (N, 6) each."""
    n0, n0_local = neutral
    links = motion.n
    cos_u = np.clip(np.einsum("mki,ki->mk", links, n0), -1.0, 1.0)
    local = np.einsum("mji,mkj->mki", motion.R, links)  # R^T n
    cos_s = np.clip(np.einsum("mki,ki->mk", local, n0_local), -1.0, 1.0)
    return np.degrees(np.arccos(cos_u)), np.degrees(np.arccos(cos_s))


def _classify_chunk(robot: Robot, P: np.ndarray, lim: WorkspaceLimits, idx: np.ndarray,
                    neutral: tuple[np.ndarray, np.ndarray], margins: dict[str, np.ndarray],
                    cond: np.ndarray, sv: np.ndarray, dist: np.ndarray,
                    angles: np.ndarray) -> None:
    with np.errstate(invalid="ignore"):
        mot = kin.platform_motion(robot, P)
    g = robot.params.geometry
    dx = mot.B[:, :, 0] - robot.rail_xy[None, :, 0]
    dy = mot.B[:, :, 1] - robot.rail_xy[None, :, 1]
    reach = g.link_length - np.sqrt(dx * dx + dy * dy)
    margins["reach"][idx] = reach.min(axis=1) - lim.min_reach_margin
    reached = np.all(reach > 0.0, axis=1)  # sliders (and J_H) exist
    s = np.where(reached[:, None], mot.sliders, np.nan)
    margins["stroke_low"][idx] = s.min(axis=1) - lim.slider_min
    margins["stroke_high"][idx] = lim.slider_max - s.max(axis=1)
    d = mot.middle.q[:, 2]
    if lim.middle_min_length is not None:
        margins["middle_short"][idx] = d - lim.middle_min_length
    if lim.middle_max_length is not None:
        margins["middle_long"][idx] = lim.middle_max_length - d
    # cond(J_H) is checked last: evaluate it where every other limit holds.
    k = np.flatnonzero(reached & (margins["reach"][idx] > 0) & (margins["stroke_low"][idx] > 0)
                       & (margins["stroke_high"][idx] > 0)
                       & ~(margins["middle_short"][idx] <= 0)
                       & ~(margins["middle_long"][idx] <= 0))
    with np.errstate(invalid="ignore"):
        ua, sa = joint_angles(mot, neutral)
    ua, sa = ua.max(axis=1), sa.max(axis=1)  # NaN where some leg cannot reach
    angles[idx, 0], angles[idx, 1] = ua, sa
    if lim.max_joint_angle_deg is not None:
        margins["joint_angle"][idx] = lim.max_joint_angle_deg - np.maximum(ua, sa)
    dist[idx, 1] = np.where(reached, np.abs(mot.n[:, :, 2]).min(axis=1), np.nan)
    if k.size:
        JS = mot.jacobian[k] * robot.jacobian_scale[None, None, :]
        s_k = np.linalg.svd(JS, compute_uv=False)
        with np.errstate(divide="ignore"):
            c = np.where(s_k[:, -1] > 0, s_k[:, 0] / s_k[:, -1], np.inf)
        sv[idx[k]] = s_k
        cond[idx[k]] = c
        # J_H = A^-1 B with A = diag(n_iz): B S = A J_H S has rows (n_i, (rho_i x n_i) W / r).
        BS = JS * np.abs(mot.n[k, :, 2])[:, :, None]
        dist[idx[k], 0] = np.linalg.svd(BS, compute_uv=False)[:, -1]
    if lim.max_condition is not None:
        m = np.full(P.shape[0], np.nan)
        m[k] = lim.max_condition - cond[idx[k]]
        margins["condition"][idx] = m
