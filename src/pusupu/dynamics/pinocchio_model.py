r"""Closed-loop dynamics of the 6PUS-UPU robot on Pinocchio: the reference model and the plant.

The URDF is a kinematic tree (23 joints: middle UPU branch + six slider/U-joint legs); the six
spherical joints are CONTACT_3D loop closures (:mod:`pusupu.description.urdf`).

Inverse dynamics (Pinocchio has none for closed loops). With :math:`\tau` the tree's RNEA torque
(external wrench included), :math:`J_c` (18, 23) the stacked closure Jacobian (tip minus hinge
point velocity, frame A), S (6, 23) the slider selection and :math:`\lambda` the closure forces,

.. math:: \tau = S^T u + J_c^T \lambda .

Projecting on a basis N (23, 5) of :math:`\ker J_c` removes :math:`\lambda`:
:math:`N^T S^T u = N^T \tau`. We take N = tree velocity per unit task rate
(:math:`N[:, k]` = tree v for vel = :math:`e_k`), so :math:`S N = J_H` and
:math:`G = N^T S^T = J_H^T`, and ``rhs`` is in task-rate coordinates: both are the same objects
as the Kane model's Eq. (33). Then :math:`\lambda` follows exactly, leg by leg.

Sign of the closure forces everywhere in this module: ``closure_forces[..., i, :]`` is the force
the platform applies to link i's tip, in frame A [N] (the link applies the opposite force to the
platform hinge). It is the :math:`\lambda` above, since :math:`J_c^T \lambda` = generalised force
of :math:`+\lambda` on the tip and :math:`-\lambda` on the hinge. Pinocchio's
``constraintDynamics`` returns the same force in the tip frame (``lambda_c``, rotated here).
"""

from __future__ import annotations

import functools
import json
import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..description.robot import LEG_COUNT, SLIDER_JOINTS, TREE_JOINTS, BodyInertia, Robot
from ..description.urdf import (
    CLOSURES_NAME,
    URDF_NAME,
    closures_text,
    repo_urdf_dir,
    urdf_text,
    write_description,
)
from ..errors import DivergenceError, InputError, ParameterError
from ..validation import as_batch, check_finite
from .base import InverseDynamicsModel, InverseDynamicsResult, PlatformWrench, min_norm_solution
from .friction import SliderFriction

#: Name of the joint that carries the platform (its frame origin is O_B, its rotation R).
PLATFORM_JOINT = "m_u5"


@functools.lru_cache(maxsize=8)
def _parse_urdf(text: str) -> pin.Model:
    """The tree of a URDF document, parsed once per distinct text."""
    return pin.buildModelFromXML(text)


@dataclass(frozen=True)
class ConstraintSettings:
    r"""Settings of ``pin.constraintDynamics`` (closure stabilisation and proximal solver).

    Baumgarte stabilisation asks the closure error e to obey
    :math:`\ddot e + K_d \dot e + K_p e = 0`. The defaults make that critically damped at
    :math:`\omega_b` = 100 rad/s (:math:`K_p = \omega_b^2`, :math:`K_d = 2 \omega_b`):
    semi-implicit Euler on these error dynamics is stable for :math:`\omega_b \Delta t`
    below about 0.85 (dt up to ~8 ms; 0.1 at the usual 1 ms), and the O(dt^2) drift of each
    step is pulled back within ~50 ms (1 s passive run at 1 ms: closure error ~2e-7 m, against
    ~3e-6 m without stabilisation). Its forces vanish on an exactly closed state, so it does not
    bias the dynamics there. The proximal solver converges in a few iterations: the 18 closure
    rows are independent, so a tiny mu only guards against rank loss near singularities.

    Attributes:
        baumgarte_kp: Position gain K_p [1/s^2].
        baumgarte_kd: Velocity gain K_d [1/s].
        accuracy: Absolute accuracy of the proximal iterations (on the dual update) [-].
        mu: Proximal regularisation, > 0 (mu = 0 gives NaN on redundant rows) [-].
        max_iter: Iteration limit of the proximal solver.
    """

    baumgarte_kp: float = 1.0e4
    baumgarte_kd: float = 200.0
    accuracy: float = 1e-12
    mu: float = 1e-8
    max_iter: int = 50

    def __post_init__(self) -> None:
        if not (self.baumgarte_kp >= 0.0 and self.baumgarte_kd >= 0.0):
            raise ParameterError("Baumgarte gains must be >= 0", field="baumgarte_kp/kd")
        if not self.mu > 0.0:
            raise ParameterError("the proximal mu must be > 0 (mu = 0 gives NaN accelerations)",
                                 field="mu")
        if not (self.accuracy > 0.0 and self.max_iter >= 1):
            raise ParameterError("accuracy must be > 0 and max_iter >= 1",
                                 field="accuracy/max_iter")


@dataclass(frozen=True)
class ClosureResiduals:
    """Loop-closure errors (link tip minus platform hinge, frame A) of a batch of tree states.

    Attributes:
        position: Position errors of shape (N, 6, 3) [m].
        velocity: Velocity errors of shape (N, 6, 3) [m/s].
        acceleration: Classical acceleration errors of shape (N, 6, 3) [m/s^2].
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    def max_norms(self) -> tuple[float, float, float]:
        """Largest error norm over samples and closures: ([m], [m/s], [m/s^2])."""
        return tuple(float(np.max(np.linalg.norm(x, axis=-1)))  # type: ignore[return-value]
                     for x in (self.position, self.velocity, self.acceleration))


@dataclass(frozen=True)
class ForwardDynamicsResult:
    """Closed-loop forward dynamics of one tree state.

    Attributes:
        acc: Tree acceleration of shape (nv,) [rad/s^2, m/s^2], Pinocchio order.
        closure_forces: Force the platform applies to each link tip, frame A, (6, 3) [N].
        position_residual: Largest tip-to-hinge distance of the input q [m].
        velocity_residual: Largest tip-minus-hinge velocity norm of the input (q, v) [m/s].
        iterations: Proximal iterations used.
    """

    acc: np.ndarray
    closure_forces: np.ndarray
    position_residual: float
    velocity_residual: float
    iterations: int


@dataclass(frozen=True)
class PassiveSimulationResult:
    """A closed-loop simulation under constant slider forces.

    Attributes:
        time: Sample times of shape (K + 1,) [s].
        q: Tree positions of shape (K + 1, nq).
        v: Tree velocities of shape (K + 1, nv).
        energy: Total mechanical energy of shape (K + 1,) [J]: kinetic (armature included)
            + gravity potential - u . sliders (the potential of the constant slider forces).
        kinetic: Kinetic energy of shape (K + 1,) [J].
        closure_error: Largest tip-to-hinge distance at each sample, shape (K + 1,) [m].
        forces: The constant slider forces u of shape (6,) [N].
    """

    time: np.ndarray
    q: np.ndarray
    v: np.ndarray
    energy: np.ndarray
    kinetic: np.ndarray
    closure_error: np.ndarray
    forces: np.ndarray

    @property
    def energy_drift(self) -> float:
        """Largest energy change over the peak kinetic energy, max|E - E(0)| / max T [-].

        The potential's origin is arbitrary, so the energy that sloshes between kinetic and
        potential form (bounded by the peak kinetic energy) is the honest yardstick.
        """
        change = float(np.max(np.abs(self.energy - self.energy[0])))
        peak = float(np.max(self.kinetic))
        if peak > 0.0:
            return change / peak
        return 0.0 if change == 0.0 else float("inf")


def _skew_apply(p: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Cross products p x w of points p (..., 3) with column stacks w (..., 3, k)."""
    px, py, pz = p[..., 0, None], p[..., 1, None], p[..., 2, None]
    wx, wy, wz = w[..., 0, :], w[..., 1, :], w[..., 2, :]
    return np.stack([py * wz - pz * wy, pz * wx - px * wz, px * wy - py * wx], axis=-2)


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product a x b over the last axis (faster than np.cross on small batches)."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _inv3(A: np.ndarray) -> np.ndarray:
    """Inverses of a batch of 3x3 matrices (..., 3, 3) by the adjugate (columns c_k)."""
    c0, c1, c2 = A[..., :, 0], A[..., :, 1], A[..., :, 2]
    rows = np.stack([_cross3(c1, c2), _cross3(c2, c0), _cross3(c0, c1)], axis=-2)
    det = np.einsum("...k,...k->...", c0, rows[..., 0, :])
    return rows / det[..., None, None]


class PinocchioModel(InverseDynamicsModel):
    """The 6PUS-UPU robot as a Pinocchio tree closed by six CONTACT_3D constraints.

    Attributes:
        robot: The robot description.
        model: The ``pin.Model`` (gravity (0, 0, -g); slider armature in ``model.armature``).
        data: Its ``pin.Data`` (scratch: every method recomputes what it reads).
        constraint_models: The six ``pin.RigidConstraintModel`` closures (LOCAL frame).
        constraint_datas: Their ``pin.RigidConstraintData``.
        settings: Baumgarte and proximal-solver settings.
        slider_v_indices: v indices of the six slider joints, shape (6,).
        tree_q_indices: q index of each :data:`~pusupu.description.robot.TREE_JOINTS` entry, shape
            (23,).
        tree_v_indices: v index of each :data:`~pusupu.description.robot.TREE_JOINTS` entry, shape
            (23,).
        urdf_path: The URDF that was loaded (``None`` if generated into a temporary folder).
    """

    name = "pinocchio"

    def __init__(self, robot: Robot, urdf_path: str | Path | None = None, *,
                 slider_armature: float | Sequence[float] = 0.0,
                 settings: ConstraintSettings | None = None):
        """Load the URDF and the closures and set up the constraint solver.

        Args:
            robot: The robot description (its gravity is used; with ``urdf_path=None`` its
                description must match the committed URDF, else one is generated for it).
            urdf_path: A URDF file; its closure file is ``<stem>.closures.json`` beside it.
                ``None``: the repository's ``urdf/6pus_upu.urdf`` when it matches ``robot``,
                otherwise a description generated into a temporary folder.
            slider_armature: Extra inertia on each slider joint [kg] (scalar or 6 values), e.g.
                the reflected rotor inertia J (2 pi / lead)^2.
            settings: Constraint-solver settings (defaults: :class:`ConstraintSettings`).
        """
        self.robot = robot
        self.settings = settings if settings is not None else ConstraintSettings()
        if urdf_path is None:
            model, closures, self.urdf_path = self._load_default(robot)
        else:
            self.urdf_path = Path(urdf_path)
            cpath = self.urdf_path.with_name(self.urdf_path.stem + ".closures.json")
            model = self._build(self.urdf_path)
            closures = json.loads(cpath.read_text(encoding="utf-8"))["closures"]
        model.gravity = pin.Motion(np.array([0.0, 0.0, -robot.params.inertia.gravity,
                                             0.0, 0.0, 0.0]))
        self.model = model
        self._index_joints()
        self._make_constraints(closures)
        self.data = model.createData()
        pin.initConstraintDynamics(model, self.data, self.constraint_models,
                                   self.constraint_datas)
        # Python references to the same C++ objects (indexing the std::vector is slow).
        self._cd_list = list(self.constraint_datas)
        self._prox = pin.ProximalSettings(self.settings.accuracy, self.settings.mu,
                                          self.settings.max_iter)
        self.set_armature(slider_armature)

    # ------------------------------------------------------------------ set-up
    @staticmethod
    def _build(path: Path) -> pin.Model:
        if not path.is_file():
            raise ParameterError("URDF file not found", path)
        # A copy of the parsed tree: each instance owns (and may change) its model.
        return pin.Model(_parse_urdf(path.read_text(encoding="utf-8")))

    @classmethod
    def _load_default(cls, robot: Robot) -> tuple[pin.Model, list[dict], Path | None]:
        d = repo_urdf_dir()
        u, c = d / URDF_NAME, d / CLOSURES_NAME
        if (u.is_file() and c.is_file() and u.read_text(encoding="utf-8") == urdf_text(robot)
                and c.read_text(encoding="utf-8") == closures_text(robot)):
            return cls._build(u), json.loads(c.read_text(encoding="utf-8"))["closures"], u
        # No committed description (wheel install) or another robot: generate one for it.
        with tempfile.TemporaryDirectory(prefix="pusupu-urdf-") as tmp:
            u, c = write_description(robot, tmp)
            return cls._build(u), json.loads(c.read_text(encoding="utf-8"))["closures"], None

    def _index_joints(self) -> None:
        m = self.model
        names = [m.names[j] for j in range(1, m.njoints)]
        if sorted(names) != sorted(TREE_JOINTS) or m.nq != m.nv:
            raise ParameterError(f"URDF joints {names} do not match the tree {TREE_JOINTS}",
                                 self.urdf_path)
        for j in range(1, m.njoints):
            if m.joints[j].nq != 1 or m.joints[j].nv != 1:
                raise ParameterError(f"joint {m.names[j]} is not a 1-DoF joint", self.urdf_path)
        self.tree_q_indices = np.array([m.joints[m.getJointId(n)].idx_q for n in TREE_JOINTS])
        self.tree_v_indices = np.array([m.joints[m.getJointId(n)].idx_v for n in TREE_JOINTS])
        self.slider_v_indices = np.array([m.joints[m.getJointId(n)].idx_v
                                          for n in SLIDER_JOINTS])
        self._platform_id = m.getJointId(PLATFORM_JOINT)

    def _make_constraints(self, closures: list[dict]) -> None:
        m = self.model
        if len(closures) != LEG_COUNT:
            raise ParameterError(f"expected {LEG_COUNT} closures, got {len(closures)}",
                                 self.urdf_path)
        self.constraint_models = pin.StdVec_RigidConstraintModel()
        self.constraint_datas = pin.StdVec_RigidConstraintData()
        tips, hinges, leg_cols = [], [], []
        platform_support = set(m.supports[self._platform_id].tolist())
        plat_cols = sorted(m.joints[j].idx_v for j in platform_support if j > 0)
        for c in closures:
            if c["type"] != "CONTACT_3D" or c["joint2"] != PLATFORM_JOINT:
                raise ParameterError(f"closure {c['name']}: expected a CONTACT_3D to "
                                     f"{PLATFORM_JOINT}", self.urdf_path)
            j1, j2 = m.getJointId(c["joint1"]), m.getJointId(c["joint2"])
            p1, p2 = np.asarray(c["placement1"], float), np.asarray(c["placement2"], float)
            cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, m, j1,
                                          pin.SE3(np.eye(3), p1), j2, pin.SE3(np.eye(3), p2),
                                          pin.ReferenceFrame.LOCAL)
            cm.name = c["name"]
            cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(
                self.settings.baumgarte_kp, self.settings.baumgarte_kd))
            self.constraint_models.append(cm)
            self.constraint_datas.append(cm.createData())
            cols = sorted(m.joints[j].idx_v for j in m.supports[j1].tolist()
                          if j > 0 and j not in platform_support)
            tips.append((j1, p1))
            hinges.append(p2)
            leg_cols.append(cols)
        flat = [k for cols in leg_cols for k in cols]
        if any(len(cols) != 3 for cols in leg_cols) or len(set(flat)) != len(flat) \
                or len(plat_cols) != 5:
            raise ParameterError("each closure must join its own 3-DoF leg to the 5-DoF platform "
                                 "chain", self.urdf_path)
        self._tips = tips
        self._hinges = np.array(hinges)          # (6, 3) in the platform joint frame
        self._leg_cols = np.array(leg_cols)      # (6, 3) v indices of each leg
        self._plat_cols = np.array(plat_cols)    # (5,) v indices of the platform chain

    def set_armature(self, values: float | Sequence[float] | np.ndarray) -> None:
        """Set the slider joints' armature (reflected rotor inertia) [kg], scalar or 6 values."""
        arm = np.broadcast_to(np.asarray(values, dtype=float), (LEG_COUNT,))
        if not np.all(np.isfinite(arm)) or np.any(arm < 0.0):
            raise InputError(f"slider armature must be finite and >= 0, got {arm}")
        armature = np.array(self.model.armature, dtype=float)
        armature[self.slider_v_indices] = arm
        self.model.armature = armature

    @property
    def slider_armature(self) -> np.ndarray:
        """The slider joints' armature of shape (6,) [kg]."""
        return np.asarray(self.model.armature)[self.slider_v_indices].copy()

    # ------------------------------------------------------------------ states
    def _batch_state(self, pose, vel, acc) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pose = as_batch(pose, 5, "pose")[0]
        vel = np.zeros_like(pose) if vel is None else as_batch(vel, 5, "vel")[0]
        acc = np.zeros_like(pose) if acc is None else as_batch(acc, 5, "acc")[0]
        if not pose.shape[0] == vel.shape[0] == acc.shape[0]:
            raise InputError(f"pose, vel and acc must have the same number of samples, got "
                             f"{pose.shape[0]}, {vel.shape[0]}, {acc.shape[0]}")
        return pose, vel, acc

    def full_state(self, pose: np.ndarray, vel: np.ndarray | None = None,
                   acc: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tree state consistent with every closure, in Pinocchio's q/v order.

        Args:
            pose: Poses (N, 5) or (5,) [m, rad].
            vel: Task rates, same shape [m/s, rad/s] (zeros when ``None``).
            acc: Task accelerations, same shape [m/s^2, rad/s^2] (zeros when ``None``).

        Returns:
            (q, v, a) of shapes (N, nq), (N, nv), (N, nv) (always batched).

        Raises:
            InputError: Wrong shapes or NaN.
            WorkspaceError: A pose outside the workspace.
        """
        pose, vel, acc = self._batch_state(pose, vel, acc)
        qt, vt, at = self.robot.tree_state(pose, vel, acc)
        n = pose.shape[0]
        q = np.empty((n, self.model.nq))
        v, a = np.empty((n, self.model.nv)), np.empty((n, self.model.nv))
        q[:, self.tree_q_indices] = qt
        v[:, self.tree_v_indices] = vt
        a[:, self.tree_v_indices] = at
        return q, v, a

    def _tree_batch(self, q, v=None, a=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = as_batch(q, self.model.nq, "q")[0]
        out = [q]
        for name, x in (("v", v), ("a", a)):
            x = np.zeros((q.shape[0], self.model.nv)) if x is None else \
                as_batch(x, self.model.nv, name)[0]
            if x.shape[0] != q.shape[0]:
                raise InputError(f"{name}: expected {q.shape[0]} samples, got {x.shape[0]}")
            out.append(x)
        return out[0], out[1], out[2]

    def closure_residuals(self, q: np.ndarray, v: np.ndarray | None = None,
                          a: np.ndarray | None = None) -> ClosureResiduals:
        """Closure errors from Pinocchio's forward kinematics (not from the solver's residual).

        Args:
            q: Tree positions (N, nq) or (nq,).
            v: Tree velocities (N, nv) or (nv,) (zeros when ``None``).
            a: Tree accelerations (N, nv) or (nv,) (zeros when ``None``).

        Returns:
            Tip-minus-hinge position, velocity and classical acceleration, frame A.
        """
        q, v, a = self._tree_batch(q, v, a)
        m, d = self.model, self.data
        n = q.shape[0]
        ids = [j for j, _ in self._tips] + [self._platform_id]
        R = np.empty((n, 7, 3, 3))
        p = np.empty((n, 7, 3))
        tw = np.empty((n, 7, 6))
        ac = np.empty((n, 7, 6))
        for k in range(n):
            pin.forwardKinematics(m, d, q[k], v[k], a[k])
            for s, j in enumerate(ids):
                M = d.oMi[j]
                R[k, s], p[k, s] = M.rotation, M.translation
                tw[k, s], ac[k, s] = d.v[j].vector, d.a[j].vector
        offsets = np.concatenate([np.array([r for _, r in self._tips]), self._hinges])
        # Each closure point in the local frame of its joint: tip i on leg i, hinge i on the
        # platform; body-frame spatial quantities give the classical point motion.
        body = np.r_[np.arange(6), np.full(6, 6)]
        Rb, pb, twb, acb = R[:, body], p[:, body], tw[:, body], ac[:, body]
        vlin, w = twb[..., :3], twb[..., 3:]
        alin, dw = acb[..., :3], acb[..., 3:]
        r = np.broadcast_to(offsets, vlin.shape)
        v_loc = vlin + np.cross(w, r)
        a_loc = alin + np.cross(dw, r) + np.cross(w, v_loc)
        pos = pb + np.einsum("nkij,nkj->nki", Rb, r)
        vel = np.einsum("nkij,nkj->nki", Rb, v_loc)
        acc = np.einsum("nkij,nkj->nki", Rb, a_loc)
        return ClosureResiduals(position=pos[:, :6] - pos[:, 6:], velocity=vel[:, :6] - vel[:, 6:],
                                acceleration=acc[:, :6] - acc[:, 6:])

    # ------------------------------------------------------------------ tree quantities
    def body_inertias(self) -> dict[str, BodyInertia]:
        """The body each joint moves, by joint name, in that joint's frame.

        Returns:
            Mass [kg], centre of mass (3,) [m] and inertia about the centre of mass (3, 3)
            [kg m^2] of each joint's body.
        """
        m = self.model
        out = {}
        for j in range(1, m.njoints):
            Y = m.inertias[j]
            out[m.names[j]] = BodyInertia(float(Y.mass), np.array(Y.lever),
                                          np.array(Y.inertia))
        return out

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Tree mass matrix (slider armature included) of shape (N, nv, nv), Pinocchio order.

        Args:
            q: Tree positions (N, nq) or (nq,) (closed or not).
        """
        q = self._tree_batch(q)[0]
        m, d = self.model, self.data
        out = np.empty((q.shape[0], m.nv, m.nv))
        for k in range(q.shape[0]):
            M = pin.crba(m, d, q[k])
            out[k] = np.triu(M) + np.triu(M, 1).T
        return out

    def bias_forces(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Tree Coriolis, centrifugal and gravity forces rnea(q, v, 0), shape (N, nv) [N, N m].

        Args:
            q: Tree positions (N, nq) or (nq,).
            v: Tree velocities (N, nv) or (nv,).
        """
        q, v, a = self._tree_batch(q, v)
        m, d = self.model, self.data
        return np.stack([pin.rnea(m, d, q[k], v[k], a[k]) for k in range(q.shape[0])])

    # ------------------------------------------------------------------ Jacobians
    def _tip_points(self, q: np.ndarray) -> np.ndarray:
        """Link tips A_i + L n_i in frame A from the leg joints of q (N, nq): shape (N, 6, 3).

        The URDF's leg chain: slider at (x_i, y_i, l_i + z_i) (z_i the leg's zero offset),
        U-joint frame R0_i, axes x then y, link of length L_i along its local z (see
        :mod:`pusupu.description.urdf`); tested against Pinocchio's kinematics.
        """
        legs = q[:, self._leg_cols]                       # (N, 6, 3): slider, qa, qb
        sa, ca = np.sin(legs[..., 1]), np.cos(legs[..., 1])
        sb, cb = np.sin(legs[..., 2]), np.cos(legs[..., 2])
        local = np.stack([sb, -sa * cb, ca * cb], axis=-1)
        n = np.einsum("kij,nkj->nki", self.robot.u_joint_rotations, local)
        A = np.empty_like(n)
        A[..., :2] = self.robot.rail_xy
        A[..., 2] = legs[..., 0] + self.robot.rail_z_offset
        return A + self.robot.link_lengths[:, None] * n

    def _jacobians(self, q: np.ndarray) -> np.ndarray:
        """World-frame joint Jacobians (spatial, at O_A) of every joint, shape (N, 6, nv)."""
        m, d = self.model, self.data
        J = np.empty((q.shape[0], 6, m.nv))
        for k in range(q.shape[0]):
            pin.computeJointJacobians(m, d, q[k])
            J[k] = d.J
        return J

    def _blocks(self, J: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Point Jacobians of the closure points: legs (N, 6, 3, 3) and platform (N, 6, 3, 5)."""
        Jv, Jw = J[:, :3], J[:, 3:]
        # Linear velocity of a point p: v_O + w x p = (Jv - p x Jw) qdot.
        legv = np.swapaxes(Jv[:, :, self._leg_cols], 1, 2)            # (N, 6, 3, 3)
        legw = np.swapaxes(Jw[:, :, self._leg_cols], 1, 2)
        J_leg = legv - _skew_apply(points, legw)
        platv, platw = Jv[:, None, :, self._plat_cols], Jw[:, None, :, self._plat_cols]
        J_plat = platv - _skew_apply(points, platw)
        return J_leg, J_plat

    def closure_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Stacked closure Jacobian (tip minus hinge velocity, frame A), shape (N, 18, nv).

        Args:
            q: Closed tree positions (N, nq) or (nq,) (the closure points are the link tips).
        """
        q = as_batch(q, self.model.nq, "q")[0]
        J_leg, J_plat = self._blocks(self._jacobians(q), self._tip_points(q))
        n = q.shape[0]
        Jc = np.zeros((n, LEG_COUNT, 3, self.model.nv))
        for i in range(LEG_COUNT):
            Jc[:, i][..., self._leg_cols[i]] = J_leg[:, i]
            Jc[:, i][..., self._plat_cols] = -J_plat[:, i]
        return Jc.reshape(n, 3 * LEG_COUNT, self.model.nv)

    def _basis(self, pose: np.ndarray, J: np.ndarray, J_leg_inv: np.ndarray,
               J_plat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Null-space basis N (N, nv, 5) and the platform Jacobian at O_B, linear/angular.

        Args:
            pose: Poses (N, 5).
            J: World-frame joint Jacobians (N, 6, nv).
            J_leg_inv: Inverses of the legs' tip-point Jacobians (N, 6, 3, 3).
            J_plat: Hinge-point Jacobians on the platform chain (N, 6, 3, 5).
        """
        n = pose.shape[0]
        Jv, Jw = J[:, :3][..., self._plat_cols], J[:, 3:][..., self._plat_cols]
        P_lin = Jv - _skew_apply(pose[:, :3], Jw)                       # (N, 3, 5)
        # Task rates from the platform chain: (x, y, z) rates = P_lin qdot; (alpha, beta) rates =
        # the first two rows of J_d^-1 w (Eq. (2), omega = J_d (alpha', beta', gamma')).
        ca, sa = np.cos(pose[:, 3]), np.sin(pose[:, 3])
        cb, sb = np.cos(pose[:, 4]), np.sin(pose[:, 4])
        Jd_inv_rows = np.zeros((n, 2, 3))
        Jd_inv_rows[:, 0, 0] = 1.0
        Jd_inv_rows[:, 0, 1] = sa * sb / cb
        Jd_inv_rows[:, 0, 2] = -ca * sb / cb
        Jd_inv_rows[:, 1, 1] = ca
        Jd_inv_rows[:, 1, 2] = sa
        T = np.concatenate([P_lin, Jd_inv_rows @ Jw], axis=1)           # (N, 5, 5)
        N_plat = np.linalg.inv(T)                                      # chain rates / task rate
        # Each leg follows its hinge: J_leg_i qdot_leg_i = J_plat_i qdot_plat.
        N_leg = J_leg_inv @ (J_plat @ N_plat[:, None])                   # (N, 6, 3, 5)
        N = np.empty((n, self.model.nv, 5))
        N[:, self._plat_cols] = N_plat
        N[:, self._leg_cols.reshape(-1)] = N_leg.reshape(n, 18, 5)
        return N, P_lin, Jw

    def null_space_basis(self, pose: np.ndarray) -> np.ndarray:
        """Basis of ker J_c: tree velocity per unit task rate, shape (N, nv, 5).

        Args:
            pose: Poses (N, 5) or (5,) [m, rad] inside the workspace.
        """
        pose = as_batch(pose, 5, "pose")[0]
        q, _, _ = self.full_state(pose)
        J = self._jacobians(q)
        J_leg, J_plat = self._blocks(J, self._tip_points(q))
        return self._basis(pose, J, _inv3(J_leg), J_plat)[0]

    # ------------------------------------------------------------------ inverse dynamics
    def inverse_dynamics(self, pose: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                         wrench: PlatformWrench | None = None) -> InverseDynamicsResult:
        r"""Minimum-norm slider forces and the internal direction, from the tree's RNEA.

        Solves :math:`N^T S^T u = N^T \tau` (see the module docstring); the closure forces are
        those of u*.

        Args:
            pose: Poses (N, 5) or (5,) [m, rad].
            vel: Task rates, same shape [m/s, rad/s].
            acc: Task accelerations, same shape [m/s^2, rad/s^2].
            wrench: Optional external wrench on the platform (force at O_B, moment about O_B,
                frame A).

        Returns:
            The solution set, ``model="pinocchio"``, with ``closure_forces`` (N, 6, 3) [N].

        Raises:
            InputError: Wrong shapes or NaN.
            WorkspaceError: A pose outside the workspace.
            DivergenceError: A non-finite result (the sample is named).
        """
        pose, vel, acc = self._batch_state(pose, vel, acc)
        n = pose.shape[0]
        q, v, a = self.full_state(pose, vel, acc)
        m, d = self.model, self.data
        J = np.empty((n, 6, m.nv))
        tau = np.empty((n, m.nv))
        for k in range(n):
            pin.computeJointJacobians(m, d, q[k])
            J[k] = d.J
            tau[k] = pin.rnea(m, d, q[k], v[k], a[k])
        J_leg, J_plat = self._blocks(J, self._tip_points(q))
        J_leg_inv = _inv3(J_leg)
        N, P_lin, P_ang = self._basis(pose, J, J_leg_inv, J_plat)
        if wrench is not None:
            f, mo = wrench.batch(n)
            # Generalised force of the wrench: J_P^T (f, m) at O_B (the fext route of rnea,
            # checked against it in the tests).
            tau[:, self._plat_cols] -= (np.einsum("nij,ni->nj", P_lin, f)
                                        + np.einsum("nij,ni->nj", P_ang, mo))
        G = np.swapaxes(N[:, self.slider_v_indices], 1, 2)               # (N, 5, 6) = J_H^T
        rhs = np.einsum("nvk,nv->nk", N, tau)
        u, n_int = min_norm_solution(G, rhs)
        # Closure forces of u*: the leg rows of tau = S^T u + J_c^T lambda give them exactly.
        r = tau.copy()
        r[:, self.slider_v_indices] -= u
        r_leg = r[:, self._leg_cols]                                    # (N, 6, 3)
        lam = np.einsum("nkji,nkj->nki", J_leg_inv, r_leg)              # J_leg^-T r_leg
        for name, x in (("forces", u), ("internal_direction", n_int), ("rhs", rhs),
                        ("closure_forces", lam)):
            bad = ~np.isfinite(x.reshape(n, -1)).all(axis=1)
            if bad.any():
                k = int(np.argmax(bad))
                raise DivergenceError(f"inverse dynamics: non-finite {name} at sample {k}, "
                                      f"pose {pose[k]} (singular configuration?)",
                                      time=float("nan"), quantity=name)
        return InverseDynamicsResult(forces=u, internal_direction=n_int, G=G, rhs=rhs,
                                     closure_forces=lam, model=self.name)

    # ------------------------------------------------------------------ forward dynamics
    def _state(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        if q.shape != (self.model.nq,) or v.shape != (self.model.nv,):
            raise InputError(f"q, v: expected shapes ({self.model.nq},), ({self.model.nv},), "
                             f"got {q.shape}, {v.shape}")
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            check_finite(q[None], "q")
            check_finite(v[None], "v")
        return q, v

    def joint_torques(self, q: np.ndarray, u: np.ndarray, wrench: PlatformWrench | None = None,
                      tau_extra: np.ndarray | None = None) -> np.ndarray:
        """Tree generalised forces S^T u (+ the wrench's J_P^T w + tau_extra), shape (nv,).

        Args:
            q: Tree positions (nq,).
            u: Slider forces (6,) [N], positive up.
            wrench: Optional external wrench on the platform (single sample, frame A): force at
                O_B and moment about O_B (equivalent to rnea's ``fext`` on the platform joint
                rotated into its LOCAL frame, as the tests check).
            tau_extra: Optional extra joint torques (nv,) [N m, N] (e.g. friction, damping).
        """
        u = np.asarray(u, dtype=float)
        if u.shape != (LEG_COUNT,):
            raise InputError(f"u: expected shape ({LEG_COUNT},), got {u.shape}")
        if not np.isfinite(u).all():
            check_finite(u[None], "u")
        tau = np.zeros(self.model.nv)
        tau[self.slider_v_indices] = u
        if tau_extra is not None:
            te = np.asarray(tau_extra, dtype=float)
            if te.shape != (self.model.nv,):
                raise InputError(f"tau_extra: expected shape ({self.model.nv},), got {te.shape}")
            check_finite(te[None], "tau_extra")
            tau += te
        if wrench is not None:
            f, mo = wrench.batch(1)
            # Jacobian at O_B with frame-A axes, so the frame-A wrench applies directly.
            # (pin.computeJointJacobian would not refresh data.oMi for a LOCAL conversion.)
            pin.computeJointJacobians(self.model, self.data, q)
            J = pin.getJointJacobian(self.model, self.data, self._platform_id,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            tau += J.T @ np.concatenate([f[0], mo[0]])
        return tau

    def platform_wrench_torques(self, q: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        """Tree generalised forces J_P^T w of a platform wrench, unchecked (a hot path).

        Args:
            q: Tree positions (nq,).
            wrench: Force at O_B [N] then moment about O_B [N m], frame A, shape (6,).

        Returns:
            The generalised forces (nv,) [N, N m] (what :meth:`joint_torques` adds).
        """
        pin.computeJointJacobians(self.model, self.data, q)
        J = pin.getJointJacobian(self.model, self.data, self._platform_id,
                                 pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return J.T @ wrench

    def add_platform_point_mass(self, mass: float) -> None:
        """Add a point mass [kg] at the platform origin O_B (a tool) to the platform body.

        Raises:
            InputError: A mass that is negative or not finite.
        """
        if not (math.isfinite(mass) and mass >= 0.0):
            raise InputError(f"tool mass must be finite and >= 0 kg, got {mass!r}")
        point = pin.Inertia(float(mass), np.zeros(3), np.zeros((3, 3)))
        self.model.inertias[self._platform_id] = self.model.inertias[self._platform_id] + point

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                         wrench: PlatformWrench | None = None,
                         tau_extra: np.ndarray | None = None,
                         time: float = 0.0) -> ForwardDynamicsResult:
        """Closed-loop forward dynamics (``pin.constraintDynamics``, Baumgarte-stabilised).

        Args:
            q: Tree positions (nq,) (Pinocchio order).
            v: Tree velocities (nv,).
            u: Slider forces (6,) [N], positive up.
            wrench: Optional external wrench on the platform (force at O_B, moment about O_B,
                frame A).
            tau_extra: Optional extra joint torques (nv,).
            time: Simulated time [s], only quoted in errors.

        Returns:
            Tree acceleration, closure forces (on the link tips, frame A) and input residuals.

        Raises:
            InputError: Wrong shapes or NaN.
            DivergenceError: A non-finite acceleration or closure force.
        """
        q, v = self._state(q, v)
        tau = self.joint_torques(q, u, wrench, tau_extra)
        m, d, cds = self.model, self.data, self.constraint_datas
        ddq = pin.constraintDynamics(m, d, q, v, tau, self.constraint_models, cds, self._prox)
        lam = np.array(d.lambda_c)                          # tip frames, stacked (18,)
        if not (np.isfinite(ddq).all() and np.isfinite(lam).all()):
            raise DivergenceError(f"constraintDynamics returned a non-finite acceleration or "
                                  f"force at t = {time:.6g} s", time=time,
                                  quantity="acceleration")
        R1 = np.empty((LEG_COUNT, 3, 3))
        vel2 = 0.0
        for i, c in enumerate(self._cd_list):              # scalar loop: cheapest from Python
            R1[i] = c.oMc1.rotation
            err = c.contact_velocity_error.linear           # tip minus hinge, tip frame
            vel2 = max(vel2, float(err @ err))
        forces = np.matmul(R1, lam.reshape(LEG_COUNT, 3, 1)).reshape(LEG_COUNT, 3)
        return ForwardDynamicsResult(acc=ddq, closure_forces=forces,
                                     position_residual=self.closure_gap(),
                                     velocity_residual=vel2 ** 0.5,
                                     iterations=int(self._prox.iter))

    def closure_gap(self) -> float:
        """Largest tip-to-hinge distance [m] of the state of the last constraint solve.

        Read from the constraint datas (``c1Mc2``), which ``constraintDynamics`` fills for the
        q it was called with; no kinematics is recomputed.
        """
        worst = 0.0
        for c in self._cd_list:
            g = c.c1Mc2.translation                         # hinge seen from the tip
            worst = max(worst, float(g @ g))
        return math.sqrt(worst)

    def advance(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                dt: float) -> tuple[np.ndarray, np.ndarray]:
        """One semi-implicit Euler step of the closed loop, unchecked: the simulation hot path.

        ``a = constraintDynamics(q, v, tau)``; ``v+ = v + dt a``; ``q+ = q + dt v+`` (every tree
        joint is a 1-DoF revolute or prismatic joint, so this is ``pin.integrate`` exactly).
        The inputs are trusted (no shape or NaN checks: :meth:`step` is the checked form);
        afterwards :meth:`closure_gap` reads the gap of ``q``.

        Args:
            q: Tree positions (nq,).
            v: Tree velocities (nv,).
            tau: Joint forces (nv,) [N, N m].
            dt: Step [s].

        Returns:
            (q+, v+), new arrays.
        """
        a = pin.constraintDynamics(self.model, self.data, q, v, tau, self.constraint_models,
                                   self.constraint_datas, self._prox)
        v_next = v + dt * a
        return q + dt * v_next, v_next

    def step(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, dt: float,
             wrench: PlatformWrench | None = None, tau_extra: np.ndarray | None = None,
             time: float = 0.0) -> tuple[np.ndarray, np.ndarray, ForwardDynamicsResult]:
        """One semi-implicit Euler step: v += dt a(q, v, u); q = integrate(q, dt v).

        Args:
            q: Tree positions (nq,).
            v: Tree velocities (nv,).
            u: Slider forces (6,) [N], held over the step.
            dt: Time step [s], > 0.
            wrench: Optional external wrench on the platform.
            tau_extra: Optional extra joint torques (nv,).
            time: Simulated time at the start of the step [s], quoted in errors.

        Returns:
            (q_next, v_next, the forward-dynamics result at (q, v)).
        """
        if not (np.isfinite(dt) and dt > 0.0):
            raise InputError(f"dt must be finite and > 0, got {dt}")
        res = self.forward_dynamics(q, v, u, wrench, tau_extra, time)
        v_next = np.asarray(v, dtype=float) + dt * res.acc
        # Every tree joint is 1-DoF (checked at load), so integrate(q, dt v) = q + dt v.
        return np.asarray(q, dtype=float) + dt * v_next, v_next, res

    def mechanical_energy(self, q: np.ndarray, v: np.ndarray) -> tuple[float, float]:
        """Kinetic energy 0.5 v^T M v (armature included) and gravity potential [J]."""
        q, v = self._state(q, v)
        M = pin.crba(self.model, self.data, q)
        M = np.triu(M) + np.triu(M, 1).T
        return 0.5 * float(v @ M @ v), float(pin.computePotentialEnergy(self.model, self.data, q))

    def passive_simulation(self, q0: np.ndarray, v0: np.ndarray, duration: float, dt: float,
                           u: np.ndarray | None = None, closure_limit: float = 1e-3,
                           friction: SliderFriction | None = None) -> PassiveSimulationResult:
        """Simulate under constant slider forces, without damping (semi-implicit Euler).

        With ``u = 0`` the sliders are free: from home the robot drops as one rigid body and
        the sliders leave their rail stroke after ~0.2 s (a pure translation, which would also
        hide closure drift). Pass the static holding forces (``inverse_dynamics`` at rest) to
        watch a bounded motion about an equilibrium. Constant forces are conservative: their
        potential -u . sliders is part of the reported energy.

        Args:
            q0: Initial tree positions (nq,), closed.
            v0: Initial tree velocities (nv,), compatible with the closures.
            duration: Simulated time [s].
            dt: Time step [s].
            u: Constant slider forces (6,) [N]; zeros when ``None``.
            closure_limit: Largest admissible tip-to-hinge distance [m].
            friction: Slider friction (:class:`~pusupu.dynamics.SliderFriction`), stepped as
                the closed-loop simulation steps it: F_f(v) applied and dt s(v) on the slider
                armature for each step (restored afterwards); the reported energy uses the
                physical armature. ``None``: frictionless.

        Returns:
            Trajectory, energy and closure-error histories.

        Raises:
            DivergenceError: The closure error exceeds ``closure_limit`` or NaN appears
                (``partial`` holds the trajectory so far).
        """
        q, v = self._state(q0, v0)
        if not (np.isfinite(duration) and duration > 0.0 and np.isfinite(dt) and dt > 0.0):
            raise InputError(f"duration and dt must be finite and > 0, got {duration}, {dt}")
        u = np.zeros(LEG_COUNT) if u is None else np.asarray(u, dtype=float)
        steps = int(round(duration / dt))
        qs = np.empty((steps + 1, self.model.nq))
        vs = np.empty((steps + 1, self.model.nv))
        energy = np.empty(steps + 1)
        kinetic = np.empty(steps + 1)
        err = np.empty(steps + 1)

        sv = self.slider_v_indices
        active = friction is not None and friction.active

        def record(k: int, q: np.ndarray, v: np.ndarray, pos_err: float) -> None:
            ke, pe = self.mechanical_energy(q, v)  # with the physical armature
            qs[k], vs[k], kinetic[k] = q, v, ke
            energy[k] = ke + pe - float(u @ q[sv])
            err[k] = pos_err

        armature = self.slider_armature
        tau = np.zeros(self.model.nv)
        t = 0.0
        try:
            for k in range(steps):
                slope = None
                if active:
                    assert friction is not None
                    tau[sv], slope = friction.force_and_slope(v[sv])
                    self.set_armature(armature + dt * slope)
                q_next, v_next, res = self.step(q, v, u, dt, time=t,
                                                tau_extra=tau if active else None)
                if slope is not None:
                    self.set_armature(armature)
                record(k, q, v, res.position_residual)
                if res.position_residual > closure_limit:
                    raise DivergenceError(f"closure error {res.position_residual:.3g} m > "
                                          f"{closure_limit:g} m at t = {t:.4g} s", time=t,
                                          quantity="closure", partial=(qs[:k + 1], vs[:k + 1]))
                q, v, t = q_next, v_next, (k + 1) * dt
            final = self.closure_residuals(q).position
            record(steps, q, v, float(np.max(np.linalg.norm(final, axis=-1))))
        finally:
            self.set_armature(armature)
        return PassiveSimulationResult(time=np.arange(steps + 1) * dt, q=qs, v=vs, energy=energy,
                                kinetic=kinetic, closure_error=err, forces=u.copy())
