r"""Metrics of a closed-loop run (paper Eq. (48), Table 1, Figs. 11-14).

* Force error per branch, E_i: the mean over the recorded samples of
  :math:`|F_{actual,i}(t_k) - F_{theory,i}(t_k)|` [N]. The paper calls it "the average value of
  the 1-norm of the force error"; the 1-norm of the error signal divided by its number of
  samples is exactly this mean absolute error (samples every 5 ms over 7 s, as the paper's
  1400-sample data).
* Improvement, Eq. (48): :math:`Q_P = |E_T - E_P| / |E_P|`, E_T for the fuzzy-PI controller and
  E_P for the traditional force-feedback PI. Q_P is unsigned in the paper; we also report the
  signed ratio :math:`(E_P - E_T)/E_P` (positive when fuzzy-PI is better), since an unsigned
  "improvement" cannot say which controller won.
* Internal force: the component of the actual forces along the unit internal-force direction n
  of the desired path, :math:`n^T F_{actual}` [N] (zero for the theoretical min-norm forces).
* Error decomposition (:mod:`pusupu.simulation.decomposition`): E_internal_i =
  mean |n_i (n^T e)|, the part of the error along n (it changes no motion), and E_common_i =
  mean |e_i - n_i (n^T e)|, the rest (the part the platform feels) [N]; the two parts add back
  to e at every sample.
* Position error: slider position minus its inverse-kinematics reference, branches 1-5 [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..validation import check_finite
from .decomposition import error_parts, parity_fit
from .result import SimulationResult
from .signature import ErrorSignature, error_signature

#: Paper Table 1 (N and %).
PAPER_TABLE1 = {
    "E_T": (24.70, 13.21, 24.62, 13.64, 24.83, 12.68),
    "E_P": (45.60, 46.54, 43.97, 46.49, 41.75, 43.41),
    "Q_P": (45.83, 71.62, 44.01, 70.66, 40.53, 70.79),
}


@dataclass(frozen=True)
class RunMetrics:
    """Scalar summary of one run.

    Attributes:
        E: Mean absolute force error per branch (6,) [N].
        max_force_error: Largest |F_actual - F_theory| per branch (6,) [N].
        peak_internal_force: Largest |n^T F_actual| [N].
        internal_force_rms: RMS of n^T F_actual over the recorded samples [N].
        peak_force: Largest |F_actual| over all branches [N].
        max_position_error: Largest slider position error of branches 1-5 [m].
        rms_position_error: RMS slider position error of branches 1-5 [m].
        max_pose_error: Largest platform pose error (|dx|, |dy|, |dz| [m], |dalpha|,
            |dbeta| [rad]) (5,).
        max_closure_residual: Largest loop-closure gap [m].
        wall_s: Wall time [s].
        realtime_factor: Simulated over wall time [-] (inf, null in JSON, if the wall time
            was 0).
        completed: Whether the run reached its end.
        E_internal: Mean |n_i (n^T e)| per branch (6,) [N]: the error along n.
        E_common: Mean |e_i - n_i (n^T e)| per branch (6,) [N]: the rest.
        internal_force_error: Mean |n^T e| [N]: the internal-force error.
    """

    E: np.ndarray
    max_force_error: np.ndarray
    peak_internal_force: float
    internal_force_rms: float
    peak_force: float
    max_position_error: float
    rms_position_error: float
    max_pose_error: np.ndarray
    max_closure_residual: float
    wall_s: float
    realtime_factor: float
    completed: bool
    E_internal: np.ndarray
    E_common: np.ndarray
    internal_force_error: float

    def to_dict(self) -> dict:
        """JSON-friendly dict with the keys the CLI prints."""
        return {
            "E": self.E.tolist(),
            "max_force_error_N": self.max_force_error.tolist(),
            "peak_internal_force_N": self.peak_internal_force,
            "internal_force_peak_N": self.peak_internal_force,
            "internal_force_rms_N": self.internal_force_rms,
            "peak_force_N": self.peak_force,
            "max_position_error_m": self.max_position_error,
            "rms_position_error_m": self.rms_position_error,
            "max_pose_error": self.max_pose_error.tolist(),
            "max_closure_residual_m": self.max_closure_residual,
            "wall_s": self.wall_s,
            "realtime_factor": self.realtime_factor,
            "completed": self.completed,
            "E_internal_N": self.E_internal.tolist(),
            "E_common_N": self.E_common.tolist(),
            "internal_force_error_N": self.internal_force_error,
        }


def force_error(result: SimulationResult) -> np.ndarray:
    """E per branch, shape (6,) [N]: mean over samples of |F_actual - F_theory|."""
    return np.mean(np.abs(result.forces_actual - result.forces_theory), axis=0)


def internal_force(result: SimulationResult) -> np.ndarray:
    """Internal-force component n^T F_actual at each sample, shape (M,) [N]."""
    return np.einsum("mk,mk->m", result.forces_actual, result.internal_direction)


def run_metrics(result: SimulationResult) -> RunMetrics:
    """All scalar metrics of a run.

    Raises:
        InputError: The result has no recorded sample, or a NaN or inf in a signal the metrics
            read (the message names the signal and the sample): a metric is never NaN.
    """
    if result.t.size == 0:
        raise InputError("run_metrics: the result has no recorded samples (a run of zero "
                         "steps); nothing to summarise")
    for name in ("forces_actual", "forces_theory", "sliders", "slider_ref", "pose_actual",
                 "pose_desired", "internal_direction"):
        check_finite(np.asarray(getattr(result, name), dtype=float), f"run_metrics: {name}")
    check_finite(np.asarray(result.closure_residual, dtype=float)[:, None],
                 "run_metrics: closure_residual")
    parts = error_parts(result.forces_actual, result.forces_theory, result.internal_direction)
    err = np.abs(parts.error)
    pos = result.sliders[:, :5] - result.slider_ref[:, :5]
    n_f = internal_force(result)
    return RunMetrics(
        E=err.mean(axis=0),
        max_force_error=err.max(axis=0),
        peak_internal_force=float(np.abs(n_f).max()),
        internal_force_rms=float(np.sqrt(np.mean(n_f * n_f))),
        peak_force=float(np.abs(result.forces_actual).max()),
        max_position_error=float(np.abs(pos).max()),
        rms_position_error=float(np.sqrt(np.mean(pos * pos))),
        max_pose_error=np.abs(result.pose_actual - result.pose_desired).max(axis=0),
        max_closure_residual=float(result.closure_residual.max()),
        wall_s=result.wall_s,
        realtime_factor=result.realtime_factor,
        completed=result.completed,
        E_internal=parts.E_internal,
        E_common=parts.E_common,
        internal_force_error=parts.internal_force_error,
    )


@dataclass(frozen=True)
class Comparison:
    """Our Table 1: fuzzy-PI (E_T) against force-feedback PI (E_P), and their decomposition.

    Attributes:
        E_T: Force error of the fuzzy-PI run per branch (6,) [N].
        E_P: Force error of the force-PI run per branch (6,) [N].
        Q_P: Paper Eq. (48), |E_T - E_P| / |E_P| per branch (6,) [-]; undefined (NaN, null
            in JSON) in a branch where E_P = 0.
        signed_improvement: (E_P - E_T) / E_P per branch (6,) [-]; > 0 when fuzzy-PI is better
            (NaN, null in JSON, where E_P = 0).
        E_T_internal: Fuzzy-PI error along n per branch (6,) [N]
            (:mod:`~pusupu.simulation.decomposition`).
        E_T_common: Fuzzy-PI error orthogonal to n per branch (6,) [N].
        E_P_internal: Force-PI error along n per branch (6,) [N].
        E_P_common: Force-PI error orthogonal to n per branch (6,) [N].
        internal_T: Fuzzy-PI internal-force error mean |n^T e| [N].
        internal_P: Force-PI internal-force error mean |n^T e| [N].
        signature_T: The fuzzy-PI run's :class:`~pusupu.simulation.signature.ErrorSignature`
            (per-window E, error regression), ``None`` for a run of fewer than 6 samples.
        signature_P: The force-PI run's.
    """

    E_T: np.ndarray
    E_P: np.ndarray
    Q_P: np.ndarray
    signed_improvement: np.ndarray
    E_T_internal: np.ndarray
    E_T_common: np.ndarray
    E_P_internal: np.ndarray
    E_P_common: np.ndarray
    internal_T: float
    internal_P: float
    signature_T: ErrorSignature | None = None
    signature_P: ErrorSignature | None = None

    @property
    def fuzzy_better(self) -> np.ndarray:
        """Per branch, whether fuzzy-PI has the smaller force error (6,) bool."""
        return self.signed_improvement > 0

    def to_dict(self) -> dict:
        """JSON-friendly dict (with the table arithmetic of ours and of the paper's Table 1)."""
        return {"E_T": self.E_T.tolist(), "E_P": self.E_P.tolist(), "Q_P": self.Q_P.tolist(),
                "signed_improvement": self.signed_improvement.tolist(),
                "paper": {k: list(v) for k, v in PAPER_TABLE1.items()},
                "decomposition": {
                    "E_T_internal": self.E_T_internal.tolist(),
                    "E_T_common": self.E_T_common.tolist(),
                    "E_P_internal": self.E_P_internal.tolist(),
                    "E_P_common": self.E_P_common.tolist(),
                    "internal_force_error_T_N": self.internal_T,
                    "internal_force_error_P_N": self.internal_P,
                    "table_fit": {"E_T": parity_fit(self.E_T).to_dict(),
                                  "E_P": parity_fit(self.E_P).to_dict()},
                    "paper_table_fit": paper_table_fit()},
                "signature": {c: None if g is None else g.to_dict() for c, g in
                              (("fuzzy-pi", self.signature_T), ("force-pi", self.signature_P))}}

    def table(self) -> str:
        """Markdown table of ours beside the paper's Table 1, improvements signed.

        The improvement columns are (E_P - E_T) / E_P in percent with their sign: positive
        where the fuzzy-PI controller has the smaller error, negative where it is worse. The
        paper's column is its Q_P (all its branches improve, so Q_P is the same number).
        """
        lines = ["| branch | E_T ours, fuzzy-PI [N] | E_P ours, force-PI [N] | "
                 "improvement ours [%] | E_T paper [N] | E_P paper [N] | "
                 "improvement paper [%] |",
                 "|---|---|---|---|---|---|---|"]
        for i in range(6):
            gain = self.signed_improvement[i]
            ours = "undefined (E_P = 0)" if np.isnan(gain) else f"{100 * gain:+.1f}"
            lines.append(
                f"| {i + 1} | {self.E_T[i]:.3f} | {self.E_P[i]:.3f} | {ours} | "
                f"{PAPER_TABLE1['E_T'][i]:.2f} | {PAPER_TABLE1['E_P'][i]:.2f} | "
                f"{PAPER_TABLE1['Q_P'][i]:+.2f} |")
        return "\n".join(lines)

    def decomposition_table(self) -> str:
        """Markdown table: each controller's error along n and orthogonal to it, per branch."""
        lines = ["| branch | E_T [N] | along n | rest | E_P [N] | along n | rest |",
                 "|---|---|---|---|---|---|---|"]
        for i in range(6):
            lines.append(f"| F{i + 1} | {self.E_T[i]:.3f} | {self.E_T_internal[i]:.3f} | "
                         f"{self.E_T_common[i]:.3f} | {self.E_P[i]:.3f} | "
                         f"{self.E_P_internal[i]:.3f} | {self.E_P_common[i]:.3f} |")
        lines.append(f"| internal force, mean abs(n^T e) | {self.internal_T:.3f} | | | "
                     f"{self.internal_P:.3f} | | |")
        return "\n".join(lines)


def paper_table_fit() -> dict[str, dict]:
    """The common + internal arithmetic of the paper's E_T and E_P columns (Table 1)."""
    return {k: parity_fit(PAPER_TABLE1[k]).to_dict() for k in ("E_T", "E_P")}


def compare(fuzzy: SimulationResult, force: SimulationResult) -> Comparison:
    """Table 1 from a fuzzy-PI run and a force-PI run of the same scenario."""
    et, ep = force_error(fuzzy), force_error(force)
    defined = ep != 0
    safe = np.where(defined, ep, 1.0)
    pt, pp = (error_parts(r.forces_actual, r.forces_theory, r.internal_direction)
              for r in (fuzzy, force))
    return Comparison(E_T=et, E_P=ep, Q_P=np.where(defined, np.abs(et - ep) / np.abs(safe), np.nan),
                      signed_improvement=np.where(defined, (ep - et) / safe, np.nan),
                      E_T_internal=pt.E_internal, E_T_common=pt.E_common,
                      E_P_internal=pp.E_internal, E_P_common=pp.E_common,
                      internal_T=pt.internal_force_error, internal_P=pp.internal_force_error,
                      signature_T=error_signature(fuzzy) if fuzzy.t.size >= 6 else None,
                      signature_P=error_signature(force) if force.t.size >= 6 else None)
