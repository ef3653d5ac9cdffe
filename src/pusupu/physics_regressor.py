r"""The robot's physics regressor: Kane's generalised forces are linear in the parameters.

Kane's equation (31) reads :math:`J_H^T F = Q(q, \dot q, \ddot q; \theta)` with Q linear in
every mass, inertia and friction coefficient :math:`\theta` (gravity multiplies the masses; no
term is free of a parameter). So :math:`J_H^T F = Y(q, \dot q, \ddot q)\,\theta`, and a column
of Y is the Kane right-hand side with that parameter 1 and every other 0 (computed here by the
Kane model with its constants set so, the compiled one by default or the numpy one, not by a
second hand-written derivation; the column sum with the nominal values equals the Kane model's
own F', tested).

What is fitted is the generalised force :math:`J_H^T F` (5 per sample): the redundant robot's
internal force along n (the null vector of :math:`J_H^T`) cancels there, so the fit does not
depend on the controller's preload history.

Base parameters: the columns are scaled to unit norm and a QR factorisation with column
pivoting orders them; columns whose pivot falls below :data:`BASE_RTOL` of the largest are not
identifiable from the data (or are combinations of others) and stay at their nominal (prior)
values, subtracted from the target. The rest are estimated by weighted least squares, each of
the five generalised-force rows weighted by the inverse of its residual variance (two passes),
with each estimate's standard error :math:`\sqrt{\mathrm{diag}\,\hat\sigma^2 (Y^T W Y)^{-1}}`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .description.robot import Robot
from .dynamics.kane import ENGINES, KaneModel
from .errors import InputError
from .identification.exceptions import IdentificationError

#: The dynamic parameters, in column order, with their units.
PARAMETER_UNITS = {
    "platform_mass": "kg",
    "platform_Ixx": "kg m^2", "platform_Iyy": "kg m^2", "platform_Izz": "kg m^2",
    "platform_Ixy": "kg m^2", "platform_Ixz": "kg m^2", "platform_Iyz": "kg m^2",
    "slider_mass": "kg",
    "cross_mass": "kg",
    "cross_inertia": "kg m^2",
    "link_mass": "kg",
    "link_inertia": "kg m^2",
    "link_axial_inertia": "kg m^2",
    "middle_upper_mass": "kg",
    "middle_lower_mass": "kg",
    "middle_inertia": "kg m^2",
    "middle_axial_inertia": "kg m^2",
    "reflected_mass": "kg",
    "friction_viscous": "N s/m",
    "friction_coulomb": "N",
}
#: Parameter names in column order.
PARAMETER_NAMES = tuple(PARAMETER_UNITS)
#: The parameters fitted by default. The rest (link, cross and middle-branch masses and
#: inertias) stay at their nominal values: over the robot's small box their gravity columns are
#: nearly collinear with the platform mass's (only a sum is identifiable; measured on a 10 s
#: log, fitting them all gave a platform mass of -20 kg, cond 2.7e5, against 35.89 kg with
#: this set, cond 223), and a plant change (a tool, wear, friction) moves these ones.
DEFAULT_FIT = ("platform_mass", "platform_Ixx", "platform_Iyy", "platform_Izz", "slider_mass",
               "reflected_mass", "friction_viscous", "friction_coulomb")
#: Relative pivot below which a (unit-norm) regressor column is not identifiable.
BASE_RTOL = 1e-6
#: Velocity scale of the regressor's smoothed Coulomb column, tanh(v / scale) [m/s] (the
#: plant's default ``friction_speed``).
COULOMB_SPEED = 1e-3
_IJ = {"platform_Ixx": (0, 0), "platform_Iyy": (1, 1), "platform_Izz": (2, 2),
       "platform_Ixy": (0, 1), "platform_Ixz": (0, 2), "platform_Iyz": (1, 2)}


def nominal_parameters(robot: Robot) -> np.ndarray:
    """The robot's own parameter values in :data:`PARAMETER_NAMES` order (friction 0)."""
    p = robot.params.inertia
    i_d = robot.platform_inertia.inertia
    values = {
        "platform_mass": p.platform_mass,
        **{k: i_d[i, j] for k, (i, j) in _IJ.items()},
        "slider_mass": p.slider_mass,
        "cross_mass": robot.cross_inertia.mass,
        "cross_inertia": robot.cross_inertia.inertia[0, 0],
        "link_mass": p.link_mass,
        "link_inertia": float(np.mean([robot.leg_link_inertia(k).inertia[0, 0]
                                       for k in range(6)])),
        "link_axial_inertia": robot.link_inertia.inertia[2, 2],
        "middle_upper_mass": p.middle_upper_mass,
        "middle_lower_mass": p.middle_lower_mass,
        "middle_inertia": (robot.middle_upper_inertia.inertia[0, 0]
                           + robot.middle_lower_inertia.inertia[0, 0]),
        "middle_axial_inertia": (robot.middle_upper_inertia.inertia[2, 2]
                                 + robot.middle_lower_inertia.inertia[2, 2]),
        "reflected_mass": 0.0, "friction_viscous": 0.0, "friction_coulomb": 0.0,
    }
    return np.array([float(values[k]) for k in PARAMETER_NAMES])


#: The Kane model's constant set by each parameter (the platform inertia's six and
#: ``link_inertia``, an array, are set apart).
_ATTR = {"platform_mass": "_m_d", "slider_mass": "_m_h", "cross_mass": "_m_c",
         "cross_inertia": "_i_c", "link_mass": "_m_l", "link_axial_inertia": "_ia_l",
         "middle_upper_mass": "_m_zu", "middle_lower_mass": "_m_zl",
         "middle_inertia": "_i_zu", "middle_axial_inertia": "_ia_z"}
#: The parameters the Kane model's constants hold (the last three act on the sliders).
KANE_PARAMETERS = PARAMETER_NAMES[:-3]


class _UnitKane(KaneModel):
    """The Kane model with its dynamic constants set from parameter values (one 1: a column)."""

    def __init__(self, robot: Robot):
        super().__init__(robot, engine="numpy")

    def only(self, name: str) -> _UnitKane:
        """Every constant zero but ``name``'s, 1 (the numpy model)."""
        return self.set({name: 1.0})

    def set(self, values: dict[str, float]) -> _UnitKane:
        """Every constant zero but those of ``values`` (names of :data:`KANE_PARAMETERS`)."""
        z = 0.0
        self._m_d = self._m_h = self._m_l = self._ia_l = z
        self._m_zu = self._m_zl = self._i_zu = self._i_zl = self._ia_z = self._m_c = z
        self._i_c = z
        self._I_d = np.zeros((3, 3))
        self._i_l = np.zeros(6)
        for name, v in values.items():
            if name in _IJ:
                i, j = _IJ[name]
                self._I_d[i, j] = self._I_d[j, i] = v
            elif name == "link_inertia":
                self._i_l = np.full(6, v)
            else:
                setattr(self, _ATTR[name], v)
        self._core = None
        return self

    def compiled(self) -> _UnitKane:
        """The compiled model with the constants as set (:meth:`inverse_dynamics` runs it)."""
        self._core = self._compiled()
        return self


def kane_regressor(robot: Robot, pose: np.ndarray, vel: np.ndarray,
                   acc: np.ndarray, engine: str = "core") -> tuple[np.ndarray, np.ndarray]:
    r"""The regressor Y (N, 5, p) and G = J_H^T (N, 5, 6) of a batch of states.

    :math:`J_H^T F = Y \theta` for the slider forces F (N, 6) of a robot whose parameters are
    :math:`\theta` in :data:`PARAMETER_NAMES` order; ``reflected_mass`` acts on the slider
    accelerations only (a rotor's inertia seen through the screw), the friction columns are
    :math:`J_H^T \dot s` and :math:`J_H^T \tanh(\dot s / v_s)`.

    Args:
        robot: The model robot (its geometry; its masses are not used).
        pose: Poses (N, 5) [m, rad].
        vel: Task rates (N, 5) [m/s, rad/s].
        acc: Task accelerations (N, 5) [m/s^2, rad/s^2].
        engine: ``"core"``: each column from the compiled Kane model built with the unit
            constants (one C++ loop per column, ~20x faster); ``"numpy"``: from the numpy
            model. The same numbers to round-off (``tests/test_measured_identification.py``).

    Returns:
        (Y, G).

    Raises:
        InputError: An unknown ``engine``.
        WorkspaceError: A state outside the workspace (checked once, on the nominal model).
    """
    if engine not in ENGINES:
        raise InputError(f"kane_regressor engine: expected one of {ENGINES}, got {engine!r}")
    unit = _UnitKane(robot)
    cols = []
    if engine == "numpy":
        G = mot = None
        for name in KANE_PARAMETERS:
            G, rhs, mot = unit.only(name).generalized_forces(pose, vel, acc)
            cols.append(rhs)
        assert G is not None and mot is not None
        s_dot, s_ddot = mot.sliders_dot, mot.sliders_ddot
    else:
        nominal = KaneModel(robot)
        G = nominal.inverse_dynamics(pose, vel, acc).G  # the workspace check, once
        q, qd, qdd = (np.ascontiguousarray(x, dtype=float).reshape(-1, 5)
                      for x in (pose, vel, acc))
        for name in KANE_PARAMETERS:
            cols.append(unit.only(name)._compiled().inverse_dynamics(q, qd, qdd)[1])
        _, s_dot, s_ddot = nominal.slider_motion(q, qd, qdd)
    for s in (s_ddot, s_dot, np.tanh(s_dot / COULOMB_SPEED)):
        cols.append(np.einsum("nij,nj->ni", G, s))
    return np.stack(cols, axis=2), G


def parameter_forces(robot: Robot, theta: np.ndarray, pose: np.ndarray, vel: np.ndarray,
                     acc: np.ndarray) -> np.ndarray:
    r"""Minimum-norm slider forces (N, 6) [N] of a robot whose parameters are ``theta``.

    :math:`F = G^T (G G^T)^{-1} Y \theta` with :math:`G = J_H^T`: the forces of
    :math:`J_H^T F = Y \theta` with no component along n. :math:`Y \theta` is computed as
    Kane's right-hand side with the constants ``theta`` (it is linear in them), one compiled
    evaluation, plus the slider terms (reflected mass, friction) through G: the same as
    :func:`kane_regressor`'s columns times ``theta``, to round-off (tested).

    Args:
        robot: The robot (its geometry; its masses are not used).
        theta: Parameters (p,) in :data:`PARAMETER_NAMES` order (units of
            :data:`PARAMETER_UNITS`).
        pose: Poses (N, 5) [m, rad].
        vel: Task rates (N, 5) [m/s, rad/s].
        acc: Task accelerations (N, 5) [m/s^2, rad/s^2].

    Raises:
        InputError: ``theta`` is not of shape (p,) or not finite.
        WorkspaceError: A state outside the workspace.
    """
    th = np.asarray(theta, dtype=float)
    if th.shape != (len(PARAMETER_NAMES),) or not np.all(np.isfinite(th)):
        raise InputError(f"theta: expected {len(PARAMETER_NAMES)} finite values in "
                         f"PARAMETER_NAMES order, got shape {th.shape}")
    kane = _UnitKane(robot).set(dict(zip(KANE_PARAMETERS, th[:-3], strict=True))).compiled()
    res = kane.inverse_dynamics(pose, vel, acc)
    G = res.G
    _, s_dot, s_ddot = kane.slider_motion(pose, vel, acc)
    f = th[-3] * s_ddot + th[-2] * s_dot + th[-1] * np.tanh(s_dot / COULOMB_SPEED)
    Q = res.rhs + np.einsum("nij,nj->ni", G, f)
    lam = np.linalg.solve(G @ np.swapaxes(G, 1, 2), Q[..., None])[..., 0]
    return np.einsum("nji,nj->ni", G, lam)


@dataclass(frozen=True)
class ParameterEstimate:
    """One estimated dynamic parameter.

    Attributes:
        name: Its name (:data:`PARAMETER_NAMES`).
        unit: Its unit.
        value: The estimate (or the nominal value when not identifiable).
        std_error: Standard error of the estimate (NaN when not identified).
        nominal: The model robot's value.
        identified: Whether the data determine it (a base parameter).
    """

    name: str
    unit: str
    value: float
    std_error: float
    nominal: float
    identified: bool

    def to_dict(self) -> dict:
        """JSON-friendly dict."""
        return {"value": self.value, "std_error": self.std_error, "unit": self.unit,
                "nominal": self.nominal, "identified": self.identified}


@dataclass(frozen=True, eq=False)
class PhysicsModel:
    r"""Kane's model with parameters fitted by weighted least squares on :math:`J_H^T F`.

    Attributes:
        robot: The model robot (geometry).
        theta: All parameters (p,) in :data:`PARAMETER_NAMES` order (the unidentified at their
            nominal values).
        identified: Mask (p,) of the base parameters estimated from the data.
        std_error: Standard errors (p,) (NaN where not identified).
        row_weights: Weight of each generalised-force row (5,) (inverse residual variance).
        condition_number: Condition number of the column-scaled regressor of the base set.
        n_samples: Training samples.
    """

    robot: Robot = field(repr=False)
    theta: np.ndarray = field(repr=False)
    identified: np.ndarray = field(repr=False)
    std_error: np.ndarray = field(repr=False)
    row_weights: np.ndarray = field(repr=False)
    condition_number: float
    n_samples: int

    @classmethod
    def fit(cls, robot: Robot, pose: np.ndarray, vel: np.ndarray, acc: np.ndarray,
            forces: np.ndarray, fit: tuple[str, ...] | None = None) -> PhysicsModel:
        """Fit the base parameters on measured slider forces (N, 6) [N] at the states.

        Args:
            robot: The model robot (geometry and nominal values).
            pose: Poses (N, 5) [m, rad].
            vel: Task rates (N, 5) [m/s, rad/s].
            acc: Task accelerations (N, 5) [m/s^2, rad/s^2].
            forces: Slider forces (N, 6) [N] (any internal component cancels).
            fit: Parameters to try (default :data:`DEFAULT_FIT`; ``PARAMETER_NAMES`` for
                all); the others stay nominal.

        Raises:
            IdentificationError: Fewer samples than parameters, or nothing identifiable.
        """
        Y, G = kane_regressor(robot, pose, vel, acc)
        target = np.einsum("nij,nj->ni", G, np.asarray(forces, dtype=float))
        nominal = nominal_parameters(robot)
        N = Y.shape[0]
        fit = DEFAULT_FIT if fit is None else tuple(fit)
        try_mask = np.array([n in fit for n in PARAMETER_NAMES])
        if unknown := set(fit) - set(PARAMETER_NAMES):
            raise IdentificationError(f"physics fit: unknown parameters {sorted(unknown)}; "
                                      f"known: {', '.join(PARAMETER_NAMES)}")
        A = Y.reshape(N * 5, -1)
        b = target.reshape(-1)
        cand = np.flatnonzero(try_mask)
        if A.shape[0] < cand.size:
            raise IdentificationError(f"physics fit: {N} samples give {A.shape[0]} equations "
                                      f"for {cand.size} parameters")
        norms = np.linalg.norm(A[:, cand], axis=0)
        live = norms > 0
        cand, norms = cand[live], norms[live]
        _, R, piv = scipy.linalg.qr(A[:, cand] / norms, mode="economic", pivoting=True)
        d = np.abs(np.diag(R))
        if d.size == 0 or d[0] == 0:
            raise IdentificationError("physics fit: no parameter is excited by the data")
        base = np.sort(cand[piv[d > BASE_RTOL * d[0]]])
        fixed = np.setdiff1d(np.arange(len(PARAMETER_NAMES)), base)
        rhs = b - A[:, fixed] @ nominal[fixed]
        Ab = A[:, base]
        scale = np.linalg.norm(Ab, axis=0)
        w = np.ones(5)
        for _ in range(2):  # weighted LS: each generalised-force row by its residual variance
            sw = np.tile(np.sqrt(w), N)
            sol, *_ = np.linalg.lstsq(Ab * sw[:, None] / scale, rhs * sw, rcond=None)
            est = sol / scale
            res = (rhs - Ab @ est).reshape(N, 5)
            var = np.maximum(res.var(axis=0), 1e-30 * max(1.0, float(np.mean(rhs ** 2))))
            w = 1.0 / var
        sw = np.tile(np.sqrt(w), N)
        Aw = Ab * sw[:, None] / scale
        dof = max(1, Aw.shape[0] - base.size)
        sigma2 = float(np.sum(((rhs - Ab @ est) * sw) ** 2)) / dof
        cov = sigma2 * np.linalg.pinv(Aw.T @ Aw) / np.outer(scale, scale)
        theta = nominal.copy()
        theta[base] = est
        se = np.full(len(PARAMETER_NAMES), np.nan)
        se[base] = np.sqrt(np.maximum(np.diag(cov), 0.0))
        sv = np.linalg.svd(Aw, compute_uv=False)
        ident = np.zeros(len(PARAMETER_NAMES), bool)
        ident[base] = True
        return cls(robot=robot, theta=theta, identified=ident, std_error=se, row_weights=w,
                   condition_number=float(sv[0] / sv[-1]), n_samples=N)

    def generalized_forces(self, pose: np.ndarray, vel: np.ndarray,
                           acc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted J_H^T F (N, 5) and G = J_H^T (N, 5, 6) at the states."""
        Y, G = kane_regressor(self.robot, pose, vel, acc)
        return Y @ self.theta, G

    def predict(self, pose: np.ndarray, vel: np.ndarray, acc: np.ndarray) -> np.ndarray:
        """Minimum-norm slider forces (N, 6) [N]: no internal component along n."""
        return parameter_forces(self.robot, self.theta, pose, vel, acc)

    def estimates(self) -> dict[str, ParameterEstimate]:
        """Every parameter by name, with its standard error and nominal value."""
        nominal = nominal_parameters(self.robot)
        return {n: ParameterEstimate(n, PARAMETER_UNITS[n], float(self.theta[i]),
                                     float(self.std_error[i]), float(nominal[i]),
                                     bool(self.identified[i]))
                for i, n in enumerate(PARAMETER_NAMES)}

    def to_dict(self) -> dict:
        """JSON-friendly dict: the estimates by name, the base set, the conditioning."""
        return {"parameters": {n: e.to_dict() for n, e in self.estimates().items()},
                "base_parameters": [n for n, k in zip(PARAMETER_NAMES, self.identified,
                                                      strict=True) if k],
                "condition_number": self.condition_number, "samples": self.n_samples,
                "row_weights": self.row_weights.tolist()}


@dataclass(frozen=True)
class ParameterTrack:
    r"""Recursive least squares with a forgetting factor on the physics regressor.

    Attributes:
        t: Sample times (N,) [s] (or sample indices when the data had none).
        names: The tracked parameters.
        theta: Their estimates after each sample (N, k).
        forgetting: The forgetting factor :math:`\mu` (memory about 1 / (1 - mu) samples).
    """

    t: np.ndarray = field(repr=False)
    names: tuple[str, ...]
    theta: np.ndarray = field(repr=False)
    forgetting: float

    def final(self) -> dict[str, float]:
        """The last estimate of each parameter."""
        return {n: float(v) for n, v in zip(self.names, self.theta[-1], strict=True)}


def track_parameters(robot: Robot, pose: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                     forces: np.ndarray, forgetting: float = 0.995,
                     fit: tuple[str, ...] = DEFAULT_FIT, t: np.ndarray | None = None,
                     p0: float = 1e4) -> ParameterTrack:
    r"""Track the parameters of a drifting plant by RLS with a forgetting factor.

    Each sample contributes its five generalised-force rows at once:
    :math:`K = P A^T (\mu I + A P A^T)^{-1}`, :math:`\theta \leftarrow \theta + K (b - A
    \theta)`, :math:`P \leftarrow (P - K A P) / \mu`, started at the nominal values with
    :math:`P_0 = p_0 I` on columns scaled to unit RMS over the data (the scaling is the only
    non-causal step; the paper's Eqs. (43)-(44) with :math:`\mu = 1`). The parameters not in
    ``fit`` stay at their nominal values.

    Args:
        robot: The model robot.
        pose: Poses (N, 5) [m, rad].
        vel: Task rates (N, 5) [m/s, rad/s].
        acc: Task accelerations (N, 5) [m/s^2, rad/s^2].
        forces: Slider forces (N, 6) [N].
        forgetting: mu in (0, 1].
        fit: The tracked parameters.
        t: Sample times (N,) [s], for the result only.
        p0: Initial covariance scale [-] (on unit-RMS columns).

    Raises:
        IdentificationError: mu outside (0, 1] or an unknown parameter.
    """
    if not 0.0 < forgetting <= 1.0:
        raise IdentificationError(f"RLS forgetting factor must be in (0, 1], got {forgetting}")
    if unknown := set(fit) - set(PARAMETER_NAMES):
        raise IdentificationError(f"RLS: unknown parameters {sorted(unknown)}")
    Y, G = kane_regressor(robot, pose, vel, acc)
    b = np.einsum("nij,nj->ni", G, np.asarray(forces, dtype=float))
    nominal = nominal_parameters(robot)
    idx = np.array([PARAMETER_NAMES.index(n) for n in fit])
    fixed = np.setdiff1d(np.arange(len(PARAMETER_NAMES)), idx)
    b = b - Y[:, :, fixed] @ nominal[fixed]
    A = Y[:, :, idx]
    scale = np.sqrt(np.mean(A ** 2, axis=(0, 1)))
    scale = np.where(scale > 0, scale, 1.0)
    A = A / scale
    rows = np.sqrt(np.mean(b ** 2, axis=0))  # each generalised force on a unit scale
    rows = np.where(rows > 0, rows, 1.0)
    A, b = A / rows[:, None], b / rows
    th = nominal[idx] * scale
    P = p0 * np.eye(idx.size)
    out = np.empty((A.shape[0], idx.size))
    eye5 = np.eye(5)
    for k in range(A.shape[0]):
        a = A[k]
        PA = P @ a.T
        K = PA @ np.linalg.inv(forgetting * eye5 + a @ PA)
        th = th + K @ (b[k] - a @ th)
        P = (P - K @ PA.T) / forgetting
        out[k] = th / scale
    return ParameterTrack(t=np.arange(A.shape[0], dtype=float) if t is None else np.asarray(t),
                          names=tuple(fit), theta=out, forgetting=forgetting)
