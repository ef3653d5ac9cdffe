r"""The antecedent part of a grid T-S model: normalisation, grid partition and stored rules.

A :class:`RuleBase` maps raw inputs to the firing strengths of its stored rules and to the
local coordinates its first-order consequents are written in. It holds no consequent
parameters, so one rule base serves all branch models fitted on the same poses.

Conventions (see ``docs/identification.md``):

* Inputs are normalised by the training range, :math:`u_k = (x_k - x_k^{\min}) /
  (x_k^{\max} - x_k^{\min}) \in [0, 1]`; inputs outside the range are clamped (with an
  :class:`ExtrapolationWarning`), inputs constant in training are dropped.
* A rule is a node :math:`j = (j_1, \dots, j_n)` of the grid of Eq. (35); it is stored only
  if it fired (nonzero strength) on at least one training sample. Its flat index is the
  C-order index of :math:`j` in the grid of the active inputs.
* Consequents use the rule's local coordinates :math:`\xi_k = (u_k - a_{j_k}) / b_k \in
  [-1, 1]` on the cells around the node (:math:`a, b` of Eq. (37)):
  :math:`y_r = p_{r0} + \sum_k p_{rk} \xi_k`. This is Eq. (38) re-parametrised per rule:
  the same function class, better conditioned than raw or globally normalised inputs, and
  :math:`p_{r0}` is the model output at the node.
* Strengths are normalised over the stored rules that fire, Eq. (39). On training data that
  is every rule that fires; elsewhere a never-trained rule is left out rather than given a
  zero consequent (which would pull the force towards 0 N).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..errors import InputError
from .exceptions import (
    ConstantInputWarning,
    ExtrapolationWarning,
    IdentificationError,
    UncoveredInputWarning,
)
from .membership import (
    cell_coordinates,
    check_partitions,
    check_tnorm,
    combine,
    corner_bits,
    corner_memberships,
)
from .presets import POSE_INPUT_NAMES, POSE_INPUT_UNITS
from .validation import as_matrix, real_array

#: A training range at most this fraction of max(1, |min|, |max|) counts as constant.
CONSTANT_INPUT_RTOL = 1e-12

#: Largest grid (prod K_i) given a dense rule-lookup table (int64 + float64: 16 bytes/node).
DENSE_LOOKUP_MAX = 1 << 20

#: Samples evaluated at once by the batch paths (bounds temporary memory).
CHUNK = 1024


#: Relative excursion beyond the training range below which clamping is not reported.
EXTRAPOLATION_TOLERANCE = 1e-6


def default_input_names(n: int) -> tuple[str, ...]:
    """Input names used when none are given: the pose names for n = 5, else x0, x1, ...

    Args:
        n: Number of inputs.

    Returns:
        Tuple of ``n`` names.
    """
    return POSE_INPUT_NAMES if n == len(POSE_INPUT_NAMES) else tuple(f"x{i}" for i in range(n))


def default_input_units(n: int) -> tuple[str, ...]:
    """Input units used when none are given: the pose units for n = 5, else empty strings.

    Args:
        n: Number of inputs.

    Returns:
        Tuple of ``n`` unit strings.
    """
    return POSE_INPUT_UNITS if n == len(POSE_INPUT_UNITS) else ("",) * n


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class RuleBase:
    """Normalisation ranges, grid partition and stored (fired) rules of a grid T-S model.

    Build it with :meth:`from_data`; the fields are what gets saved.

    Attributes:
        input_names: Names of the ``n`` inputs, e.g. ``("x", "y", "z", "alpha", "beta")``.
        input_units: Units of the inputs, e.g. ``("m", "m", "m", "rad", "rad")``.
        lower: Training minimum of each input, in input units, of shape (n,).
        upper: Training maximum of each input, in input units, of shape (n,).
        active: Whether each input is used (False: constant in training, dropped), (n,).
        partitions: Fuzzy sets ``K_i`` per input, as requested (also for dropped inputs).
        tnorm: ``"product"`` or ``"minimum"``, the AND of Eq. (38).
        rules: Sorted flat grid indices of the stored rules, int64 of shape (R,).
    """

    input_names: tuple[str, ...]
    input_units: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    active: np.ndarray
    partitions: tuple[int, ...]
    tnorm: str
    rules: np.ndarray
    _c: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = len(self.input_names)
        set_ = object.__setattr__
        set_(self, "input_names", tuple(str(s) for s in self.input_names))
        set_(self, "input_units", tuple(str(s) for s in self.input_units))
        set_(self, "partitions", check_partitions(self.partitions, n, self.input_names))
        check_tnorm(self.tnorm)
        set_(self, "lower", _readonly(np.asarray(self.lower, dtype=float)))
        set_(self, "upper", _readonly(np.asarray(self.upper, dtype=float)))
        set_(self, "active", _readonly(np.asarray(self.active, dtype=bool)))
        set_(self, "rules", _readonly(np.asarray(self.rules, dtype=np.int64)))
        for name in ("input_units", "lower", "upper", "active"):
            if len(getattr(self, name)) != n:
                raise IdentificationError(f"rule base field {name} has "
                                          f"{len(getattr(self, name))} entries, expected {n}")
        act = np.flatnonzero(self.active)
        if act.size == 0:
            raise IdentificationError("rule base has no active input")
        sizes = np.array(self.partitions, dtype=np.int64)[act]
        n_grid = int(np.prod(sizes))
        if self.rules.ndim != 1 or self.rules.size == 0 or np.any(np.diff(self.rules) <= 0) \
                or self.rules[0] < 0 or self.rules[-1] >= n_grid:
            raise IdentificationError("rule base 'rules' must be sorted, unique grid indices "
                                      f"in [0, {n_grid})")
        span = (self.upper - self.lower)[act]
        bits = corner_bits(act.size)
        strides = np.ones(act.size, dtype=np.int64)
        for i in range(act.size - 2, -1, -1):
            strides[i] = strides[i + 1] * sizes[i + 1]
        c: dict = {
            "act": act, "all_active": act.size == n, "sizes": sizes, "n_grid": n_grid,
            "lo": self.lower[act].copy(), "hi": self.upper[act].copy(), "inv": 1.0 / span,
            # Excursions below 1e-6 of an input's range (round-off, a simulated plant closed
            # to 1e-9 m) are clamped silently.
            "tol": EXTRAPOLATION_TOLERANCE * span,
            "km1": (sizes - 1).astype(float),
            "km2": sizes - 2, "strides": strides, "bits": bits,
            "bits_f": bits.astype(float), "corner_off": bits @ strides,
            "product": self.tnorm == "product", "one": np.ones(1),
            "bits_q": np.hstack([np.zeros((bits.shape[0], 1)), bits]),
        }
        if n_grid <= DENSE_LOOKUP_MAX:
            lookup = np.zeros(n_grid, dtype=np.int64)
            lookup[self.rules] = np.arange(self.rules.size)
            present = np.zeros(n_grid)
            present[self.rules] = 1.0
            c["lookup"], c["present"] = lookup, present
        set_(self, "_c", c)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_data(cls, inputs: np.ndarray, partitions: int | Sequence[int],
                  tnorm: str = "product", input_names: Sequence[str] | None = None,
                  input_units: Sequence[str] | None = None, stacklevel: int = 2) -> RuleBase:
        """Build the rule base of the training inputs: ranges, dropped inputs, fired rules.

        Args:
            inputs: Training inputs of shape (N, n), in input units.
            partitions: ``K`` for every input, or one ``K_i`` per input (each >= 2).
            tnorm: ``"product"`` or ``"minimum"``.
            input_names: Names of the inputs (default :func:`default_input_names`).
            input_units: Units of the inputs (default :func:`default_input_units`).
            stacklevel: Frame the warnings point at (2: the caller; wrappers add theirs).

        Returns:
            The rule base.

        Raises:
            InputError: If ``inputs`` has a bad shape, or non-finite, complex or non-numeric
                entries.
            IdentificationError: If a partition or the t-norm is invalid, or every input is
                constant.

        Warns:
            ConstantInputWarning: For each input constant in training (it is dropped).
        """
        x = real_array(inputs, "inputs")
        if x.ndim != 2:
            raise InputError(f"inputs must have shape (N, n), got {x.shape}")
        n = x.shape[1]
        names = tuple(input_names) if input_names is not None else default_input_names(n)
        units = tuple(input_units) if input_units is not None else default_input_units(n)
        if len(names) != n or len(units) != n:
            raise InputError(f"got {len(names)} input names and {len(units)} units for {n} "
                             "inputs")
        x = as_matrix(x, "inputs", n, names)
        parts = check_partitions(partitions, n, names)
        check_tnorm(tnorm)
        lower, upper = x.min(axis=0), x.max(axis=0)
        scale = np.maximum(1.0, np.maximum(np.abs(lower), np.abs(upper)))
        active = (upper - lower) > CONSTANT_INPUT_RTOL * scale
        for i in np.flatnonzero(~active):
            warnings.warn(
                f"input {names[i]!r} is constant ({lower[i]:.6g} {units[i]}".rstrip()
                + ") in the training data; it is dropped from the model and predict() "
                "ignores it", ConstantInputWarning, stacklevel=stacklevel)
        if not active.any():
            raise IdentificationError("every input is constant in the training data; "
                                      "there is nothing to identify")
        # Provisional rule base (one dummy rule): only its grid is used, to find what fires.
        full = cls(names, units, lower, upper, active, parts, tnorm, np.zeros(1, np.int64))
        fired = []
        for lo in range(0, x.shape[0], CHUNK):
            u = full._normalise(x[lo:lo + CHUNK], warn=False)
            idx, w = full._strengths(u)
            fired.append(np.unique(idx[w > 0.0]))
        return cls(names, units, lower, upper, active, parts, tnorm,
                   np.unique(np.concatenate(fired)))

    # ------------------------------------------------------------------ sizes
    @property
    def n_inputs(self) -> int:
        """Number of inputs ``n`` the model is called with (including dropped ones)."""
        return len(self.input_names)

    @property
    def n_active(self) -> int:
        """Number of inputs used by the rules."""
        return int(self._c["act"].size)

    @property
    def n_rules(self) -> int:
        """Number of stored rules ``R``."""
        return int(self.rules.size)

    @property
    def n_grid_rules(self) -> int:
        """Number of rules of the full grid, prod K_i over the active inputs."""
        return int(self._c["n_grid"])

    @property
    def n_consequents(self) -> int:
        """Consequent parameters per rule, ``n_active + 1``."""
        return self.n_active + 1

    @property
    def n_parameters(self) -> int:
        """Consequent parameters of one output, ``R * (n_active + 1)``."""
        return self.n_rules * self.n_consequents

    def rule_grid_indices(self) -> np.ndarray:
        """0-based fuzzy-set index of each stored rule on each active input.

        Returns:
            int64 array of shape (R, n_active).
        """
        if "grid_idx" not in self._c:
            self._c["grid_idx"] = np.stack(
                np.unravel_index(self.rules, tuple(self._c["sizes"])), axis=1)
        return self._c["grid_idx"]

    def rule_centres(self) -> np.ndarray:
        """Centre (grid node) of each stored rule, in input units.

        Returns:
            Array of shape (R, n_active), columns in the order of the active inputs.
        """
        c = self._c
        return c["lo"] + self.rule_grid_indices() / c["km1"] / c["inv"]

    def affine_consequents(self, coef: np.ndarray) -> np.ndarray:
        r"""Consequents under which the model equals a global affine function of u.

        With :math:`u_k = a_{j_k} + b_k \xi_k` on rule :math:`j`, the affine function
        :math:`c_0 + \sum_k c_k u_k` is :math:`p_{j0} = c_0 + \sum_k c_k a_{j_k}`,
        :math:`p_{jk} = c_k b_k` on every rule; as the strengths sum to 1 the model is then
        that function everywhere.

        Args:
            coef: Coefficients on the normalised active inputs, of shape (n_active + 1, m).

        Returns:
            Consequents of shape (R, n_active + 1, m).
        """
        km1 = self._c["km1"]
        a = self.rule_grid_indices() / km1  # (R, n_a) node positions a_j
        intercept = coef[0] + a @ coef[1:]  # (R, m)
        slopes = np.broadcast_to(coef[1:] / km1[:, None], (self.n_rules,) + coef[1:].shape)
        return np.concatenate([intercept[:, None, :], slopes], axis=1)

    def grid_spacing(self) -> np.ndarray:
        """Distance between neighbouring set centres, ``b_k`` in input units.

        Returns:
            Array of shape (n_active,).
        """
        return 1.0 / (self._c["inv"] * self._c["km1"])

    # ------------------------------------------------------------------ evaluation
    def _normalise(self, x: np.ndarray, warn: bool = True, stacklevel: int = 4) -> np.ndarray:
        c = self._c
        xa = x if c["all_active"] else x[:, c["act"]]
        u = (xa - c["lo"]) * c["inv"]
        if ((u < 0.0) | (u > 1.0)).any():
            # Compare raw values: the training maximum itself may map to 1 + eps.
            out = (xa < c["lo"] - c["tol"]) | (xa > c["hi"] + c["tol"])
            if warn and out.any():
                self._warn_extrapolation(xa, out, stacklevel + 1)
            u = np.clip(u, 0.0, 1.0)
        return u

    def _warn_extrapolation(self, xa: np.ndarray, out: np.ndarray, stacklevel: int) -> None:
        act = self._c["act"]
        parts = []
        for k in np.flatnonzero(out.any(axis=0)):
            i = act[k]
            below = np.maximum(self.lower[i] - xa[:, k], 0.0)
            above = np.maximum(xa[:, k] - self.upper[i], 0.0)
            excess = np.maximum(below, above)
            worst = int(np.argmax(excess))
            side = "below min" if below[worst] > 0 else "above max"
            bound = self.lower[i] if below[worst] > 0 else self.upper[i]
            unit = f" {self.input_units[i]}" if self.input_units[i] else ""
            parts.append(
                f"{self.input_names[i]!r} by up to {excess[worst]:.6g}{unit} ({side} "
                f"{bound:.6g}{unit} at sample {worst}; {int(out[:, k].sum())} of "
                f"{xa.shape[0]} samples)")
        warnings.warn("input outside the training range, clamped to it: " + "; ".join(parts),
                      ExtrapolationWarning, stacklevel=stacklevel)

    def _locate(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = self._c
        if "lookup" in c:
            return c["lookup"][idx], c["present"][idx]
        pos = np.minimum(np.searchsorted(self.rules, idx), self.rules.size - 1)
        return pos, (self.rules[pos] == idx).astype(float)

    def _strengths(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grid indices and raw strengths of the 2**n cell corners, (N, C) each."""
        c = self._c
        j0, t = cell_coordinates(u, c["sizes"])
        idx = (j0 @ c["strides"])[:, None] + c["corner_off"]
        return idx, combine(corner_memberships(t, c["bits"]), self.tnorm)

    def _firing(self, u: np.ndarray, stacklevel: int = 4
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stored positions (N, C), normalised strengths (N, C), local coords (N, C, n_a)."""
        c = self._c
        j0, t = cell_coordinates(u, c["sizes"])
        idx = (j0 @ c["strides"])[:, None] + c["corner_off"]
        pos, present = self._locate(idx)
        w = combine(corner_memberships(t, c["bits"]), self.tnorm) * present
        xi = t[:, None, :] - c["bits_f"]
        den = w.sum(axis=1)
        uncovered = np.flatnonzero(den <= 0.0)
        if uncovered.size:
            s = j0[uncovered] + t[uncovered]
            nearest = self._nearest_rule(s)
            w[uncovered] = 0.0
            w[uncovered, 0] = 1.0
            pos[uncovered, 0] = nearest
            xi[uncovered, 0] = s - self.rule_grid_indices()[nearest]
            den[uncovered] = 1.0
            warnings.warn(
                f"{uncovered.size} of {u.shape[0]} samples (first: sample {uncovered[0]}) "
                "fire no stored rule (their grid cell was never visited in training); the "
                "local linear model of the nearest stored rule was extrapolated",
                UncoveredInputWarning, stacklevel=stacklevel)
        return pos, w / den[:, None], xi

    def _nearest_rule(self, s: np.ndarray) -> np.ndarray:
        """Stored rule nearest to each point in grid units, s of shape (M, n_a)."""
        nodes = self.rule_grid_indices().astype(float)
        d2 = (s * s).sum(1)[:, None] - 2.0 * s @ nodes.T + (nodes * nodes).sum(1)
        return np.argmin(d2, axis=1)

    def validate(self, inputs: object) -> np.ndarray:
        """Check a batch of raw inputs.

        Args:
            inputs: Array-like of shape (N, n), in input units.

        Returns:
            The inputs as float64 of shape (N, n).

        Raises:
            InputError: On a bad shape, a non-finite entry (naming sample and input), or
                complex or non-numeric data.
        """
        return as_matrix(inputs, "inputs", self.n_inputs, self.input_names)

    def normalise(self, inputs: object) -> np.ndarray:
        """Normalised, clamped active inputs.

        Args:
            inputs: Raw inputs of shape (N, n), in input units.

        Returns:
            Array of shape (N, n_active) in [0, 1].

        Warns:
            ExtrapolationWarning: If an input is outside its training range.
        """
        return self._normalise(self.validate(inputs), stacklevel=3)

    def coverage(self, inputs: object) -> np.ndarray:
        """Share of each sample's firing strength that falls on stored rules.

        1 means every rule the sample fires was trained; below 1 the prediction is the
        renormalised blend of the trained rules around it; 0 means the sample is in a cell
        never visited in training.

        Args:
            inputs: Raw inputs of shape (N, n), in input units.

        Returns:
            Array of shape (N,) in [0, 1].
        """
        u = self.normalise(inputs)
        idx, w = self._strengths(u)
        _, present = self._locate(idx)
        return (w * present).sum(1) / w.sum(1)

    def regression_matrix(self, inputs: object) -> sp.csr_matrix:
        r"""The sparse regression matrix :math:`X` of Eq. (41).

        Row :math:`p` holds, for each stored rule :math:`r` the sample fires,
        :math:`g_r \cdot [1, \xi_1, \dots, \xi_n]` in columns :math:`r (n+1) \dots
        r (n+1) + n`; at most :math:`2^n (n+1)` nonzeros per row.

        Args:
            inputs: Raw inputs of shape (N, n), in input units.

        Returns:
            CSR matrix of shape (N, R * (n_active + 1)).
        """
        u = self.normalise(inputs)
        q = self.n_consequents
        blocks = []
        for lo in range(0, u.shape[0], CHUNK):
            pos, g, xi = self._firing(u[lo:lo + CHUNK], stacklevel=3)
            phi = g[..., None] * np.concatenate([np.ones(g.shape + (1,)), xi], axis=-1)
            cols = pos[..., None] * q + np.arange(q)
            rows = np.broadcast_to(np.arange(g.shape[0])[:, None, None], cols.shape)
            mask = np.broadcast_to((g > 0.0)[..., None], cols.shape)
            blocks.append(sp.csr_matrix((phi[mask], (rows[mask], cols[mask])),
                                        shape=(g.shape[0], self.n_rules * q)))
        return sp.vstack(blocks, format="csr") if len(blocks) > 1 else blocks[0]

    def evaluate(self, inputs: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Model outputs of a batch, Eq. (40), for given consequents.

        Args:
            inputs: Validated raw inputs of shape (N, n) (see :meth:`validate`).
            theta: Consequents of shape (R, n_active + 1) or (R, n_active + 1, m).

        Returns:
            Outputs of shape (N,) or (N, m).
        """
        out = np.empty((inputs.shape[0],) + theta.shape[2:])
        for lo in range(0, inputs.shape[0], CHUNK):
            u = self._normalise(inputs[lo:lo + CHUNK], stacklevel=4)
            pos, g, xi = self._firing(u, stacklevel=4)
            th = theta[pos]  # (N, C, q[, m])
            if theta.ndim == 2:
                yc = th[..., 0] + np.einsum("nck,nck->nc", xi, th[..., 1:])
                out[lo:lo + CHUNK] = np.einsum("nc,nc->n", g, yc)
            else:
                yc = th[:, :, 0, :] + np.einsum("nck,nckm->ncm", xi, th[:, :, 1:, :])
                out[lo:lo + CHUNK] = np.einsum("nc,ncm->nm", g, yc)
        return out

    def evaluate_one(self, x: np.ndarray, theta: np.ndarray) -> float | np.ndarray:
        """Model output of one sample: the allocation-light path of the control loop.

        Args:
            x: Validated raw input of shape (n,), float64 and finite.
            theta: Consequents of shape (R, n_active + 1) or (R, n_active + 1, m).

        Returns:
            A float, or an array of shape (m,) for stacked consequents.
        """
        c = self._c
        xa = x if c["all_active"] else x[c["act"]]
        u = (xa - c["lo"]) * c["inv"]
        if u.min() < 0.0 or u.max() > 1.0:
            # The training max may map to 1 + eps.
            out = (xa < c["lo"] - c["tol"]) | (xa > c["hi"] + c["tol"])
            if out.any():
                self._warn_extrapolation(xa[None], out[None], 4)
            u = np.clip(u, 0.0, 1.0)
        s = u * c["km1"]
        j0 = np.minimum(s.astype(np.int64), c["km2"])
        t = s - j0
        pos, present = self._locate(j0 @ c["strides"] + c["corner_off"])
        # Regressor [1, xi] of each corner in one subtraction: [1, t] - [0, bits]; the
        # memberships are then Eq. (37) in local coordinates, 1 - |xi|.
        phi = np.concatenate((c["one"], t)) - c["bits_q"]
        mem = 1.0 - np.abs(phi[:, 1:])
        w = (mem.prod(1) if c["product"] else mem.min(1)) * present
        den = w.sum()
        if den <= 0.0:  # cell never visited in training: rare, take the general path
            pos2, g2, xi2 = self._firing(u[None], stacklevel=4)
            th = theta[pos2[0]]
            if theta.ndim == 2:
                return float(g2[0] @ (th[:, 0] + (th[:, 1:] * xi2[0]).sum(1)))
            return g2[0] @ (th[:, 0, :] + np.einsum("ck,ckm->cm", xi2[0], th[:, 1:, :]))
        phi *= (w / den)[:, None]
        th = theta[pos]
        if theta.ndim == 2:
            return float(phi.ravel() @ th.ravel())
        return phi.ravel() @ th.reshape(-1, theta.shape[2])

    # ------------------------------------------------------------------ storage
    def to_arrays(self) -> dict[str, np.ndarray]:
        """Arrays that define the rule base (names, units and t-norm go in the metadata).

        Returns:
            Mapping of array names to arrays.
        """
        return {"lower": self.lower, "upper": self.upper, "active": self.active,
                "partitions": np.array(self.partitions, dtype=np.int64), "rules": self.rules}

    def to_metadata(self) -> dict:
        """JSON-serialisable part of the rule base.

        Returns:
            Mapping with the input names, units and t-norm.
        """
        return {"input_names": list(self.input_names), "input_units": list(self.input_units),
                "tnorm": self.tnorm}

    @classmethod
    def from_arrays(cls, arrays: dict, meta: dict) -> RuleBase:
        """Rebuild a rule base from :meth:`to_arrays` and :meth:`to_metadata` output.

        Args:
            arrays: Mapping with ``lower``, ``upper``, ``active``, ``partitions``, ``rules``.
            meta: Mapping with ``input_names``, ``input_units``, ``tnorm``.

        Returns:
            The rule base.
        """
        return cls(tuple(meta["input_names"]), tuple(meta["input_units"]), arrays["lower"],
                   arrays["upper"], arrays["active"],
                   tuple(int(k) for k in arrays["partitions"]), meta["tnorm"], arrays["rules"])
