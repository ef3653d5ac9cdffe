r"""Kane's-method inverse dynamics of the 6PUS-UPU robot (paper Sect. 2, Eqs. (1)-(33)).

Generalised speeds: the five task rates :math:`\dot q = (\dot x, \dot y, \dot z, \dot\alpha,
\dot\beta)`. The paper takes six (the spin :math:`\dot\gamma` too) and keeps the middle branch's
constraint :math:`M_c` as a seventh unknown (Eq. (32)); here the UPU branch's kinematics
(:math:`\gamma = \gamma(x, y, z, \alpha, \beta)`, see :mod:`pusupu.description.kinematics`) is
built into the
partial velocities, so :math:`M_c` does no virtual work and drops out. Both give the same
actuator solution set; five independent speeds avoid an unknown that the paper then has to
eliminate and keep G (5 x 6) exactly the map whose null space is the internal force.

For every body the partial velocity :math:`v^*` and partial angular velocity :math:`w^*` are
arrays of shape (N, 3, 5) (Eqs. (15)-(20)); the generalised active and inertia forces
(Eqs. (29), (30)) are summed, and Kane's equation (31) reads :math:`G u = F'` with
:math:`G = J_H^T` (Eq. (33)).

Bodies beyond the paper's (every one is in the URDF too, tested against Pinocchio):

* the rods (six links, two middle-branch links) have an inertia about their own axis. The
  paper's link angular velocity :math:`n \times (v_B - v_A)/L` (Eq. (8), Eq. (12)) omits the
  spin a U-joint imposes: with the first U axis :math:`e_a` fixed to the slider,
  :math:`\omega = \dot q_a e_a + \dot q_b e_b` has the spin :math:`\sigma = \omega\cdot n =
  \dot q_a (e_a\cdot n)`, and the middle rods spin at :math:`\dot\theta_1 s_x`. Here the
  angular velocity is the whole :math:`n \times \dot n + \sigma n`, so a rod's axial inertia
  is exact (with none, the paper's form is exact: the spin does no work);
* the eight U-joint crosses have a mass at their joint centre and an inertia the same about
  every axis: a leg's cross moves with its slider and turns at :math:`\dot q_a e_a`; the
  middle branch's upper cross turns at :math:`\dot\theta_1 x` about O_A, its lower one moves
  with O_B and turns at :math:`\dot\theta_1 x + (\omega\cdot e_y) e_y`;
* the sliders only translate.

Errata handled: :math:`J_d(2, 3) = -\sin\alpha\cos\beta`; Eq. (25) reuses the name
:math:`a_{Bi}` for the link centroid acceleration, which is :math:`(a_{Ai} + a_{Bi})/2` here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .. import compiled
from ..description.kinematics import check_below_fixed_frame, check_workspace, cross, dot
from ..description.robot import Robot
from ..errors import InputError, WorkspaceError
from ..validation import as_batch
from .base import InverseDynamicsModel, InverseDynamicsResult, PlatformWrench, min_norm_solution

if TYPE_CHECKING:  # pragma: no cover
    from .._core import Kane


def _wT(W: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Generalised force W^T t of a torque t (N, 3) through partial angular velocities W."""
    return (W * t[:, :, None]).sum(axis=1)


#: Kane engines: the compiled one (pusupu._core, the default) and the numpy reference.
ENGINES = ("core", "numpy")


class KaneModel(InverseDynamicsModel):
    """Kane's-method closed-loop inverse dynamics, vectorised over samples.

    Args:
        robot: The robot description (geometry and inertias).
        engine: ``"core"`` (the compiled transcription in ``pusupu._core``, one C++ loop over
            the samples) or ``"numpy"`` (this module's vectorised reference). Both give the
            same result to round-off (``tests/test_kane_core.py``).

    Raises:
        InputError: An unknown engine.
        CoreUnavailableError: ``engine="core"`` and the extension cannot be loaded (there is
            no silent fallback to numpy).
    """

    name = "kane"

    def __init__(self, robot: Robot, engine: str = "core"):
        if engine not in ENGINES:
            raise InputError(f"engine: expected one of {ENGINES}, got {engine!r}")
        self.robot = robot
        self.engine = engine
        p = robot.params
        self._g = np.array([0.0, 0.0, -p.inertia.gravity])
        self._m_d = p.inertia.platform_mass
        self._I_d = robot.platform_inertia.inertia
        self._m_h = p.inertia.slider_mass
        self._m_l = p.inertia.link_mass
        # Per leg (an assembled robot's links differ in length): (6,) [kg m^2] and [m].
        self._i_l = np.array([robot.leg_link_inertia(k).inertia[0, 0] for k in range(6)])
        self._ia_l = robot.link_inertia.inertia[2, 2]
        self._L = np.asarray(robot.link_lengths, dtype=float)
        self._z0 = np.asarray(robot.rail_z_offset, dtype=float)
        self._m_zu = p.inertia.middle_upper_mass
        self._m_zl = p.inertia.middle_lower_mass
        self._i_zu = robot.middle_upper_inertia.inertia[0, 0]
        self._i_zl = robot.middle_lower_inertia.inertia[0, 0]
        self._ia_z = (robot.middle_upper_inertia.inertia[2, 2]
                      + robot.middle_lower_inertia.inertia[2, 2])
        self._l_u = p.geometry.middle_upper_length
        self._l_d = p.geometry.middle_lower_length
        self._m_c = robot.cross_inertia.mass
        self._i_c = robot.cross_inertia.inertia[0, 0]
        self._ea = robot.u_joint_rotations[:, :, 0]  # (6, 3) first U axes, fixed to the sliders
        self._core: Kane | None = None if engine == "numpy" else self._compiled()

    def _compiled(self) -> Kane:
        """The compiled Kane model with this model's constants."""
        g = self.robot.params.geometry
        return compiled.load().Kane(
            gravity=-self._g[2], platform_mass=self._m_d,
            platform_inertia=np.ascontiguousarray(self._I_d, dtype=float),
            slider_mass=self._m_h, link_mass=self._m_l,
            link_inertias=np.ascontiguousarray(self._i_l, dtype=float),
            link_axial_inertia=self._ia_l,
            link_lengths=np.ascontiguousarray(self._L, dtype=float),
            rail_z_offset=np.ascontiguousarray(self._z0, dtype=float),
            middle_upper_mass=self._m_zu,
            middle_lower_mass=self._m_zl, middle_upper_inertia=self._i_zu,
            middle_lower_inertia=self._i_zl, middle_axial_inertia=self._ia_z,
            middle_upper_length=self._l_u, middle_lower_length=self._l_d,
            cross_mass=self._m_c, cross_inertia=self._i_c,
            u_axes=np.ascontiguousarray(self._ea, dtype=float),
            rail_xy=np.ascontiguousarray(self.robot.rail_xy, dtype=float),
            hinge_local=np.ascontiguousarray(self.robot.hinge_local, dtype=float),
            min_reach_margin=g.min_reach_margin, slider_min=g.slider_min,
            slider_max=g.slider_max,
            jacobian_scale=np.ascontiguousarray(self.robot.jacobian_scale, dtype=float),
            max_condition=g.max_condition)

    def generalized_forces(self, pose: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                           wrench: PlatformWrench | None = None, check: bool = True):
        r"""Kane's equation pieces: G = J_H^T (N, 5, 6) and F' (N, 5) with G u = F'.

        F' is minus the sum of the generalised active forces (gravity, external wrench) and the
        generalised inertia forces of every body except the actuator forces.

        Args:
            pose: Poses (N, 5) [m, rad].
            vel: Task rates (N, 5) [m/s, rad/s].
            acc: Task accelerations (N, 5) [m/s^2, rad/s^2].
            wrench: Optional external wrench on the platform.
            check: Check the workspace first.

        Returns:
            (G, rhs, motion): the matrices, the right-hand sides and the kinematics used.
        """
        mot = self.robot.motion(pose, vel, acc, check=check)
        N = mot.pose.shape[0]
        g = self._g
        W = mot.W
        # Every partial velocity below is affine in the platform's (v*, w*) = ([I 0], W) or in a
        # slider's z J_H; so each body's force is carried to the platform origin (force f_P and
        # moment t_P, then Q = [f_P, 0] + W^T t_P) or to the sliders (z-forces f_A, then
        # Q += J_H^T f_A). This is Eqs. (29)-(30) summed without forming (N, 6, 3, 5) arrays.

        # Platform (Eqs. (15), (21), (22)): v* = [I 0], w* = W.
        f_P = self._m_d * (g - mot.acc[:, :3])
        Iw = mot.R @ self._I_d @ np.swapaxes(mot.R, 1, 2)
        Iw_omega = (Iw * mot.omega[:, None, :]).sum(axis=2)
        t_P = -((Iw * mot.epsilon[:, None, :]).sum(axis=2) + cross(mot.omega, Iw_omega))
        if wrench is not None:
            F, M = wrench.batch(N)
            f_P = f_P + F
            t_P = t_P + M

        # Sliders (Eqs. (16), (23)) and the crosses they carry: v*_H = z J_H; only their
        # z-force does work.
        f_A = (self._m_h + self._m_c) * (g[2] - mot.sliders_ddot)  # (N, 6)

        # Links, rods from A_i to B_i (Eqs. (17), (18), (24), (25)): centroid velocity
        # (v_A + v_B)/2 and angular velocity n x n' + sigma n, n' = (v_B - v_A)/L; a torque t
        # does the work of the force (t x n)/L at B (its opposite at A) through n x n', and a
        # generalised force Q_a on the first U angle that of Q_a (e_a x n)/(L (1 - c^2)) at B,
        # since q_a' = n'.(e_a x n)/(1 - c^2) with c = e_a.n (kinematics.leg_joints).
        L = self._L[:, None]  # (6, 1) [m]
        n = mot.n
        nd = (mot.B_dot - mot.A_dot) / L
        ndd = (mot.B_ddot - mot.A_ddot) / L
        ea = self._ea
        ua = cross(ea, n)
        c, cd = dot(n, ea), dot(nd, ea)
        den = 1.0 - c * c
        qad = dot(nd, ua) / den
        qadd = (dot(ndd, ua) + 2.0 * c * cd * qad) / den
        sig = c * qad                   # spin about the link axis [rad/s]
        sigd = cd * qad + c * qadd
        f_link = self._m_l * (g - 0.5 * (mot.A_ddot + mot.B_ddot))
        # Inertia torque t = -i n x n'' - ia (sigma' n + sigma n'); with |n| = 1,
        # (n x n'') x n = n'' + |n'|^2 n. Its part -ia sigma' n works through sigma = c q_a', and
        # the cross turns at q_a' e_a: both are generalised forces on q_a.
        q_a = -self._ia_l * sigd * c - self._i_c * qadd
        f_tn = (self._ia_l * sig[..., None] * cross(n, nd) + (q_a / den)[..., None] * ua
                - self._i_l[:, None] * (ndd + dot(nd, nd)[..., None] * n)) / L
        f_B = 0.5 * f_link + f_tn
        f_A = f_A + 0.5 * f_link[:, :, 2] - f_tn[:, :, 2]
        f_P = f_P + f_B.sum(axis=1)
        t_P = t_P + cross(mot.rho, f_B).sum(axis=1)

        # Middle UPU branch: two rods along s = P/d (Eqs. (12)-(14), (19), (20), (27));
        # ds/dP = (I - s s^T)/d, symmetric, so a force f at the rod's centroid l s does the work
        # of l (f - s (s.f))/d at P, and a torque t that of ((t x s) - s ((t x s).s))/d = (t x s)/d
        # through s x s'. Both rods turn as the upper U, theta1' x + theta2' e_y, whose spin
        # about s is sigma = theta1' s_x (e_y is normal to s).
        P, Pd, Pdd = mot.pose[:, :3], mot.vel[:, :3], mot.acc[:, :3]
        mq, mv, ma = mot.middle.q, mot.middle.v, mot.middle.a
        d = mq[:, 2, None]
        dd = mv[:, 2, None]
        ddd = ma[:, 2, None]
        s = P / d
        sd = (Pd - s * dd) / d
        sdd = (Pdd - 2.0 * sd * dd - s * ddd) / d
        f_u = self._m_zu * (g - 0.5 * self._l_u * sdd)
        f_l = self._m_zl * (g - (Pdd - 0.5 * self._l_d * sdd))
        f_s = 0.5 * (self._l_u * f_u - self._l_d * f_l)  # carried through s
        th1d, th1dd = mv[:, 0], ma[:, 0]
        sig_m = th1d * s[:, 0]
        sigd_m = th1dd * s[:, 0] + th1d * sd[:, 0]
        t_s = -(self._i_zu + self._i_zl) * cross(s, sdd) - self._ia_z * sig_m[:, None] * sd
        f_mid = f_l + (f_s - s * (s * f_s).sum(axis=1, keepdims=True)) / d + cross(t_s, s) / d
        # Lower cross at O_B: it turns at theta1' x + (omega.e_y) e_y, e_y = Rx(theta1) y, with
        # omega.e_y = theta2' + theta4'; its torque on e_y works through the platform's W.
        f_P = f_P + f_mid + self._m_c * (g - Pdd)
        th1 = mq[:, 0]
        ey = np.stack([np.zeros_like(th1), np.cos(th1), np.sin(th1)], axis=1)
        t_P = t_P - (self._i_c * (ma[:, 1] + ma[:, 3]))[:, None] * ey
        # Generalised force on theta1 (rods' spin, both crosses' turn about x), carried through
        # theta1' = (-z y' + y z') / (y^2 + z^2).
        q_th1 = -self._ia_z * sigd_m * s[:, 0] - 2.0 * self._i_c * th1dd

        J = mot.jacobian  # (N, 6, 5)
        Q = _wT(W, t_P) + np.einsum("nk,nkj->nj", f_A, J)
        Q[:, :3] += f_P
        rho2 = P[:, 1] * P[:, 1] + P[:, 2] * P[:, 2]
        Q[:, 1] -= q_th1 * P[:, 2] / rho2
        Q[:, 2] += q_th1 * P[:, 1] / rho2
        G = np.swapaxes(J, 1, 2)
        return G, -Q, mot

    def inverse_dynamics(self, pose: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                         wrench: PlatformWrench | None = None) -> InverseDynamicsResult:
        """Minimum-norm slider forces and internal-force direction (see the base class).

        Large batches are processed in chunks of :attr:`chunk` samples so that the
        intermediate arrays stay in cache (the result does not depend on the chunking).
        """
        pose_b, _ = as_batch(pose, 5, "pose")
        vel_b, _ = as_batch(vel, 5, "vel")
        acc_b, _ = as_batch(acc, 5, "acc")
        N = pose_b.shape[0]
        if vel_b.shape[0] != N or acc_b.shape[0] != N:
            raise InputError(f"pose, vel and acc must have the same number of samples, got "
                             f"{N}, {vel_b.shape[0]}, {acc_b.shape[0]}")
        if self._core is not None:
            return self._solve_core(pose_b, vel_b, acc_b, wrench)
        if N <= self.chunk:
            parts = [self._solve(pose_b, vel_b, acc_b, wrench)]
        else:
            if wrench is not None:
                F, M = wrench.batch(N)
            parts = []
            for lo in range(0, N, self.chunk):
                sl = slice(lo, min(N, lo + self.chunk))
                w = None if wrench is None else PlatformWrench(force=F[sl], moment=M[sl])
                try:
                    parts.append(self._solve(pose_b[sl], vel_b[sl], acc_b[sl], w))
                except WorkspaceError as exc:
                    if exc.sample is not None:
                        raise WorkspaceError(str(exc).replace(f"sample {exc.sample}",
                                                              f"sample {exc.sample + lo}", 1),
                                             sample=exc.sample + lo, legs=exc.legs,
                                             pose=exc.pose, margin=exc.margin) from None
                    raise
        G, rhs, u, n = (np.concatenate([p[i] for p in parts]) for i in range(4))
        return InverseDynamicsResult(forces=u, internal_direction=n, G=G, rhs=rhs,
                                     closure_forces=None, model=self.name)

    #: Samples per chunk of a large batch.
    chunk = 2048

    def slider_motion(self, pose: np.ndarray, vel: np.ndarray,
                      acc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Slider positions, rates and accelerations of a batch of states, unchecked.

        The kinematics the model itself uses (``platform_motion``'s ``sliders``,
        ``sliders_dot``, ``sliders_ddot``), without the workspace test.

        Args:
            pose: Poses (N, 5) [m, rad].
            vel: Task rates (N, 5) [m/s, rad/s].
            acc: Task accelerations (N, 5) [m/s^2, rad/s^2].

        Returns:
            (sliders [m], rates [m/s], accelerations [m/s^2]), each (N, 6).
        """
        pose_b, vel_b, acc_b = (as_batch(x, 5, name)[0] for x, name in
                                ((pose, "pose"), (vel, "vel"), (acc, "acc")))
        if self._core is None:
            mot = self.robot.motion(pose_b, vel_b, acc_b, check=False)
            return mot.sliders, mot.sliders_dot, mot.sliders_ddot
        check_below_fixed_frame(pose_b)
        return self._core.slider_motion(*(np.ascontiguousarray(x) for x in (pose_b, vel_b,
                                                                             acc_b)))

    def _solve_core(self, pose, vel, acc, wrench) -> InverseDynamicsResult:
        """The compiled path: one C++ loop; the exact workspace check when the fast one fails."""
        check_below_fixed_frame(pose)
        F = M = None
        if wrench is not None:
            F, M = (np.ascontiguousarray(x, dtype=float) for x in wrench.batch(pose.shape[0]))
        assert self._core is not None
        G, rhs, u, n, fast_valid = self._core.inverse_dynamics(
            np.ascontiguousarray(pose), np.ascontiguousarray(vel), np.ascontiguousarray(acc),
            F, M)
        if not fast_valid:  # the same named error the numpy path raises, or a pass
            check_workspace(self.robot, pose)
        return InverseDynamicsResult(forces=u, internal_direction=n, G=G, rhs=rhs,
                                     closure_forces=None, model=self.name)

    def _solve(self, pose, vel, acc, wrench):
        G, rhs, _ = self.generalized_forces(pose, vel, acc, wrench)
        u, n = min_norm_solution(G, rhs)
        return G, rhs, u, n
