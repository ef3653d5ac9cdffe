r"""MuJoCo as an independent engine: the project's URDF, closures and rotor inertia in MuJoCo.

MuJoCo compiles the committed URDF tree (the same file Pinocchio loads; generated in memory for
another robot), and the six spherical joints become site-to-site ``connect`` equalities: a site
at each link tip and one at each platform hinge, from the closure file, so the loops do not
depend on the configuration the model is compiled in. The reflected rotor inertia
J (2 pi / lead)^2 is the slider joints' ``armature``. Every body's mass, centre of mass and
inertia is checked against Pinocchio's when the model is built.

Two uses:

* **Inverse dynamics from MuJoCo's own quantities** (:meth:`MujocoPlant.inverse_dynamics`):
  the tree's generalised force :math:`\tau = M a + b` from MuJoCo's mass matrix and bias
  forces, the closure Jacobian :math:`J_c` (18, 23) of the connect equalities, and the
  projection on :math:`\ker J_c` that :mod:`pusupu.dynamics.pinocchio_model` uses, with the
  null-space basis from an SVD of MuJoCo's :math:`J_c` turned into task-rate coordinates by
  MuJoCo's platform Jacobian. It returns the same :class:`~pusupu.dynamics.InverseDynamicsResult`
  as the Kane and Pinocchio models (G = J_H^T, the same F').
* **A plant for the project's closed loop**: the state, step, slider and closure accessors that
  :class:`pusupu.simulation.plants.MujocoLoopPlant` drives, so the one closed loop
  (:mod:`pusupu.simulation.engines.python`) runs every controller option on MuJoCo
  (``SimulationSettings(plant="mujoco")``). MuJoCo's closures are soft (``solref``,
  ``solimp``); Pinocchio's are rigid with Baumgarte stabilisation.

The cross-engine figures (``pusupu check --engine mujoco``) are a study:
:mod:`pusupu.studies.cross_engine`.

Every ``mujoco.`` call of pusupu is in this module (as mink keeps them in one file).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import (
    DivergenceError,
    EngineMismatchError,
    InputError,
    MissingDependencyError,
    ParameterError,
)

try:
    import mujoco
except ImportError as exc:  # pragma: no cover - depends on the environment
    raise MissingDependencyError("pusupu.peers.mujoco needs MuJoCo: pip install -e '.[mujoco]'"
                                 ) from exc

from ..description.kinematics import euler_rate_matrix, middle_pose
from ..description.robot import LEG_COUNT, MIDDLE_JOINTS, SLIDER_JOINTS, TREE_JOINTS, Robot
from ..description.urdf import closures, urdf_text
from ..dynamics.base import (
    InverseDynamicsModel,
    InverseDynamicsResult,
    PlatformWrench,
    min_norm_solution,
)
from ..dynamics.pinocchio_model import PLATFORM_JOINT, PinocchioModel
from ..validation import as_batch

#: Rows of the stacked closure Jacobian (six 3-D point closures).
CLOSURE_ROWS = 3 * LEG_COUNT


@dataclass(frozen=True)
class MujocoSettings:
    """How the MuJoCo model is set up.

    MuJoCo's equality constraints are soft: each closure behaves like a damped spring of time
    constant ``solref[0]`` and damping ratio ``solref[1]``, reached to the fraction ``solimp``
    of its stiffness. MuJoCo's default (0.02 s, 1) lets the closures open by ~0.5 mm under this
    robot's load; the default here is stiff. With ``refsafe`` on (MuJoCo's default) MuJoCo
    raises the time constant to at least 2 timesteps, so 0.0005 s acts as 0.002 s at 1 ms;
    with it off the 0.0005 s closures are unstable at 1 ms (docs/dynamics.md).

    Attributes:
        timestep: Integration step [s] (MuJoCo's semi-implicit Euler).
        solref: Closure (time constant [s], damping ratio [-]).
        solimp: Closure impedance (d0, d_width, width [m]) [-, -, m].
        refsafe: Keep MuJoCo's floor of 2 timesteps on the time constant.
        rotor_inertia: Put the reflected rotor inertia J (2 pi / lead)^2 in the slider armature.
        solver_tolerance: Tolerance of MuJoCo's Newton constraint solver [-].
        solver_iterations: Iteration limit of that solver.
        inertia_tol: Relative tolerance of the body check against Pinocchio [-].
    """

    timestep: float = 1e-3
    solref: tuple[float, float] = (0.0005, 1.0)
    solimp: tuple[float, float, float] = (0.99, 0.999, 0.001)
    refsafe: bool = True
    rotor_inertia: bool = True
    solver_tolerance: float = 1e-10
    solver_iterations: int = 100
    inertia_tol: float = 1e-9

    def __post_init__(self) -> None:
        for name in ("timestep", "solver_tolerance", "inertia_tol"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"MujocoSettings.{name}: expected a finite number > 0, got {v!r}")
        if len(self.solref) != 2 or not all(math.isfinite(x) and x > 0 for x in self.solref):
            raise InputError(f"MujocoSettings.solref: expected (time constant > 0 [s], damping "
                             f"ratio > 0), got {self.solref!r}")
        d0, dw, width = (tuple(self.solimp) + (math.nan,) * 3)[:3]
        if len(self.solimp) != 3 or not (0 < d0 < 1 and 0 < dw < 1 and width > 0):
            raise InputError(f"MujocoSettings.solimp: expected (0 < d0 < 1, 0 < d_width < 1, "
                             f"width > 0 [m]), got {self.solimp!r}")
        if not (isinstance(self.solver_iterations, int) and self.solver_iterations >= 1):
            raise InputError(f"MujocoSettings.solver_iterations: expected an integer >= 1, got "
                             f"{self.solver_iterations!r}")

    @property
    def effective_timeconst(self) -> float:
        """The closures' time constant MuJoCo uses [s] (raised to 2 timesteps by refsafe)."""
        return max(self.solref[0], 2.0 * self.timestep) if self.refsafe else self.solref[0]

    def to_dict(self) -> dict:
        """Plain dict (JSON-serialisable)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class BodyComparison:
    """Largest differences between MuJoCo's and Pinocchio's bodies (one per tree joint).

    Attributes:
        bodies: Number of bodies compared.
        mass: Largest relative mass difference [-].
        com: Largest centre-of-mass difference [m].
        inertia: Largest inertia difference relative to that body's largest inertia [-].
    """

    bodies: int
    mass: float
    com: float
    inertia: float


def mujoco_version() -> str:
    """The MuJoCo library version (e.g. ``"4.0.1"``)."""
    return str(mujoco.__version__)


def _closure_file(path: Path) -> Path:
    return path.with_name(path.stem + ".closures.json")


class MujocoPlant(InverseDynamicsModel):
    """The robot as a MuJoCo model: the URDF tree closed by six site-to-site connect equalities.

    All state arrays of this class are in :data:`~pusupu.description.robot.TREE_JOINTS` order (23
    values:
    [rad] for the revolute joints, [m] for the prismatic ones, and their rates).

    Attributes:
        robot: The robot description.
        settings: The MuJoCo set-up.
        pinocchio: The Pinocchio model of the same URDF the bodies were checked against.
        model: The compiled ``mujoco.MjModel``.
        data: Its ``mujoco.MjData``.
        bodies: How closely the bodies match Pinocchio's.
        urdf_path: The URDF file compiled (``None``: generated in memory for this robot).
    """

    name = "mujoco"

    def __init__(self, robot: Robot, settings: MujocoSettings | None = None,
                 urdf_path: str | Path | None = None):
        """Compile the model and check its bodies against Pinocchio's.

        Args:
            robot: The robot description (its gravity and motor data are used).
            settings: MuJoCo set-up (defaults: :class:`MujocoSettings`).
            urdf_path: A URDF file with ``<stem>.closures.json`` beside it; ``None``: the
                committed ``urdf/`` files when they describe ``robot``, else text generated in
                memory (nothing is written).

        Raises:
            ParameterError: MuJoCo refuses the URDF (its message names the element).
            EngineMismatchError: A body's mass, centre of mass or inertia differs from
                Pinocchio's (the error names the body).
        """
        self.robot = robot
        self.settings = settings if settings is not None else MujocoSettings()
        arm = robot.params.motor.reflected_inertia if self.settings.rotor_inertia else 0.0
        self.pinocchio = PinocchioModel(robot, urdf_path, slider_armature=arm)
        self.urdf_path = self.pinocchio.urdf_path
        if self.urdf_path is None:
            spec = mujoco.MjSpec.from_string(urdf_text(robot))
            items = closures(robot)["closures"]
        else:
            spec = mujoco.MjSpec.from_file(str(self.urdf_path))
            items = json.loads(_closure_file(self.urdf_path).read_text(encoding="utf-8"))[
                "closures"]
        self._configure(spec, items, arm)
        try:
            self.model = spec.compile()
        except ValueError as exc:
            raise ParameterError(f"MuJoCo cannot compile the URDF: {exc}",
                                 self.urdf_path or "generated URDF") from None
        self.data = mujoco.MjData(self.model)
        self._index(items)
        self.bodies = compare_bodies(self, self.pinocchio, self.settings.inertia_tol)
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------------ set-up
    def _configure(self, spec, items: list[dict], armature: float) -> None:
        s, g = self.settings, self.robot.params.inertia.gravity
        # Take the URDF's inertias as they are: no silent bounding or balancing.
        spec.compiler.balanceinertia = False
        spec.compiler.boundmass = 0.0
        spec.compiler.boundinertia = 0.0
        opt = spec.option
        opt.timestep = s.timestep
        opt.gravity = [0.0, 0.0, -g]
        opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
        opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
        opt.tolerance = s.solver_tolerance
        opt.iterations = s.solver_iterations
        # No geometry is imported (the URDF has visuals only), so no contacts; a bad state must
        # surface as NaN and a warning, not as MuJoCo's silent reset to the initial state.
        flags = mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_AUTORESET
        if not s.refsafe:
            flags |= mujoco.mjtDisableBit.mjDSBL_REFSAFE
        opt.disableflags = int(opt.disableflags) | int(flags)
        body_of = {j.name: b for b in spec.bodies for j in b.joints}
        if len(items) != LEG_COUNT:
            raise ParameterError(f"expected {LEG_COUNT} closures, got {len(items)}",
                                 self.urdf_path)
        for c in items:
            if c.get("type") != "CONTACT_3D" or c.get("joint1") not in body_of \
                    or c.get("joint2") not in body_of:
                raise ParameterError(f"closure {c.get('name')}: expected a CONTACT_3D between "
                                     f"two joints of the URDF", self.urdf_path)
            tip = body_of[c["joint1"]].add_site(name=f"{c['name']}_tip", pos=c["placement1"])
            hinge = body_of[c["joint2"]].add_site(name=f"{c['name']}_hinge",
                                                  pos=c["placement2"])
            spec.add_equality(name=c["name"], type=mujoco.mjtEq.mjEQ_CONNECT,
                              objtype=mujoco.mjtObj.mjOBJ_SITE, name1=tip.name, name2=hinge.name,
                              solref=list(s.solref), solimp=list(s.solimp) + [0.5, 2.0])
        for n in SLIDER_JOINTS:
            spec.joint(n).armature = armature

    def _index(self, items: list[dict]) -> None:
        m = self.model
        ids = [m.joint(n).id for n in TREE_JOINTS]
        self._qadr = np.array([m.jnt_qposadr[j] for j in ids])
        self._dadr = np.array([m.jnt_dofadr[j] for j in ids])
        if m.nq != len(TREE_JOINTS) or m.nv != len(TREE_JOINTS):
            raise ParameterError(f"MuJoCo sees nq = {m.nq}, nv = {m.nv}, expected "
                                 f"{len(TREE_JOINTS)} 1-DoF joints", self.urdf_path)
        self.slider_dof = np.array([m.jnt_dofadr[m.joint(n).id] for n in SLIDER_JOINTS])
        self.slider_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in SLIDER_JOINTS])
        self.middle_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in MIDDLE_JOINTS])
        self._slider_tree = np.array([TREE_JOINTS.index(n) for n in SLIDER_JOINTS])
        self._platform_body = int(m.jnt_bodyid[m.joint(PLATFORM_JOINT).id])
        self._tips = np.array([m.site(f"{c['name']}_tip").id for c in items])
        self._hinges = np.array([m.site(f"{c['name']}_hinge").id for c in items])
        self._M = np.zeros((m.nv, m.nv))
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        #: ``mj_step`` on this model and data, bound (for timing the bare step).
        self.bare_step: Callable[[], None] = functools.partial(mujoco.mj_step, m, self.data)

    def body_inertia(self, joint: str) -> tuple[float, np.ndarray, np.ndarray]:
        """MuJoCo's body moved by ``joint``: mass [kg], CoM (3,) [m], inertia (3, 3) [kg m^2].

        The centre of mass and the inertia (about the centre of mass) are in the body frame,
        which is the joint frame of the URDF (and of Pinocchio).
        """
        m = self.model
        b = int(m.jnt_bodyid[m.joint(joint).id])
        flat = np.empty(9)
        mujoco.mju_quat2Mat(flat, m.body_iquat[b])
        R = flat.reshape(3, 3)
        return float(m.body_mass[b]), np.array(m.body_ipos[b]), R @ np.diag(m.body_inertia[b]) @ R.T

    def body_name(self, joint: str) -> str:
        """Name of the body (URDF link) that ``joint`` moves."""
        m = self.model
        return str(m.body(int(m.jnt_bodyid[m.joint(joint).id])).name)

    # ------------------------------------------------------------------ state
    def set_state(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Set the tree state: positions q (23,) and rates v (23,) (zeros when ``None``)."""
        self.data.qpos[self._qadr] = q
        self.data.qvel[self._dadr] = 0.0 if v is None else v

    def tree_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The current tree positions and rates, each of shape (23,)."""
        return np.array(self.data.qpos[self._qadr]), np.array(self.data.qvel[self._dadr])

    def set_slider_armature(self, values: float | Sequence[float] | np.ndarray) -> None:
        """Set the slider joints' armature [kg] (scalar or 6 values), replacing the rotor's."""
        arm = np.broadcast_to(np.asarray(values, dtype=float), (LEG_COUNT,))
        if not np.all(np.isfinite(arm)) or np.any(arm < 0.0):
            raise InputError(f"slider armature must be finite and >= 0, got {arm}")
        self.model.dof_armature[self.slider_dof] = arm

    @property
    def slider_armature(self) -> np.ndarray:
        """The slider joints' armature of shape (6,) [kg]."""
        return np.array(self.model.dof_armature[self.slider_dof])

    def apply_slider_forces(self, u: np.ndarray) -> None:
        """Apply slider forces u (6,) [N] (positive up) for the next steps; nothing else."""
        f = self.data.qfrc_applied
        f[:] = 0.0
        f[self.slider_dof] = u

    def step(self) -> None:
        """One ``mj_step`` (semi-implicit Euler of length ``settings.timestep``)."""
        mujoco.mj_step(self.model, self.data)

    def forward(self) -> None:
        """``mj_forward``: positions, closure sites and forces of the current state."""
        mujoco.mj_forward(self.model, self.data)

    def apply_platform_wrench(self, wrench: np.ndarray) -> None:
        """Add a platform wrench (6,) to ``qfrc_applied``: force at O_B [N], moment [N m], frame A.

        The Jacobian is that of the current positions (kinematics recomputed first), as the
        Pinocchio plant's; call after :meth:`apply_slider_forces`, before :meth:`step`.
        """
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        point = np.array(d.xpos[self._platform_body])
        mujoco.mj_applyFT(m, d, np.asarray(wrench[:3], dtype=float),
                          np.asarray(wrench[3:], dtype=float), point, self._platform_body,
                          d.qfrc_applied)

    def add_platform_point_mass(self, mass: float) -> None:
        """Add a point mass [kg] at the platform origin O_B (a tool) to the platform body.

        Mass, centre of mass and the principal inertia of the body are recombined exactly
        (parallel-axis theorem); MuJoCo's derived constants are recomputed.

        Raises:
            InputError: A mass that is negative or not finite.
        """
        if not (math.isfinite(mass) and mass >= 0.0):
            raise InputError(f"tool mass must be finite and >= 0 kg, got {mass!r}")
        m, b = self.model, self._platform_body
        m0, c0, inertia0 = self.body_inertia(PLATFORM_JOINT)
        total = m0 + mass
        c = m0 * c0 / total

        def shift(mass_: float, r: np.ndarray) -> np.ndarray:
            return mass_ * (float(r @ r) * np.eye(3) - np.outer(r, r))

        inertia = inertia0 + shift(m0, c0 - c) + shift(mass, -c)
        values, axes = np.linalg.eigh(inertia)
        if np.linalg.det(axes) < 0:
            axes[:, 0] = -axes[:, 0]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, axes.reshape(-1))
        m.body_mass[b] = total
        m.body_ipos[b] = c
        m.body_iquat[b] = quat
        m.body_inertia[b] = values
        mujoco.mj_setConst(m, self.data)

    def unstable(self) -> bool:
        """True once MuJoCo flagged a bad acceleration, position or velocity (NaN, huge)."""
        w = self.data.warning
        return bool(w[mujoco.mjtWarning.mjWARN_BADQACC].number
                    or w[mujoco.mjtWarning.mjWARN_BADQPOS].number
                    or w[mujoco.mjtWarning.mjWARN_BADQVEL].number)

    def closure_gap(self) -> float:
        """Largest link-tip-to-hinge distance of the last computed positions [m].

        After an ``mj_step`` these are the positions the step started from (as the project's
        plant reports the gap of its last constraint solve).
        """
        x = self.data.site_xpos
        return float(np.sqrt(np.max(np.sum((x[self._tips] - x[self._hinges]) ** 2, axis=1))))

    def sliders(self) -> np.ndarray:
        """Slider positions (6,) [m]."""
        return np.array(self.data.qpos[self.slider_qpos])

    def slider_velocities(self) -> np.ndarray:
        """Slider velocities (6,) [m/s]."""
        return np.array(self.data.qvel[self.slider_dof])

    def pose(self) -> np.ndarray:
        """Platform pose (x, y, z [m], alpha, beta [rad]) from the middle branch's joints."""
        return middle_pose(self.data.qpos[self.middle_qpos])

    # ------------------------------------------------------------------ tree quantities
    def _tree_batch(self, q, v=None) -> tuple[np.ndarray, np.ndarray]:
        q = as_batch(q, len(TREE_JOINTS), "q")[0]
        v = np.zeros_like(q) if v is None else as_batch(v, len(TREE_JOINTS), "v")[0]
        if v.shape[0] != q.shape[0]:
            raise InputError(f"v: expected {q.shape[0]} samples, got {v.shape[0]}")
        return q, v

    def tree_quantities(self, q: np.ndarray, v: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """MuJoCo's M, bias forces, closure Jacobian and platform Jacobian at tree states.

        Args:
            q: Tree positions (N, 23) or (23,).
            v: Tree rates (N, 23) or (23,) (zeros when ``None``).

        Returns:
            (M (N, 23, 23) armature included, bias C v + g (N, 23) [N, N m], closure Jacobian
            (N, 18, 23) (link tip minus hinge velocity, frame A, legs 1..6), platform linear
            (N, 3, 23) and angular (N, 3, 23) Jacobians at O_B, frame A). The data's state is
            left at the last sample.
        """
        q, v = self._tree_batch(q, v)
        m, d = self.model, self.data
        n, dof = q.shape[0], self._dadr
        M = np.empty((n, m.nv, m.nv))
        bias = np.empty((n, m.nv))
        Jc = np.empty((n, CLOSURE_ROWS, m.nv))
        Jp = np.empty((n, 3, m.nv))
        Jr = np.empty((n, 3, m.nv))
        eq = mujoco.mjtConstraint.mjCNSTR_EQUALITY
        for k in range(n):
            self.set_state(q[k], v[k])
            mujoco.mj_fwdPosition(m, d)
            mujoco.mj_fwdVelocity(m, d)
            mujoco.mj_fullM(m, d, self._M)
            M[k] = self._M[np.ix_(dof, dof)]
            bias[k] = d.qfrc_bias[dof]
            rows = np.flatnonzero(np.asarray(d.efc_type[:d.nefc]) == eq)
            if rows.size != CLOSURE_ROWS:
                raise EngineMismatchError(f"MuJoCo built {rows.size} closure rows at sample "
                                          f"{k}, expected {CLOSURE_ROWS}", body="closures",
                                          quantity="rows", error=float(rows.size))
            Jc[k] = d.efc_J.reshape(-1, m.nv)[rows][:, dof]
            mujoco.mj_jacBody(m, d, self._jacp, self._jacr, self._platform_body)
            Jp[k] = self._jacp[:, dof]
            Jr[k] = self._jacr[:, dof]
        return M, bias, Jc, Jp, Jr

    # ------------------------------------------------------------------ inverse dynamics
    def inverse_dynamics(self, pose: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                         wrench: PlatformWrench | None = None) -> InverseDynamicsResult:
        r"""Rigid closed-loop inverse dynamics rebuilt from MuJoCo's M, bias and :math:`J_c`.

        :math:`\tau = M a + b - J_P^T w` must equal :math:`S^T u + J_c^T \lambda`; with N a
        basis of :math:`\ker J_c` (SVD), in task-rate coordinates through MuJoCo's platform
        Jacobian (so G = J_H^T), :math:`N^T S^T u = N^T \tau` gives u* and n, then
        :math:`\lambda` (the force the platform applies to each link tip, frame A) by least
        squares. The tree state comes from the project's kinematics
        (:meth:`pusupu.description.robot.Robot.tree_state`); MuJoCo's soft-constraint parameters
        play no
        part.

        Args:
            pose: Poses (N, 5) or (5,) [m, rad].
            vel: Task rates, same shape [m/s, rad/s].
            acc: Task accelerations, same shape [m/s^2, rad/s^2].
            wrench: Optional external wrench on the platform (force at O_B, moment, frame A).

        Returns:
            The solution set, ``model="mujoco"``, with ``closure_forces`` (N, 6, 3) [N].

        Raises:
            InputError: Wrong shapes or NaN.
            WorkspaceError: A pose outside the workspace.
            DivergenceError: A non-finite result or a rank-deficient closure Jacobian.
        """
        pose = as_batch(pose, 5, "pose")[0]
        vel = as_batch(vel, 5, "vel")[0]
        acc = as_batch(acc, 5, "acc")[0]
        n = pose.shape[0]
        if not vel.shape[0] == acc.shape[0] == n:
            raise InputError(f"pose, vel and acc must have the same number of samples, got "
                             f"{n}, {vel.shape[0]}, {acc.shape[0]}")
        q, v, a = self.robot.tree_state(pose, vel, acc)
        M, bias, Jc, Jp, Jr = self.tree_quantities(q, v)
        tau = np.einsum("nij,nj->ni", M, a) + bias
        if wrench is not None:
            f, mo = wrench.batch(n)
            tau -= np.einsum("nij,ni->nj", Jp, f) + np.einsum("nij,ni->nj", Jr, mo)
        _, sv, Vt = np.linalg.svd(Jc)
        rank_ratio = sv[:, -1] / sv[:, 0]
        if np.any(~(rank_ratio > 1e-10)):
            k = int(np.argmax(~(rank_ratio > 1e-10)))
            raise DivergenceError(f"MuJoCo's closure Jacobian is rank deficient at sample {k} "
                                  f"(singular value ratio {rank_ratio[k]:.2e})",
                                  time=float("nan"), quantity="closure_jacobian")
        basis = np.swapaxes(Vt[:, CLOSURE_ROWS:, :], 1, 2)                # (N, 23, 5)
        Jd_inv = np.linalg.inv(euler_rate_matrix(pose[:, 3], pose[:, 4]))[:, :2]
        T = np.concatenate([Jp @ basis, Jd_inv @ (Jr @ basis)], axis=1)   # task rates / coord
        N = basis @ np.linalg.inv(T)                                       # (N, 23, 5)
        G = np.swapaxes(N[:, self._slider_tree], 1, 2)                     # (N, 5, 6) = J_H^T
        rhs = np.einsum("nvk,nv->nk", N, tau)
        u, n_int = min_norm_solution(G, rhs)
        r = tau.copy()
        r[:, self._slider_tree] -= u
        lam = np.linalg.solve(Jc @ np.swapaxes(Jc, 1, 2),
                              np.einsum("nij,nj->ni", Jc, r)[..., None])[..., 0]
        lam = lam.reshape(n, LEG_COUNT, 3)
        for name, x in (("forces", u), ("internal_direction", n_int), ("closure_forces", lam)):
            bad = ~np.isfinite(x.reshape(n, -1)).all(axis=1)
            if bad.any():
                k = int(np.argmax(bad))
                raise DivergenceError(f"MuJoCo inverse dynamics: non-finite {name} at sample "
                                      f"{k}, pose {pose[k]}", time=float("nan"), quantity=name)
        return InverseDynamicsResult(forces=u, internal_direction=n_int, G=G, rhs=rhs,
                                     closure_forces=lam, model=self.name)


def compare_bodies(plant: MujocoPlant, pm: PinocchioModel, tol: float = 1e-9) -> BodyComparison:
    """Compare every body's mass, centre of mass and inertia in MuJoCo with Pinocchio's.

    Args:
        plant: The MuJoCo model.
        pm: The Pinocchio model (of the same robot).
        tol: Relative tolerance [-] on the mass and on each body's inertia (relative to its
            largest entry); the centre of mass must agree to ``tol`` [m].

    Returns:
        The largest differences.

    Raises:
        EngineMismatchError: The first body past a tolerance (named with its joint).
    """
    ref = pm.body_inertias()
    worst = {"mass": 0.0, "com": 0.0, "inertia": 0.0}
    for joint in TREE_JOINTS:
        mass, com, inertia = plant.body_inertia(joint)
        b = ref[joint]
        errors = {
            "mass": abs(mass - b.mass) / b.mass,
            "com": float(np.max(np.abs(com - b.com))),
            "inertia": float(np.max(np.abs(inertia - b.inertia)) / np.max(np.abs(b.inertia))),
        }
        for quantity, err in errors.items():
            if not err <= tol:
                body = plant.body_name(joint)
                raise EngineMismatchError(
                    f"body {body!r} (moved by joint {joint!r}): MuJoCo's {quantity} differs from "
                    f"Pinocchio's by {err:.3g} ({'relative' if quantity != 'com' else 'm'}; "
                    f"tolerance {tol:g}): MuJoCo mass {mass:.6g} kg, CoM {com}, inertia "
                    f"diagonal {np.diag(inertia)}; Pinocchio {b.mass:.6g} kg, {b.com}, "
                    f"{np.diag(b.inertia)}", body=body, quantity=quantity, error=err)
            worst[quantity] = max(worst[quantity], err)
    return BodyComparison(bodies=len(TREE_JOINTS), **worst)
