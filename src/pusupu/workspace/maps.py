r"""Conditioning, singularity distance, forces and internal-force ranges over many poses.

For every pose inside the workspace (:func:`~pusupu.workspace.limits.classify`), at rest:

* cond(J_H) and the **distance to the nearest singularity**. The leg constraints
  :math:`n_i \cdot (v_{B_i} - \dot l_i e_z) = 0` read :math:`A \dot l = B \dot q` with
  :math:`A = \mathrm{diag}(n_{iz})` and unit-norm-bounded rows
  :math:`B_i = (n_i^T, (\rho_i \times n_i)^T W)`, so :math:`J_H = A^{-1} B`. The robot is
  singular where A loses rank (a **serial**, type I singularity: a horizontal link, the slider
  moves without moving the platform) or where :math:`B S` does, :math:`S = \mathrm{diag}(1, 1,
  1, 1/r, 1/r)` (a **parallel**, type II singularity: the platform moves with the sliders
  locked, as the literal layout does at home). By the Eckart–Young theorem the smallest singular
  value of a matrix is its spectral-norm distance to the nearest rank-deficient matrix, so
  :math:`d_{I} = \min_i |n_{iz}|` and :math:`d_{II} = \sigma_{min}(B S)` are the distances to
  the two kinds, both dimensionless and at most about 1, and the map's distance is
  :math:`d = \min(d_I, d_{II})` [-]. Neither blows up where the other kind vanishes, unlike
  :math:`\sigma_{min}(J_H S)`, whose rows grow like :math:`1/n_{iz}` towards a serial
  singularity. A pose-space distance would need the singular set itself, which mostly lies
  outside the reachable region; these are defined wherever the legs reach and are cheap to
  vectorise.
* the static minimum-norm slider forces :math:`u^*` under gravity (:class:`KaneModel` with zero
  velocity and acceleration) [N];
* the internal-force levels :math:`\lambda` with :math:`u^* + \lambda n` inside the actuator
  bounds :math:`\pm` :attr:`MotorParams.force_bound` (the proxsuite QP's feasible segment,
  :func:`~pusupu.dynamics.allocation.internal_force_range`) [N];
* the **peak force for an acceleration** a: the largest slider force any acceleration from rest
  of scaled magnitude :math:`\|(\ddot x, \ddot y, \ddot z, r\ddot\alpha, r\ddot\beta)\| \le a`
  needs, :math:`\max_i (|u^*_i| + a \|K_i\|)`, exact because :math:`u^*` is affine in the
  acceleration at rest (K's columns are the force changes of five unit accelerations) [N];
* the joint articulations the pose asks of the U-joints (angle between the link and its
  direction at home, the U-joint's neutral axis) and of the spherical hinges (the same in the
  platform frame) [deg], from the classification: the parameters give no joint-angle limit, so
  they are reported (and classified only when a limit is given).

Where J_H is singular (only reachable when the conditioning bound is off) the forces are
undefined and stay NaN.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..dynamics import InverseDynamicsResult, KaneModel, internal_force_range, min_norm_solution
from ..errors import InputError
from ..linalg import solve
from ..validation import as_batch
from .limits import CHUNK, Classification, WorkspaceLimits, classify

#: Default acceleration of the peak-force map [m/s^2] (scaled norm, about 0.1 g).
DEFAULT_ACCEL = 1.0


@dataclass(frozen=True)
class WorkspaceMap:
    """Per-pose quantities of N poses; NaN outside the workspace.

    Attributes:
        classification: Limits, margins, cond(J_H) and singular values of every pose.
        singularity_distance: Distance to the nearest singularity of either kind,
            min(d_I, d_II), shape (N,) [-].
        static_forces: Minimum-norm slider forces under gravity, shape (N, 6) [N].
        internal_direction: Unit internal-force direction n, shape (N, 6) [-].
        internal_low: Lowest admissible internal-force level, shape (N,) [N].
        internal_high: Highest admissible internal-force level, shape (N,) [N].
        force_feasible: Whether the static forces fit the bounds (some lambda works), (N,).
        peak_force: Largest slider force for any acceleration of scaled magnitude ``accel``
            from rest, shape (N,) [N].
        u_joint_angle_deg: Largest U-joint articulation over the legs, shape (N,) [deg].
        s_joint_angle_deg: Largest spherical-hinge articulation over the legs, (N,) [deg].
        accel: The acceleration of ``peak_force`` [m/s^2].
        force_bound: The symmetric actuator bound [N].
        classify_s: Wall time of the classification alone [s].
        wall_s: Wall time of the whole evaluation [s].
    """

    classification: Classification
    singularity_distance: np.ndarray
    static_forces: np.ndarray
    internal_direction: np.ndarray
    internal_low: np.ndarray
    internal_high: np.ndarray
    force_feasible: np.ndarray
    peak_force: np.ndarray
    u_joint_angle_deg: np.ndarray
    s_joint_angle_deg: np.ndarray
    accel: float
    force_bound: float
    classify_s: float
    wall_s: float

    @property
    def valid(self) -> np.ndarray:
        """Inside the workspace, shape (N,)."""
        return self.classification.valid

    @property
    def condition(self) -> np.ndarray:
        """Length-consistent cond(J_H), shape (N,) [-] (inf where reach fails)."""
        return self.classification.condition

    @property
    def parallel_distance(self) -> np.ndarray:
        """Distance to a parallel (type II) singularity sigma_min(B S), (N,) [-] (NaN outside)."""
        return np.where(self.valid, self.classification.parallel_distance, np.nan)

    @property
    def serial_distance(self) -> np.ndarray:
        """Distance to a serial (type I) singularity min |n_iz|, (N,) [-] (NaN outside)."""
        return np.where(self.valid, self.classification.serial_distance, np.nan)

    @property
    def internal_width(self) -> np.ndarray:
        """Width of the admissible internal-force range, shape (N,) [N] (NaN outside)."""
        return self.internal_high - self.internal_low

    @property
    def max_static_force(self) -> np.ndarray:
        """Largest |u*_i| over the sliders, shape (N,) [N]."""
        with np.errstate(invalid="ignore"):
            return np.max(np.abs(self.static_forces), axis=1)

    @property
    def poses_per_s(self) -> float:
        """Evaluation speed [poses/s]: every pose classified, the valid ones mapped."""
        return self.valid.size / self.wall_s if self.wall_s > 0 else float("inf")

    @property
    def classify_poses_per_s(self) -> float:
        """Classification speed [poses/s]."""
        return self.valid.size / self.classify_s if self.classify_s > 0 else float("inf")

    @property
    def dynamics_poses_per_s(self) -> float:
        """Speed of the force maps on the valid poses [poses/s] (six Kane states per pose)."""
        dt = self.wall_s - self.classify_s
        return int(self.valid.sum()) / dt if dt > 0 else float("inf")


def workspace_map(robot: Robot, poses: np.ndarray, accel: float = DEFAULT_ACCEL,
                  limits: WorkspaceLimits | None = None,
                  force_bound: float | None = None) -> WorkspaceMap:
    """Classify N poses and map conditioning, forces and internal forces where they are valid.

    Vectorised over the batch (chunks of :data:`~pusupu.workspace.limits.CHUNK` poses); the
    dynamics runs on the valid poses only, without the simulation's workspace check, so relaxed
    ``limits`` (e.g. the paper's literal layout with no reach margin) can be mapped too.

    Args:
        robot: The robot.
        poses: Poses (N, 5) or (5,) [m, rad].
        accel: Scaled acceleration magnitude of the peak-force map [m/s^2], >= 0.
        limits: The limits (default: the robot's parameters').
        force_bound: Symmetric actuator bound [N] (default: rated current x force per amp).

    Returns:
        The maps (NaN outside the workspace).

    Raises:
        InputError: Wrong shape or non-finite poses, or a negative ``accel``.
    """
    t0 = time.perf_counter()
    P, _ = as_batch(poses, 5, "poses")
    if not (np.isfinite(accel) and accel >= 0):
        raise InputError(f"accel: expected a finite acceleration >= 0 m/s^2, got {accel!r}")
    bound = robot.params.motor.force_bound if force_bound is None else float(force_bound)
    cls = classify(robot, P, limits)
    classify_s = time.perf_counter() - t0
    N = P.shape[0]
    sigma = np.fmin(cls.parallel_distance, cls.serial_distance)
    sigma[~cls.valid] = np.nan
    u_s = np.full((N, 6), np.nan)
    n_dir = np.full((N, 6), np.nan)
    lam_lo = np.full(N, np.nan)
    lam_hi = np.full(N, np.nan)
    feasible = np.zeros(N, dtype=bool)
    peak = np.full(N, np.nan)
    idx = np.flatnonzero(cls.valid & np.isfinite(cls.condition))
    if idx.size:
        kane = KaneModel(robot)
        r = robot.params.geometry.platform_radius
        unit = np.diag([1.0, 1.0, 1.0, 1.0 / r, 1.0 / r])  # accelerations S e_j
        lo_b, hi_b = np.full(6, -bound), np.full(6, bound)
        for lo in range(0, idx.size, CHUNK):
            k = idx[lo:lo + CHUNK]
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                _map_chunk(kane, P[k], accel, unit, lo_b, hi_b, k, u_s, n_dir, lam_lo, lam_hi,
                           feasible, peak)
        bad = ~(np.isfinite(u_s).all(axis=1) & np.isfinite(peak))  # numerically singular G
        u_s[bad], n_dir[bad] = np.nan, np.nan
        lam_lo[bad], lam_hi[bad], peak[bad] = np.nan, np.nan, np.nan
        feasible[bad] = False
    return WorkspaceMap(classification=cls, singularity_distance=sigma, static_forces=u_s,
                        internal_direction=n_dir, internal_low=lam_lo, internal_high=lam_hi,
                        force_feasible=feasible, peak_force=peak,
                        u_joint_angle_deg=np.where(cls.valid, cls.u_joint_angle_deg, np.nan),
                        s_joint_angle_deg=np.where(cls.valid, cls.s_joint_angle_deg, np.nan),
                        accel=float(accel), force_bound=bound,
                        classify_s=classify_s, wall_s=time.perf_counter() - t0)


def _map_chunk(kane: KaneModel, P: np.ndarray, accel: float, unit: np.ndarray,
               lo_b: np.ndarray, hi_b: np.ndarray, k: np.ndarray, u_s: np.ndarray,
               n_dir: np.ndarray, lam_lo: np.ndarray, lam_hi: np.ndarray, feasible: np.ndarray,
               peak: np.ndarray) -> None:
    M = P.shape[0]
    zero = np.zeros_like(P)
    G, rhs0, _ = kane.generalized_forces(P, zero, zero, check=False)
    u0, n = min_norm_solution(G, rhs0)
    # F' is affine in the acceleration at rest; G depends on the pose only.
    rhs = np.empty((M, 5, 5))
    for j in range(5):
        _, rhs_j, _ = kane.generalized_forces(P, zero, np.broadcast_to(unit[j], P.shape),
                                              check=False)
        rhs[:, :, j] = rhs_j - rhs0
    K = np.swapaxes(G, 1, 2) @ solve(G @ np.swapaxes(G, 1, 2), rhs)  # (M, 6, 5) [N per m/s^2]
    peak[k] = np.max(np.abs(u0) + accel * np.sqrt((K * K).sum(axis=2)), axis=1)
    ident = InverseDynamicsResult(forces=u0, internal_direction=n, G=G, rhs=rhs0,
                                  closure_forces=None, model=kane.name)
    lo, hi, ok = internal_force_range(ident, lo_b, hi_b)
    u_s[k], n_dir[k], lam_lo[k], lam_hi[k], feasible[k] = u0, n, lo, hi, ok
