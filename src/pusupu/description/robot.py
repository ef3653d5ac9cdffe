"""The 6PUS-UPU robot description: geometry, inertias, and its kinematics entry points."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import AssemblyError, ConvergenceError, ParameterError, WorkspaceError
from ..validation import as_batch
from . import kinematics as kin
from .assembly import AssemblyErrors
from .params import Geometry, RobotParams, load_params

#: Tree joints in the canonical order used by :meth:`Robot.tree_state` (and the URDF file).
MIDDLE_JOINTS = ("m_u1", "m_u2", "m_slide", "m_u4", "m_u5")
LEG_COUNT = 6


def leg_joint_names(i: int) -> tuple[str, str, str]:
    """Names of leg ``i``'s tree joints (1-based): slider, first and second U-joint axis."""
    return (f"slider_{i}", f"ua_{i}", f"ub_{i}")


TREE_JOINTS = MIDDLE_JOINTS + tuple(n for i in range(1, LEG_COUNT + 1) for n in leg_joint_names(i))
SLIDER_JOINTS = tuple(f"slider_{i}" for i in range(1, LEG_COUNT + 1))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@dataclass(frozen=True)
class BodyInertia:
    """Mass and rotational inertia of one rigid body.

    Attributes:
        mass: Mass in [kg].
        com: Centre of mass in the body frame, shape (3,) [m].
        inertia: Inertia tensor about the centre of mass in the body frame, (3, 3) [kg m^2].
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def _rod(mass: float, length: float, direction: float, axial: float) -> BodyInertia:
    """A uniform rod of ``mass`` [kg] and ``length`` [m] starting at the frame origin.

    It runs along local +z (``direction`` 1) or -z (-1): centroid at its middle, m l^2 / 12
    about the transverse axes (the slender-rod value) and ``axial`` [kg m^2] about its own axis.
    """
    i = mass * length * length / 12.0
    return BodyInertia(mass, np.array([0.0, 0.0, direction * length / 2.0]),
                       np.diag([i, i, axial]))


def _actual_geometry(g: Geometry, errors: AssemblyErrors | None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(rail_xy (6, 2), hinge_local (6, 3), link_lengths (6,), rail_z_offset (6,)) [m].

    The nominal arrays when ``errors`` is ``None``; otherwise those of the built robot in the
    frame of the middle branch's upper U-joint (:mod:`pusupu.description.assembly`).
    """
    phi = np.deg2rad(np.asarray(g.rail_azimuths_deg))
    psi = np.deg2rad(np.asarray(g.hinge_azimuths_deg))
    hinge = g.platform_radius * np.stack([np.cos(psi), np.sin(psi), np.zeros(6)], axis=1)
    if errors is None:
        rail_xy = g.rail_radius * np.stack([np.cos(phi), np.sin(phi)], axis=1)
        return rail_xy, hinge, np.full(6, g.link_length), np.zeros(6)
    phi = phi + np.asarray(errors.rail_azimuth)
    radius = g.rail_radius + np.asarray(errors.rail_radius)
    u = np.asarray(errors.u_joint)
    base = np.asarray(errors.middle_base)
    rail_xy = radius[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1) + u[:, :2] \
        - base[:2]
    z_offset = np.asarray(errors.slider_zero) + u[:, 2] - base[2]
    return (rail_xy, hinge + np.asarray(errors.hinge),
            g.link_length + np.asarray(errors.link_length), z_offset)


@dataclass(frozen=True, eq=False)
class Robot:
    """The default (or a user-given) 6PUS-UPU robot.

    With assembly errors (``params.assembly_errors``, :mod:`pusupu.description.assembly`) the
    arrays are the
    built robot's actual geometry, in the frame of the middle branch's upper U-joint (the frame
    the platform pose is measured in); without, the nominal design.

    Attributes:
        params: Parameters of paper Tables 2-4 plus our stated assumptions.
        rail_xy: (x, y) of each vertical rail (the U-joint centres), shape (6, 2) [m].
        hinge_local: Platform hinge points r_i in the platform frame, shape (6, 3) [m].
        u_joint_rotations: Fixed frame R0_i of each leg's U-joint on its slider, shape (6, 3, 3);
            column 0 is the first U axis (horizontal, normal to the link at home), column 2 the
            link direction at home.
        jacobian_scale: Column scaling (1, 1, 1, 1/r, 1/r) that makes J_H length-consistent.
        link_lengths: Length of each link, shape (6,) [m] (all ``geometry.link_length``
            nominally).
        rail_z_offset: Height of each U-joint centre minus its slider coordinate, shape (6,)
            [m] (zeros nominally: the slider coordinate is that height).
    """

    params: RobotParams
    rail_xy: np.ndarray
    hinge_local: np.ndarray
    u_joint_rotations: np.ndarray
    jacobian_scale: np.ndarray
    link_lengths: np.ndarray
    rail_z_offset: np.ndarray

    @classmethod
    def from_params(cls, params: RobotParams) -> Robot:
        """Derive the geometry arrays from the parameters (and their assembly errors).

        Raises:
            ParameterError: A leg cannot reach its hinge at the home pose; with assembly
                errors, an AssemblyError (a ParameterError) that also says how far short each
                leg falls.
        """
        g = params.geometry
        rail_xy, hinge, lengths, z_offset = _actual_geometry(g, params.assembly_errors)
        scale = np.array([1.0, 1.0, 1.0, 1.0 / g.platform_radius, 1.0 / g.platform_radius])
        proto = cls(params=params, rail_xy=rail_xy, hinge_local=hinge,
                    u_joint_rotations=np.tile(np.eye(3), (6, 1, 1)), jacobian_scale=scale,
                    link_lengths=lengths, rail_z_offset=z_offset)
        with np.errstate(invalid="ignore"):
            mot = kin.platform_motion(proto, np.asarray(g.home_pose))
        n0 = mot.n[0]
        if not np.all(np.isfinite(n0)):
            bad = np.flatnonzero(~np.isfinite(n0).all(axis=1))
            legs = [int(i) + 1 for i in bad]
            if params.assembly_errors is None:  # a design that does not close
                raise ParameterError(f"legs {legs} cannot reach their hinges at the home pose",
                                     params.source, "geometry.home_pose")
            reach = lengths - np.hypot(mot.B[0, :, 0] - rail_xy[:, 0],
                                       mot.B[0, :, 1] - rail_xy[:, 1])
            short = ", ".join(f"leg {i} by {-reach[i - 1] * 1e3:.4g} mm" for i in legs)
            raise AssemblyError(f"legs {legs} cannot reach their hinges at the home pose "
                                f"(short: {short})", params.source, "assembly_errors",
                                legs=tuple(legs), margin=float(np.min(reach[bad])))
        nh = _unit(np.concatenate([n0[:, :2], np.zeros((6, 1))], axis=1))
        ea = np.stack([-nh[:, 1], nh[:, 0], np.zeros(6)], axis=1)
        ey = np.cross(n0, ea)
        R0 = np.stack([ea, ey, n0], axis=2)
        return cls(params=params, rail_xy=rail_xy, hinge_local=hinge, u_joint_rotations=R0,
                   jacobian_scale=scale, link_lengths=lengths, rail_z_offset=z_offset)

    # ------------------------------------------------------------------ assembly errors
    @property
    def assembly_errors(self) -> AssemblyErrors:
        """The robot's assembly errors (all zero for a robot built as designed)."""
        e = self.params.assembly_errors
        return AssemblyErrors() if e is None else e

    def with_assembly_errors(self, errors: AssemblyErrors | None) -> Robot:
        """The same robot built with ``errors`` instead of its own (``None``: as designed).

        Raises:
            AssemblyError: A leg of the errored robot cannot reach its hinge at home.
        """
        return Robot.from_params(dataclasses.replace(self.params, assembly_errors=errors))

    def nominal(self) -> Robot:
        """The robot as designed: the same parameters without assembly errors."""
        return self if self.params.assembly_errors is None else self.with_assembly_errors(None)

    def same_geometry(self, other: Robot) -> bool:
        """Whether ``other`` has exactly this robot's mechanism (geometry and every array)."""
        return (self.params.geometry == other.params.geometry
                and all(np.array_equal(getattr(self, n), getattr(other, n)) for n in
                        ("rail_xy", "hinge_local", "link_lengths", "rail_z_offset",
                         "u_joint_rotations")))

    def assembled_pose(self, sliders: np.ndarray, guess: np.ndarray,
                       legs: tuple[int, ...] = (1, 2, 3, 4, 5)) -> np.ndarray:
        """The pose this robot takes when five of its sliders are placed (its FK from them).

        How a robot with assembly errors settles when its sliders 1-5 are driven to the
        nominal model's references: the five sliders fix the pose, the sixth follows.

        Args:
            sliders: Positions of the sliders ``legs``, shape (5,) [m].
            guess: A nearby pose (the nominal one), shape (5,) [m, rad].
            legs: The five legs placed (1-based).

        Returns:
            The pose (5,) [m, rad].

        Raises:
            AssemblyError: No pose closes every leg: the message names the legs that cannot
                reach their hinges near ``guess`` and by how much, or the bound they leave.
        """
        guess = np.asarray(guess, dtype=float)
        try:
            return kin.forward_kinematics_legs(self, sliders, legs, guess)
        except (ConvergenceError, WorkspaceError) as exc:
            with np.errstate(invalid="ignore"):
                rep = kin.workspace_report(self, guess)
            reach = rep.reach_margin[0]
            need = self.params.geometry.min_reach_margin
            bad = tuple(int(i) + 1 for i in np.flatnonzero(reach <= need))
            if bad:
                what = ", ".join(f"leg {i} {reach[i - 1] * 1e3:.4g} mm" for i in bad)
                raise AssemblyError(f"the robot cannot be assembled near pose "
                                    f"{np.array2string(guess, precision=4)}: leg(s) "
                                    f"{list(bad)} cannot reach their hinges (reach margin "
                                    f"{what}, need > {need * 1e3:.4g} mm; {exc})",
                                    self.params.source, "assembly_errors", legs=bad,
                                    margin=float(np.min(reach))) from exc
            legs_bad = getattr(exc, "legs", ())
            raise AssemblyError(f"the robot cannot be assembled with sliders {list(legs)} at "
                                f"{np.array2string(np.asarray(sliders), precision=5)} m: {exc}",
                                self.params.source, "assembly_errors", legs=tuple(legs_bad),
                                margin=getattr(exc, "margin", None)) from exc

    # ------------------------------------------------------------------ inertias
    @property
    def platform_inertia(self) -> BodyInertia:
        """Moving platform: a uniform disc of radius r and the stated thickness."""
        m = self.params.inertia.platform_mass
        r = self.params.geometry.platform_radius
        t = self.params.geometry.platform_thickness
        ixx = m * (3 * r * r + t * t) / 12.0
        return BodyInertia(m, np.zeros(3), np.diag([ixx, ixx, m * r * r / 2.0]))

    @property
    def slider_inertia(self) -> BodyInertia:
        """Slider: a compact cube centred on the U-joint centre (it only translates)."""
        m = self.params.inertia.slider_mass
        a = self.params.inertia.slider_size
        return BodyInertia(m, np.zeros(3), np.eye(3) * m * a * a / 6.0)

    @property
    def link_inertia(self) -> BodyInertia:
        """Link: a rod along its local z from the U-joint (0) to the hinge (L), nominal length."""
        p = self.params
        return _rod(p.inertia.link_mass, p.geometry.link_length, 1.0, p.inertia.rod_axial_inertia)

    def leg_link_inertia(self, k: int) -> BodyInertia:
        """Link of leg ``k + 1`` (``k`` 0-based): the same rod at its actual length, same mass."""
        p = self.params
        return _rod(p.inertia.link_mass, float(self.link_lengths[k]), 1.0,
                    p.inertia.rod_axial_inertia)

    @property
    def middle_upper_inertia(self) -> BodyInertia:
        """Middle branch upper link: a rod from A7 along local -z, length l_u."""
        p = self.params
        return _rod(p.inertia.middle_upper_mass, p.geometry.middle_upper_length, -1.0,
                    p.inertia.rod_axial_inertia)

    @property
    def middle_lower_inertia(self) -> BodyInertia:
        """Middle branch lower link: a rod from B7 along local +z, length l_d."""
        p = self.params
        return _rod(p.inertia.middle_lower_mass, p.geometry.middle_lower_length, 1.0,
                    p.inertia.rod_axial_inertia)

    @property
    def cross_inertia(self) -> BodyInertia:
        """A U-joint cross (each of the eight): centred on its joint, the same about any axis."""
        p = self.params.inertia
        return BodyInertia(p.cross_mass, np.zeros(3), np.eye(3) * p.cross_inertia)

    @property
    def total_mass(self) -> float:
        """Total moving mass (platform, sliders, links, middle branch, crosses) in [kg]."""
        p = self.params.inertia
        return (p.platform_mass + 6 * (p.slider_mass + p.link_mass) + p.middle_upper_mass
                + p.middle_lower_mass + 8 * p.cross_mass)

    @property
    def home_pose(self) -> np.ndarray:
        """Home pose (x, y, z, alpha, beta) of shape (5,) [m, rad]."""
        return np.asarray(self.params.geometry.home_pose, dtype=float)

    # ------------------------------------------------------------------ kinematics
    def motion(self, pose: np.ndarray, vel: np.ndarray | None = None,
               acc: np.ndarray | None = None, check: bool = True) -> kin.PlatformMotion:
        """Full kinematics of a batch of states (:func:`~.kinematics.platform_motion`).

        Args:
            pose: Poses of shape (N, 5) [m, rad].
            vel: Task rates (N, 5) [m/s, rad/s], zeros when ``None``.
            acc: Task accelerations (N, 5) [m/s^2, rad/s^2], zeros when ``None``.
            check: Raise :class:`~pusupu.errors.WorkspaceError` for a pose outside the workspace.
        """
        if not check:
            return kin.platform_motion(self, pose, vel, acc)
        with np.errstate(invalid="ignore"):
            mot = kin.platform_motion(self, pose, vel, acc)
        kin.check_workspace(self, mot.pose, mot)
        return mot

    def inverse_kinematics(self, pose: np.ndarray) -> np.ndarray:
        """Slider positions l_i [m] of shape (N, 6) (or (6,)) for poses (N, 5) (or (5,))."""
        _, single = as_batch(pose, 5, "pose")
        s = self.motion(pose).sliders
        return s[0] if single else s

    def jacobian(self, pose: np.ndarray) -> np.ndarray:
        """J_H of shape (N, 6, 5) (or (6, 5)): slider rates [m/s] per task rate [m/s, rad/s]."""
        _, single = as_batch(pose, 5, "pose")
        J = self.motion(pose).jacobian
        return J[0] if single else J

    def jacobian_derivative_term(self, pose: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """The acceleration term dJ_H/dt qdot of shape (N, 6) [m/s^2] (slider acc. at zero acc.)."""
        _, single = as_batch(pose, 5, "pose")
        t = self.motion(pose, vel).sliders_ddot
        return t[0] if single else t

    def forward_kinematics(self, sliders: np.ndarray, guess: np.ndarray | None = None,
                           tol: float = 1e-12) -> np.ndarray:
        """Poses (N, 5) [m, rad] from slider positions (N, 6) [m] (Gauss-Newton)."""
        return kin.forward_kinematics(self, sliders, guess, tol)

    def workspace_report(self, pose: np.ndarray) -> kin.WorkspaceReport:
        """Margins and cond(J_H) of a batch of poses, without raising."""
        return kin.workspace_report(self, pose)

    def check_workspace(self, pose: np.ndarray) -> kin.WorkspaceReport:
        """Raise :class:`~pusupu.errors.WorkspaceError` naming the first invalid pose."""
        rep = kin.check_workspace(self, pose)
        assert rep is not None  # without a precomputed motion it always returns the report
        return rep

    def tree_state(self, pose: np.ndarray, vel: np.ndarray | None = None,
                   acc: np.ndarray | None = None,
                   check: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tree joint positions, rates and accelerations consistent with every loop closure.

        Args:
            pose: Poses (N, 5) [m, rad].
            vel: Task rates (N, 5) [m/s, rad/s] (zeros if ``None``).
            acc: Task accelerations (N, 5) [m/s^2, rad/s^2] (zeros if ``None``).
            check: Check the workspace first.

        Returns:
            (q, v, a), each of shape (N, 23), columns in :data:`TREE_JOINTS` order
            ([rad] for revolute joints, [m] for prismatic ones, and their derivatives).
        """
        mot = self.motion(pose, vel, acc, check=check)
        legs = kin.leg_joints(self, mot)
        out = []
        for mid, sl, lg in ((mot.middle.q, mot.sliders, legs.q), (mot.middle.v, mot.sliders_dot,
                            legs.v), (mot.middle.a, mot.sliders_ddot, legs.a)):
            per_leg = np.concatenate([sl[:, :, None], lg], axis=2).reshape(sl.shape[0], -1)
            out.append(np.concatenate([mid, per_leg], axis=1))
        return out[0], out[1], out[2]


def load_robot(path: str | Path | None = None) -> Robot:
    """Load a robot from a parameter TOML file (the shipped default when ``path`` is ``None``)."""
    return Robot.from_params(load_params(path))
