r"""A T–S model in LPV form: pose premises, consequents linear in accelerations and rate products.

The rigid-body forces are :math:`F = M(q)\,\ddot q + C(q, \dot q)\,\dot q + g(q)`: for a fixed
pose, affine in the accelerations and quadratic in the rates. A pose-only T–S model cannot see
the first two terms (the physics floor of ``pusupu identify``'s default models). Here the rules
keep the paper's grid premises on the pose (Eqs. (35), (37), product t-norm) and each rule's
consequent is linear in

.. math:: \phi = [1,\ \xi_1..\xi_5,\ \ddot q_1..\ddot q_5,\ \dot q_i \dot q_k\ (i \le k)]

(26 features: the local pose coordinates of :mod:`.rule_base`, so a rule can follow the
static force's curvature; the accelerations; the 15 rate products), so the model is
:math:`\hat F = \sum_j g_j(q)\, \phi^T \theta_j`: an LPV model of the equation of motion whose
"scheduling" is the pose. The consequents are fitted by ridge least squares (the RLS limit,
docs/identification.md), one factorisation for the six outputs. Every rule of the grid is kept
(a coarse grid: K = 2 on five inputs is 32 rules, 832 parameters per output).
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass, field

import numpy as np

from .exceptions import IdentificationError
from .validation import as_matrix

#: Ridge weight of the LPV fit, relative to the mean diagonal of the Gram matrix [-].
LPV_RIDGE = 1e-7
_PAIRS = tuple(itertools.combinations_with_replacement(range(5), 2))


@functools.cache
def _centres(k: int) -> np.ndarray:
    """The k membership centres on [0, 1], read-only.

    Built once per k: the feedback role calls the model once a control period.
    """
    c = np.linspace(0.0, 1.0, k)
    c.flags.writeable = False
    return c


def _memberships(u: np.ndarray, k: int) -> np.ndarray:
    """Triangular memberships (N, k) of normalised inputs u (N,) in [0, 1], Eq. (37)."""
    return np.maximum(0.0, 1.0 - np.abs(u[:, None] - _centres(k)) * (k - 1))


@dataclass(frozen=True, eq=False)
class LPVFuzzyModel:
    """Grid T–S premises on the pose, consequents linear in accelerations and rate products.

    Attributes:
        partitions: Fuzzy sets per pose input (5,).
        lo: Training minimum of each pose input (5,) [m, rad].
        hi: Training maximum (5,) [m, rad].
        vel_scale: Scale of each rate (5,) [m/s, rad/s] (training RMS).
        acc_scale: Scale of each acceleration (5,) [m/s^2, rad/s^2].
        theta: Consequents of shape (rules * 26, m) [output units].
        n_samples: Training samples.
    """

    partitions: tuple[int, ...]
    lo: np.ndarray = field(repr=False)
    hi: np.ndarray = field(repr=False)
    vel_scale: np.ndarray = field(repr=False)
    acc_scale: np.ndarray = field(repr=False)
    theta: np.ndarray = field(repr=False)
    n_samples: int

    @property
    def n_rules(self) -> int:
        """Rules of the grid."""
        return int(np.prod(self.partitions))

    @property
    def n_parameters(self) -> int:
        """Consequent parameters per output."""
        return int(self.theta.shape[0])

    def _design(self, pose: np.ndarray, vel: np.ndarray, acc: np.ndarray) -> np.ndarray:
        u = np.clip((pose - self.lo) / (self.hi - self.lo), 0.0, 1.0)
        g = np.ones((pose.shape[0], 1))
        for k, K in enumerate(self.partitions):
            g = (g[:, :, None] * _memberships(u[:, k], K)[:, None, :]).reshape(pose.shape[0], -1)
        v = vel / self.vel_scale
        phi = np.concatenate([np.ones((pose.shape[0], 1)), 2.0 * u - 1.0, acc / self.acc_scale,
                              np.stack([v[:, i] * v[:, k] for i, k in _PAIRS], axis=1)], axis=1)
        return (g[:, :, None] * phi[:, None, :]).reshape(pose.shape[0], -1)

    @classmethod
    def fit(cls, pose: object, vel: object, acc: object, outputs: object,
            partitions: int | tuple[int, ...] = 2) -> LPVFuzzyModel:
        """Ridge least squares of the outputs (N, m) on the states (each (N, 5)).

        Raises:
            InputError: Bad shapes or non-finite data.
            IdentificationError: A K < 2, a constant pose input, or fewer samples than
                parameters.
        """
        q = as_matrix(pose, "poses", 5)
        qd = as_matrix(vel, "rates", 5)
        qdd = as_matrix(acc, "accelerations", 5)
        y = as_matrix(outputs, "outputs")
        parts = (partitions,) * 5 if isinstance(partitions, int) else tuple(partitions)
        if len(parts) != 5 or min(parts) < 2:
            raise IdentificationError(f"LPV T–S: five partitions >= 2 expected, got {parts}")
        lo, hi = q.min(axis=0), q.max(axis=0)
        if np.any(hi - lo <= 0):
            raise IdentificationError(f"LPV T–S: pose input {int(np.argmin(hi - lo))} is "
                                      f"constant; the data must move every coordinate")
        vs = np.sqrt(np.mean(qd ** 2, axis=0))
        acs = np.sqrt(np.mean(qdd ** 2, axis=0))
        model = cls(tuple(int(k) for k in parts), lo, hi, np.where(vs > 0, vs, 1.0),
                    np.where(acs > 0, acs, 1.0), np.zeros((0, y.shape[1])), q.shape[0])
        X = model._design(q, qd, qdd)
        if X.shape[0] < X.shape[1]:
            raise IdentificationError(f"LPV T–S: {X.shape[0]} samples for {X.shape[1]} "
                                      f"parameters per output; use more data or K = 2")
        A = X.T @ X
        A[np.diag_indices_from(A)] += LPV_RIDGE * np.trace(A) / A.shape[0]
        theta = np.linalg.solve(A, X.T @ y)
        return cls(model.partitions, lo, hi, model.vel_scale, model.acc_scale, theta,
                   q.shape[0])

    def predict(self, pose: object, vel: object, acc: object) -> np.ndarray:
        """Outputs (N, m) at the states (each (N, 5)); poses outside the range are clamped."""
        q = as_matrix(pose, "poses", 5)
        return self._design(q, as_matrix(vel, "rates", 5),
                            as_matrix(acc, "accelerations", 5)) @ self.theta
