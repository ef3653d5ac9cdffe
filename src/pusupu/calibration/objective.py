r"""How far a point is from the paper: the distance to Table 1's numbers, and other checks.

The distance is to Table 1's twelve E values; the checks are of the paper's other statements.

* **Residual**: the RMS over the twelve numbers of :math:`\ln(E_{ours}/E_{paper})` (E_T and E_P
  of six branches): a factor of 2 in every number is a residual of 0.69, the paper's own
  numbers 0. A log distance weighs a factor the same at 13 N as at 47 N, and the paper's
  pattern (even branches about half the odd ones for E_T) is a ratio.
* **Fig. 12**: the slider position error of branches 1-5 stays below 1.5 mm (both controllers);
  the objective a fit minimises is the residual plus 10 per unit of relative excess over the
  bound (a point beyond it cannot win unless nothing else holds).
* **Pattern**: fuzzy-PI better in all six branches, and its improvement at least 15 points
  larger on the even branches than on the odd ones (the paper: 71 % against 41-46 %).
* **Windows**: the paper says the errors are largest "at the beginning and the end": the mean
  over branches of E in the first and in the last third both exceed the middle third's.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..simulation.metrics import PAPER_TABLE1

#: Paper Table 1 as one vector: E_T of branches 1-6, then E_P [N].
PAPER_E = np.array([*PAPER_TABLE1["E_T"], *PAPER_TABLE1["E_P"]])
#: Objective added per unit of relative excess over Fig. 12's bound.
FIG12_PENALTY = 10.0
#: Least even-minus-odd improvement [-] for the paper's pattern.
PATTERN_MARGIN = 0.15


@dataclass(frozen=True)
class Distance:
    """One point's distance to the paper.

    Attributes:
        E_T: Fuzzy-PI E per branch (6,) [N].
        E_P: Force-PI E per branch (6,) [N].
        residual: RMS of ln(E / E_paper) over the twelve numbers [-] (inf where an E is 0).
        slider_error: Largest slider position error of branches 1-5, both controllers [m].
        fig12_holds: Whether it stays below the bound.
        objective: The residual plus the Fig. 12 penalty [-].
        pattern: Fuzzy-PI better in all six branches and by at least 15 points more on the
            even branches.
        beginning_and_end: Per controller (fuzzy-PI, force-PI), whether the first and the last
            third's E both exceed the middle third's (mean over branches).
    """

    E_T: np.ndarray
    E_P: np.ndarray
    residual: float
    slider_error: float
    fig12_holds: bool
    objective: float
    pattern: bool
    beginning_and_end: tuple[bool, bool]

    def to_dict(self) -> dict:
        """JSON-friendly dict."""
        return {"E_T": self.E_T.tolist(), "E_P": self.E_P.tolist(), "residual": self.residual,
                "slider_error_m": self.slider_error, "fig12_holds": self.fig12_holds,
                "objective": self.objective, "pattern_reproduced": self.pattern,
                "largest_at_beginning_and_end": {"fuzzy-pi": self.beginning_and_end[0],
                                                 "force-pi": self.beginning_and_end[1]}}


def average_columns(columns: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """The mean of each claim column over several points (assembly-error seeds)."""
    return {k: float(np.mean([c[k] for c in columns])) for k in columns[0]}


def distance(columns: Mapping[str, float], bound: float) -> Distance:
    """The :class:`Distance` of a point's claim columns.

    The columns are :func:`~pusupu.studies.claim_map.claim_columns`'s.

    Args:
        columns: The point's claim columns (or their mean over seeds).
        bound: Fig. 12's slider-error bound [m].
    """
    et = np.array([columns[f"E_T{i}"] for i in range(1, 7)])
    ep = np.array([columns[f"E_P{i}"] for i in range(1, 7)])
    ours = np.concatenate([et, ep])
    with np.errstate(divide="ignore"):
        resid = float(np.sqrt(np.mean(np.log(ours / PAPER_E) ** 2))) if np.all(ours > 0) \
            else float("inf")
    slider = max(columns["slider_error_T"], columns["slider_error_P"])
    gain = (ep - et) / ep
    pattern = bool(np.all(gain > 0) and gain[1::2].mean() - gain[0::2].mean() >= PATTERN_MARGIN)

    def ends(tag: str) -> bool:
        w = [np.mean([columns[f"{tag}_E_{w}{i}"] for i in range(1, 7)])
             for w in ("first", "middle", "last")]
        return bool(w[0] > w[1] and w[2] > w[1])

    excess = max(0.0, slider / bound - 1.0)
    return Distance(E_T=et, E_P=ep, residual=resid, slider_error=float(slider),
                    fig12_holds=excess == 0.0, objective=resid + FIG12_PENALTY * excess,
                    pattern=pattern, beginning_and_end=(ends("T"), ends("P")))
