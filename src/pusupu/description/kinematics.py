r"""Vectorised kinematics of the 6PUS-UPU robot (paper Sect. 2.1, Eqs. (1)-(14)).

Conventions used everywhere in pusupu:

* Fixed frame A: origin O_A at the centre of the fixed platform, z up, gravity along -z.
* Task coordinates (the pose): ``(x, y, z, alpha, beta)`` in [m, m, m, rad, rad]; the platform
  orientation is :math:`R = R_x(\alpha) R_y(\beta) R_z(\gamma)`, with the spin :math:`\gamma`
  a dependent angle fixed by the middle UPU branch (Eq. (2)'s :math:`J_d` is for this
  convention; its element (2, 3) is :math:`-\sin\alpha\cos\beta`, not the printed
  :math:`-\sin\alpha`).
* Middle UPU branch: upper U at A7 = O_A with axes x then y (angles theta1, theta2), a prismatic
  joint along the branch (length d = |A7 B7|), lower U at B7 = the platform origin with axes y
  then x (theta4, theta5), so :math:`R = R_x(\theta_1) R_y(\theta_2 + \theta_4) R_x(\theta_5)`.
  Equating both forms of R gives :math:`\tan\gamma = -\sin\beta \tan(\alpha - \theta_1)`.
* Legs i = 1..6: vertical rail at (x_i, y_i); the slider coordinate l_i is the z of its U-joint
  centre A_i [m] less the leg's zero offset (``Robot.rail_z_offset``, zero as designed); a link
  of length L_i (``Robot.link_lengths``) from A_i to the platform hinge B_i = P + R r_i.

Every function takes batches: poses of shape (N, 5); nothing loops over samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConvergenceError, InputError, WorkspaceError
from ..linalg import inverse_trace
from ..schema import Option
from ..validation import as_batch

if TYPE_CHECKING:  # pragma: no cover
    from .robot import Robot

_EZ = np.array([0.0, 0.0, 1.0])


def rotation(alpha: np.ndarray, beta: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    r"""Rotation matrices :math:`R_x(\alpha) R_y(\beta) R_z(\gamma)` of shape (N, 3, 3)."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    cb, sb = np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    R = np.empty(np.shape(alpha) + (3, 3))
    R[..., 0, 0] = cb * cg
    R[..., 0, 1] = -cb * sg
    R[..., 0, 2] = sb
    R[..., 1, 0] = ca * sg + sa * sb * cg
    R[..., 1, 1] = ca * cg - sa * sb * sg
    R[..., 1, 2] = -sa * cb
    R[..., 2, 0] = sa * sg - ca * sb * cg
    R[..., 2, 1] = sa * cg + ca * sb * sg
    R[..., 2, 2] = ca * cb
    return R


def euler_rate_matrix(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    r"""Matrix :math:`J_d` of Eq. (2), shape (N, 3, 3), mapping Euler rates to omega.

    :math:`\omega = J_d\,(\dot\alpha, \dot\beta, \dot\gamma)`.
    Erratum: element (2, 3) is :math:`-\sin\alpha\cos\beta` (printed :math:`-\sin\alpha`).
    """
    ca, sa = np.cos(alpha), np.sin(alpha)
    cb, sb = np.cos(beta), np.sin(beta)
    J = np.zeros(np.shape(alpha) + (3, 3))
    J[..., 0, 0] = 1.0
    J[..., 1, 1] = ca
    J[..., 2, 1] = sa
    J[..., 0, 2] = sb
    J[..., 1, 2] = -sa * cb
    J[..., 2, 2] = ca * cb
    return J


@dataclass(frozen=True)
class MiddleBranch:
    """Joint motion of the middle UPU branch, each array of shape (N, 5).

    Attributes:
        q: Joint values (theta1, theta2 [rad], d [m], theta4, theta5 [rad]).
        v: Joint rates in [rad/s] and [m/s].
        a: Joint accelerations in [rad/s^2] and [m/s^2].
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


@dataclass(frozen=True)
class PlatformMotion:
    """Positions, velocities and accelerations of every point the dynamics needs.

    Shapes: N samples, 6 legs.

    Attributes:
        pose: Task pose (x, y, z, alpha, beta) of shape (N, 5) in [m, rad].
        vel: Task rates of shape (N, 5) in [m/s, rad/s].
        acc: Task accelerations of shape (N, 5) in [m/s^2, rad/s^2].
        gamma: Dependent spin angle of shape (N,) [rad], with rate and acceleration.
        gamma_dot: [rad/s], shape (N,).
        gamma_ddot: [rad/s^2], shape (N,).
        gamma_grad: Gradient of gamma with respect to the pose, shape (N, 5).
        R: Platform orientation, shape (N, 3, 3).
        omega: Platform angular velocity in frame A, shape (N, 3) [rad/s].
        epsilon: Platform angular acceleration in frame A, shape (N, 3) [rad/s^2].
        W: Map from task rates to omega, shape (N, 3, 5) (partial angular velocities).
        rho: Hinge offsets R r_i in frame A, shape (N, 6, 3) [m].
        B: Hinge positions, shape (N, 6, 3) [m]; ``B_dot``, ``B_ddot`` their derivatives.
        A: Slider U-joint centres, shape (N, 6, 3) [m]; ``A_dot``, ``A_ddot`` likewise.
        sliders: Slider positions l_i, shape (N, 6) [m]; ``sliders_dot``, ``sliders_ddot``.
        n: Link unit vectors from A_i to B_i, shape (N, 6, 3).
        jacobian: J_H of shape (N, 6, 5): slider rates per task rate.
        middle: Joint motion of the middle UPU branch.
    """

    pose: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    gamma: np.ndarray
    gamma_dot: np.ndarray
    gamma_ddot: np.ndarray
    gamma_grad: np.ndarray
    R: np.ndarray
    omega: np.ndarray
    epsilon: np.ndarray
    W: np.ndarray
    rho: np.ndarray
    B: np.ndarray
    B_dot: np.ndarray
    B_ddot: np.ndarray
    A: np.ndarray
    A_dot: np.ndarray
    A_ddot: np.ndarray
    sliders: np.ndarray
    sliders_dot: np.ndarray
    sliders_ddot: np.ndarray
    n: np.ndarray
    jacobian: np.ndarray
    middle: MiddleBranch


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _middle_angles(P: np.ndarray, Pd: np.ndarray, Pdd: np.ndarray):
    """Upper-U angles, branch length, and their first two time derivatives."""
    x, y, z = P[:, 0], P[:, 1], P[:, 2]
    xd, yd, zd = Pd[:, 0], Pd[:, 1], Pd[:, 2]
    xdd, ydd, zdd = Pdd[:, 0], Pdd[:, 1], Pdd[:, 2]
    rho2 = y * y + z * z
    rho = np.sqrt(rho2)
    d = np.sqrt(rho2 + x * x)
    th1 = np.arctan2(y, -z)
    th2 = np.arctan2(-x, rho)
    # theta1 = atan2(y, -z)
    num1 = -z * yd + y * zd
    th1d = num1 / rho2
    rhod = (y * yd + z * zd) / rho
    th1dd = (-z * ydd + y * zdd) / rho2 - 2.0 * th1d * rho * rhod / rho2
    # theta2 = atan2(-x, rho)
    rhodd = (yd * yd + zd * zd + y * ydd + z * zdd) / rho - rhod * rhod / rho
    dd = (x * xd + y * yd + z * zd) / d
    ddd = (xd * xd + yd * yd + zd * zd + x * xdd + y * ydd + z * zdd - dd * dd) / d
    num2 = -rho * xd + x * rhod
    num2d = -rho * xdd + x * rhodd
    th2d = num2 / (d * d)
    th2dd = (num2d - 2.0 * num2 * dd / d) / (d * d)
    return (th1, th1d, th1dd), (th2, th2d, th2dd), (d, dd, ddd)


def _gamma(alpha, beta, th1, vel, th1d, acc, th1dd):
    """Dependent spin gamma (tan gamma = -sin beta tan(alpha - theta1)) and its derivatives."""
    ad, bd = vel[:, 3], vel[:, 4]
    add, bdd = acc[:, 3], acc[:, 4]
    delta = alpha - th1
    dl_d = ad - th1d
    dl_dd = add - th1dd
    sdl, cdl = np.sin(delta), np.cos(delta)
    sb, cb = np.sin(beta), np.cos(beta)
    Nn = sdl * sb
    Dn = cdl
    gamma = -np.arctan2(Nn, Dn)
    Nd = cdl * sb * dl_d + sdl * cb * bd
    Dd = -sdl * dl_d
    Ndd = (-sdl * sb * dl_d**2 + cdl * sb * dl_dd + 2.0 * cdl * cb * dl_d * bd
           - sdl * sb * bd**2 + sdl * cb * bdd)
    Ddd = -cdl * dl_d**2 - sdl * dl_dd
    h = Nn * Nn + Dn * Dn
    num = Dn * Nd - Nn * Dd
    numd = Dn * Ndd - Nn * Ddd
    hd = 2.0 * (Nn * Nd + Dn * Dd)
    gamma_d = -num / h
    gamma_dd = -(numd * h - num * hd) / (h * h)
    return gamma, gamma_d, gamma_dd, (-sb / h, -sdl * cdl * cb / h)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (faster than np.cross for small batched vectors)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


cross = _cross
dot = _dot


def check_below_fixed_frame(pose: np.ndarray) -> None:
    """Raise :class:`WorkspaceError` naming the first pose (N, 5) whose z is not below 0."""
    if np.any(pose[:, 2] >= 0.0):
        k = int(np.argmax(pose[:, 2] >= 0.0))
        raise WorkspaceError(f"sample {k}: the platform must hang below the fixed frame "
                             f"(z < 0), got z = {pose[k, 2]:.4g} m", sample=k, pose=pose[k])


def platform_motion(robot: Robot, pose: np.ndarray, vel: np.ndarray | None = None,
                    acc: np.ndarray | None = None) -> PlatformMotion:
    """Full kinematics of a batch of platform states (no workspace check).

    Args:
        robot: The robot description.
        pose: Poses of shape (N, 5) in [m, rad].
        vel: Task rates of shape (N, 5) [m/s, rad/s]; zeros when ``None``.
        acc: Task accelerations of shape (N, 5) [m/s^2, rad/s^2]; zeros when ``None``.

    Returns:
        Every position, velocity and acceleration the dynamics layers need.
    """
    pose, _ = as_batch(pose, 5, "pose")
    N = pose.shape[0]
    vel = np.zeros_like(pose) if vel is None else as_batch(vel, 5, "vel")[0]
    acc = np.zeros_like(pose) if acc is None else as_batch(acc, 5, "acc")[0]
    if vel.shape[0] != N or acc.shape[0] != N:
        raise InputError(f"pose, vel and acc must have the same number of samples, got "
                         f"{N}, {vel.shape[0]}, {acc.shape[0]}")
    check_below_fixed_frame(pose)
    P, Pd, Pdd = pose[:, :3], vel[:, :3], acc[:, :3]
    alpha, beta = pose[:, 3], pose[:, 4]
    (th1, th1d, th1dd), (th2, th2d, th2dd), (d, dd, ddd) = _middle_angles(P, Pd, Pdd)
    gamma, gd, gdd, (a_delta, a_beta) = _gamma(alpha, beta, th1, vel, th1d, acc, th1dd)

    # Gradient of gamma with respect to the pose (delta = alpha - theta1).
    rho2 = P[:, 1] ** 2 + P[:, 2] ** 2
    grad = np.zeros((N, 5))
    grad[:, 1] = a_delta * P[:, 2] / rho2
    grad[:, 2] = -a_delta * P[:, 1] / rho2
    grad[:, 3] = a_delta
    grad[:, 4] = a_beta

    R = rotation(alpha, beta, gamma)
    Jd = euler_rate_matrix(alpha, beta)
    W = np.zeros((N, 3, 5))
    W[:, :, 3] = Jd[:, :, 0]
    W[:, :, 4] = Jd[:, :, 1]
    W += Jd[:, :, 2, None] * grad[:, None, :]
    rates = np.stack([vel[:, 3], vel[:, 4], gd], axis=1)
    omega = (Jd @ rates[:, :, None])[:, :, 0]
    ca, sa = np.cos(alpha), np.sin(alpha)
    cb, sb = np.cos(beta), np.sin(beta)
    ad, bd = vel[:, 3], vel[:, 4]
    c1d = np.stack([np.zeros(N), -sa * ad, ca * ad], axis=1)
    c2d = np.stack([cb * bd, -ca * cb * ad + sa * sb * bd, -sa * cb * ad - ca * sb * bd], axis=1)
    epsilon = ((Jd @ np.stack([acc[:, 3], acc[:, 4], gdd], axis=1)[:, :, None])[:, :, 0]
               + c1d * bd[:, None] + c2d * gd[:, None])

    rho = np.swapaxes(R @ robot.hinge_local.T, 1, 2)
    B = P[:, None, :] + rho
    w = omega[:, None, :]
    B_dot = Pd[:, None, :] + _cross(w, rho)
    B_ddot = Pdd[:, None, :] + _cross(epsilon[:, None, :], rho) + _cross(w, _cross(w, rho))

    L = robot.link_lengths  # (6,) [m]
    dx = B[:, :, 0] - robot.rail_xy[None, :, 0]
    dy = B[:, :, 1] - robot.rail_xy[None, :, 1]
    h2 = L * L - dx * dx - dy * dy
    with np.errstate(invalid="ignore"):
        h = np.sqrt(h2)
    A = np.empty_like(B)
    A[:, :, 0] = robot.rail_xy[None, :, 0]
    A[:, :, 1] = robot.rail_xy[None, :, 1]
    A[:, :, 2] = B[:, :, 2] + h
    # The slider coordinate reads the U-joint centre's height less the zero offset.
    sliders = A[:, :, 2] - robot.rail_z_offset
    e = A - B  # from hinge up to the slider, e_z = h > 0
    sliders_dot = _dot(e, B_dot) / h
    A_dot = sliders_dot[:, :, None] * _EZ
    rel = B_dot - A_dot
    sliders_ddot = (_dot(e, B_ddot) - _dot(rel, rel)) / h
    A_ddot = sliders_ddot[:, :, None] * _EZ
    n = -e / L[:, None]

    # J_H row i = (e_i^T E - (e_i x rho_i)^T W) / e_iz  (from n_i . (B_dot - A_dot) = 0).
    jac = np.zeros((N, 6, 5))
    jac[:, :, :3] = e
    jac -= _cross(e, rho) @ W
    jac /= h[:, :, None]

    # Lower U of the middle branch: R = Rx(th1) Ry(th2) Ry(th4) Rx(th5).
    s1, c1 = np.sin(th1), np.cos(th1)
    ey = np.stack([np.zeros(N), c1, s1], axis=1)  # Rx(th1) y
    ex = R[:, :, 0]  # the platform x axis, fixed after the th4 joint
    Rupper = rotation(th1, th2, np.zeros(N))
    M = np.swapaxes(Rupper, 1, 2) @ R  # Ry(th4) Rx(th5)
    th4 = np.arctan2(-M[:, 2, 0], M[:, 0, 0])
    th5 = np.arctan2(-M[:, 1, 2], M[:, 1, 1])
    xhat = np.broadcast_to(np.array([1.0, 0.0, 0.0]), (N, 3))
    wrel = omega - th1d[:, None] * xhat - th2d[:, None] * ey
    th4d = _dot(wrel, ey)
    th5d = _dot(wrel, ex)
    wc = th1d[:, None] * xhat + (th2d + th4d)[:, None] * ey
    bias = ((th2d + th4d) * th1d)[:, None] * _cross(xhat, ey) + th5d[:, None] * _cross(wc, ex)
    wrel2 = epsilon - th1dd[:, None] * xhat - bias
    th4dd = _dot(wrel2, ey) - th2dd
    th5dd = _dot(wrel2, ex)
    middle = MiddleBranch(
        q=np.stack([th1, th2, d, th4, th5], axis=1),
        v=np.stack([th1d, th2d, dd, th4d, th5d], axis=1),
        a=np.stack([th1dd, th2dd, ddd, th4dd, th5dd], axis=1),
    )
    return PlatformMotion(
        pose=pose, vel=vel, acc=acc, gamma=gamma, gamma_dot=gd, gamma_ddot=gdd,
        gamma_grad=grad, R=R, omega=omega, epsilon=epsilon, W=W, rho=rho, B=B, B_dot=B_dot,
        B_ddot=B_ddot, A=A, A_dot=A_dot, A_ddot=A_ddot, sliders=sliders,
        sliders_dot=sliders_dot, sliders_ddot=sliders_ddot, n=n, jacobian=jac, middle=middle,
    )


@dataclass(frozen=True)
class LegJoints:
    """Joint motion of the six legs' U-joints, each array of shape (N, 6, 2) [rad, rad/s, rad/s^2].

    Attributes:
        q: U-joint angles (first axis fixed to the slider, second axis).
        v: U-joint rates.
        a: U-joint accelerations.
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


def leg_joints(robot: Robot, motion: PlatformMotion) -> LegJoints:
    """U-joint angles, rates and accelerations of the six legs.

    The link direction is n = R0_i Rx(qa) Ry(qb) z, with R0_i the fixed U-joint frame on the
    slider (first axis e_a horizontal and normal to the link at home).
    """
    R0 = robot.u_joint_rotations  # (6, 3, 3)
    n = motion.n
    m = np.einsum("kji,nkj->nki", R0, n)  # R0^T n
    qb = np.arctan2(m[..., 0], np.sqrt(m[..., 1] ** 2 + m[..., 2] ** 2))
    qa = np.arctan2(-m[..., 1], m[..., 2])
    L = robot.link_lengths[:, None]
    ea = np.broadcast_to(R0[None, :, :, 0], n.shape)
    ca, sa = np.cos(qa), np.sin(qa)
    # e_b = R0 Rx(qa) y = ca * R0 y + sa * R0 z
    eb = ca[..., None] * R0[None, :, :, 1] + sa[..., None] * R0[None, :, :, 2]
    ean = _dot(ea, n)
    denom = 1.0 - ean * ean
    rel_v = motion.B_dot - motion.A_dot
    w_perp = _cross(n, rel_v) / L
    qad = _dot(w_perp, ea) / denom
    qbd = _dot(w_perp, eb)
    w = qad[..., None] * ea + qbd[..., None] * eb
    ndd = (motion.B_ddot - motion.A_ddot) / L
    r = ndd - _cross(w, _cross(w, n))
    c = (qad * qbd)[..., None] * _cross(ea, eb)
    c_perp = c - _dot(c, n)[..., None] * n
    s = _cross(n, r) - c_perp
    qadd = _dot(s, ea) / denom
    qbdd = _dot(s, eb)
    return LegJoints(q=np.stack([qa, qb], axis=-1), v=np.stack([qad, qbd], axis=-1),
                     a=np.stack([qadd, qbdd], axis=-1))


@dataclass(frozen=True)
class WorkspaceReport:
    """Margins of a batch of poses against the workspace limits.

    Attributes:
        reach_margin: L_i minus the horizontal U-joint-to-hinge distance, shape (N, 6) [m].
        stroke_low: Slider position minus the rail's lower end, shape (N, 6) [m].
        stroke_high: The rail's upper end minus the slider position, shape (N, 6) [m].
        condition: Length-consistent cond(J_H) (angular columns / r), shape (N,) [-].
        valid: True where every margin is positive and cond is below its bound, shape (N,).
    """

    reach_margin: np.ndarray
    stroke_low: np.ndarray
    stroke_high: np.ndarray
    condition: np.ndarray
    valid: np.ndarray


def workspace_report(robot: Robot, pose: np.ndarray,
                     motion: PlatformMotion | None = None) -> WorkspaceReport:
    """Workspace margins and conditioning of a batch of poses of shape (N, 5).

    Args:
        robot: The robot description.
        pose: Poses of shape (N, 5) [m, rad].
        motion: Kinematics already computed for these poses (saves a second pass).
    """
    pose, _ = as_batch(pose, 5, "pose")
    g = robot.params.geometry
    if motion is None:
        with np.errstate(invalid="ignore"):
            motion = platform_motion(robot, pose)
    mot = motion
    dx = mot.B[:, :, 0] - robot.rail_xy[None, :, 0]
    dy = mot.B[:, :, 1] - robot.rail_xy[None, :, 1]
    reach = robot.link_lengths - np.sqrt(dx * dx + dy * dy)
    low = mot.sliders - g.slider_min
    high = g.slider_max - mot.sliders
    cond = np.full(pose.shape[0], np.inf)
    ok = np.all(reach > g.min_reach_margin, axis=1)
    if ok.any():
        scaled = mot.jacobian[ok] * robot.jacobian_scale[None, None, :]
        ev = np.linalg.eigvalsh(np.swapaxes(scaled, 1, 2) @ scaled)  # ascending
        with np.errstate(divide="ignore", invalid="ignore"):
            cond[ok] = np.sqrt(ev[:, -1] / ev[:, 0])
        cond[ok] = np.where(ev[:, 0] > 0, cond[ok], np.inf)
    low = np.where(np.isnan(low), -np.inf, low)
    high = np.where(np.isnan(high), -np.inf, high)
    valid = ok & np.all(low > 0, axis=1) & np.all(high > 0, axis=1) & (cond < g.max_condition)
    return WorkspaceReport(reach_margin=reach, stroke_low=low, stroke_high=high,
                           condition=cond, valid=valid)


def _valid_fast(robot: Robot, motion: PlatformMotion) -> bool:
    """Cheap sufficient test that every pose is valid.

    cond(J) <= sqrt(trace(J^T J) trace((J^T J)^-1)) (Frobenius norms of J and its
    pseudo-inverse), so when that upper bound is below the limit no eigenvalues are needed.
    """
    g = robot.params.geometry
    B, rail = motion.B, robot.rail_xy
    dx, dy = B[:, :, 0] - rail[None, :, 0], B[:, :, 1] - rail[None, :, 1]
    reach = robot.link_lengths - np.sqrt(dx * dx + dy * dy)
    s = motion.sliders
    if not (np.all(reach > g.min_reach_margin) and np.all(s > g.slider_min)
            and np.all(s < g.slider_max)):
        return False
    Js = motion.jacobian * robot.jacobian_scale
    JtJ = np.swapaxes(Js, 1, 2) @ Js
    tr_inv = inverse_trace(JtJ)  # NaN where JtJ is not positive definite: fails the test
    bound = np.sqrt(np.trace(JtJ, axis1=1, axis2=2) * tr_inv)
    return bool(np.all(bound < g.max_condition))


def check_workspace(robot: Robot, pose: np.ndarray,
                    motion: PlatformMotion | None = None) -> WorkspaceReport | None:
    """Raise :class:`WorkspaceError` for the first invalid pose of a batch.

    The error names the sample, the legs that violate a bound, the pose and the margin.
    ``motion`` may pass kinematics already computed for ``pose``; then, when a cheap
    sufficient test shows every pose valid, nothing more is computed and ``None`` is returned.
    Otherwise the full :class:`WorkspaceReport` is returned.
    """
    if motion is not None and _valid_fast(robot, motion):
        return None
    rep = workspace_report(robot, pose, motion)
    if rep.valid.all():
        return rep
    pose_arr, _ = as_batch(pose, 5, "pose")
    g = robot.params.geometry
    k = int(np.argmin(rep.valid))
    p = pose_arr[k]
    where = f"sample {k}, pose (x, y, z, alpha, beta) = {np.array2string(p, precision=4)}"
    reach_bad = tuple(int(i) + 1 for i in np.flatnonzero(rep.reach_margin[k] <= g.min_reach_margin))
    if reach_bad:
        m = float(np.min(rep.reach_margin[k]))
        raise WorkspaceError(
            f"{where}: leg(s) {list(reach_bad)} cannot reach their hinge (reach margin "
            f"{m * 1e3:.2f} mm, need > {g.min_reach_margin * 1e3:.2f} mm)",
            sample=k, legs=reach_bad, pose=p, margin=m)
    low_bad = tuple(int(i) + 1 for i in np.flatnonzero(rep.stroke_low[k] <= 0))
    high_bad = tuple(int(i) + 1 for i in np.flatnonzero(rep.stroke_high[k] <= 0))
    if low_bad or high_bad:
        m = float(min(np.min(rep.stroke_low[k]), np.min(rep.stroke_high[k])))
        raise WorkspaceError(
            f"{where}: slider(s) {list(low_bad + high_bad)} beyond the rail stroke "
            f"[{g.slider_min}, {g.slider_max}] m (by {-m * 1e3:.2f} mm)",
            sample=k, legs=low_bad + high_bad, pose=p, margin=m)
    c = float(rep.condition[k])
    raise WorkspaceError(
        f"{where}: too close to a singularity, cond(J_H) = {c:.3g} >= {g.max_condition:g}",
        sample=k, pose=p, margin=g.max_condition - c)


_FK_TOL = Option("tol", float, unit="m", minimum=0.0, strict=True)
_FK_MAX_ITER = Option("max_iter", int, minimum=1, maximum=10_000)


def forward_kinematics(robot: Robot, sliders: np.ndarray, guess: np.ndarray | None = None,
                       tol: float = 1e-12, max_iter: int = 30) -> np.ndarray:
    """Platform poses from slider positions, by Gauss-Newton on the analytic Jacobian.

    The six slider positions over-determine the five task coordinates; for consistent inputs the
    residual converges to round-off. Iterates the whole batch at once.

    Args:
        robot: The robot description.
        sliders: Slider positions of shape (N, 6) or (6,) [m].
        guess: Initial poses of shape (N, 5) [m, rad]; the home pose when ``None``.
        tol: Convergence tolerance on the slider residual [m], > 0.
        max_iter: Iteration limit, >= 1.

    Returns:
        Poses of shape (N, 5) (or (5,) for a single input) [m, rad].

    Raises:
        SettingError: A tolerance <= 0 or an iteration limit < 1.
        ConvergenceError: Some sample did not converge (the message names it and its residual).
        WorkspaceError: The solution lies outside the workspace.
    """
    tol = _FK_TOL.check(tol)
    max_iter = _FK_MAX_ITER.check(max_iter)
    s, single = as_batch(sliders, 6, "sliders")
    x = _gauss_newton(robot, s, slice(None), guess, tol, max_iter)
    return x[0] if single else x


def forward_kinematics_legs(robot: Robot, sliders: np.ndarray, legs: tuple[int, ...],
                            guess: np.ndarray | None = None, tol: float = 1e-12,
                            max_iter: int = 30) -> np.ndarray:
    """Platform poses from five of the six slider positions (Newton on their J_H rows).

    Five sliders fix the five task coordinates of this robot; the sixth follows from the
    geometry. This is how a robot whose geometry differs from the model's assembles when five
    of its sliders are placed (the sixth, force-controlled, goes where the closures put it).

    Args:
        robot: The robot description.
        sliders: Positions of the sliders ``legs``, shape (N, 5) or (5,) [m].
        legs: The five legs given, 1-based (e.g. ``(1, 2, 3, 4, 5)``).
        guess: Initial poses of shape (N, 5) [m, rad]; the home pose when ``None``.
        tol: Convergence tolerance on the slider residual [m], > 0.
        max_iter: Iteration limit, >= 1.

    Returns:
        Poses of shape (N, 5) (or (5,) for a single input) [m, rad].

    Raises:
        InputError: ``legs`` is not five distinct legs of 1..6.
        SettingError: A tolerance <= 0 or an iteration limit < 1.
        ConvergenceError: Some sample did not converge (the message names it and its residual).
        WorkspaceError: The solution lies outside the workspace.
    """
    tol = _FK_TOL.check(tol)
    max_iter = _FK_MAX_ITER.check(max_iter)
    rows = tuple(legs)
    if len(rows) != 5 or len(set(rows)) != 5 or not all(
            isinstance(i, (int, np.integer)) and 1 <= i <= 6 for i in rows):
        raise InputError(f"legs: expected five distinct legs of 1..6, got {legs!r}")
    s, single = as_batch(sliders, 5, "sliders")
    x = _gauss_newton(robot, s, np.asarray(rows) - 1, guess, tol, max_iter)
    return x[0] if single else x


def _gauss_newton(robot: Robot, s: np.ndarray, rows: slice | np.ndarray,
                  guess: np.ndarray | None, tol: float, max_iter: int) -> np.ndarray:
    """Poses (N, 5) whose slider rows ``rows`` equal ``s`` (N, k), then the workspace test."""
    N = s.shape[0]
    home = np.asarray(robot.params.geometry.home_pose, dtype=float)
    x = np.tile(home, (N, 1)) if guess is None else as_batch(guess, 5, "guess")[0].copy()
    if x.shape[0] != N:
        raise InputError(f"guess: expected {N} samples, got {x.shape[0]}")
    res_norm = np.full(N, np.inf)
    for _ in range(max_iter):
        with np.errstate(invalid="ignore"):
            mot = platform_motion(robot, x)
        r = s - mot.sliders[:, rows]
        res_norm = np.max(np.abs(r), axis=1)
        if np.all(res_norm < tol):
            break
        active = ~(res_norm < tol)
        J = mot.jacobian[active][:, rows]
        ra = np.nan_to_num(r[active], nan=0.0)
        JT = np.swapaxes(J, 1, 2)
        step = np.linalg.solve(JT @ J, np.einsum("nij,nj->ni", JT, ra)[..., None])[..., 0]
        x[active] += step
        bad = ~np.isfinite(x).all(axis=1)
        if bad.any():
            break
    if not np.all(res_norm < tol):
        k = int(np.argmax(~(res_norm < tol)))
        raise ConvergenceError(f"forward kinematics did not converge for sample {k}: slider "
                               f"residual {res_norm[k]:.3g} m after {max_iter} iterations "
                               f"(inconsistent slider values or outside the workspace)")
    check_workspace(robot, x)
    return x


def pose_from_middle_joints(q_middle: np.ndarray) -> np.ndarray:
    """Platform pose from the middle UPU branch's joint values (its forward kinematics).

    Args:
        q_middle: (theta1, theta2 [rad], d [m], theta4, theta5 [rad]), shape (N, 5) or (5,).

    Returns:
        Poses (x, y, z [m], alpha, beta [rad]) of shape (N, 5) (or (5,)), with
        R = Rx(th1) Ry(th2 + th4) Rx(th5) = Rx(alpha) Ry(beta) Rz(gamma).
    """
    qm, single = as_batch(q_middle, 5, "q_middle")
    th1, th2, d, th4, th5 = qm.T
    zero = np.zeros_like(th1)
    s = np.stack([-np.sin(th2), np.sin(th1) * np.cos(th2), -np.cos(th1) * np.cos(th2)], axis=1)
    R = rotation(th1, th2 + th4, zero) @ rotation(th5, zero, zero)
    alpha = np.arctan2(-R[:, 1, 2], R[:, 2, 2])
    beta = np.arcsin(np.clip(R[:, 0, 2], -1.0, 1.0))
    pose = np.concatenate([d[:, None] * s, alpha[:, None], beta[:, None]], axis=1)
    return pose[0] if single else pose


def middle_pose(q_middle: np.ndarray) -> np.ndarray:
    """Platform pose from one set of middle-branch joint values: the scalar fast path.

    The same map as :func:`pose_from_middle_joints` for a single sample (the closed-loop
    simulation's platform measurement, evaluated every control period).

    Args:
        q_middle: (theta1, theta2 [rad], d [m], theta4, theta5 [rad]), shape (5,).

    Returns:
        The pose (x, y, z [m], alpha, beta [rad]), shape (5,).
    """
    th1, th2, d, th4, th5 = q_middle
    s1, c1, s2, c2 = math.sin(th1), math.cos(th1), math.sin(th2), math.cos(th2)
    b = th2 + th4
    sb, cb, s5, c5 = math.sin(b), math.cos(b), math.sin(th5), math.cos(th5)
    # Rx(th1) Ry(b) = [[cb, 0, sb], [s1 sb, c1, -s1 cb], [-c1 sb, s1, c1 cb]]; column 2 of
    # R = Rx(th1) Ry(b) Rx(th5) is that times (0, -s5, c5); alpha = atan2(-R12, R22),
    # beta = asin(R02).
    r02 = sb * c5
    r12 = -c1 * s5 - s1 * cb * c5
    r22 = c1 * cb * c5 - s1 * s5
    return np.array([-d * s2, d * s1 * c2, -d * c1 * c2, math.atan2(-r12, r22),
                     math.asin(max(-1.0, min(1.0, r02)))])
