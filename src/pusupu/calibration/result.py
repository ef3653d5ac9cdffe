"""What a calibration found: per family the best point, its checks and its profiles."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .objective import PAPER_E, Distance

#: A parameter is identified when the points of its profile within this much of the best
#: objective [-] (about 10 % in every E) cover less than half its range.
IDENTIFIED_WITHIN = 0.1


@dataclass(frozen=True)
class Profile:
    """The objective along one parameter, the others at the family's best point.

    Attributes:
        name: The setting.
        values: The parameter's values (n,), in its unit.
        objective: The objectives there (n,) [-].
        best_objective: The family's best objective [-].
    """

    name: str
    values: np.ndarray
    objective: np.ndarray
    best_objective: float

    @property
    def near(self) -> np.ndarray:
        """The profile points within :data:`IDENTIFIED_WITHIN` of the best objective."""
        return self.objective <= self.best_objective + IDENTIFIED_WITHIN

    @property
    def identified(self) -> bool:
        """Whether fewer than half of the profile's points come near the best (module doc)."""
        return bool(self.values.size and self.near.mean() < 0.5)

    def to_dict(self) -> dict:
        """JSON-friendly dict."""
        near = self.values[self.near]
        return {"values": self.values.tolist(), "objective": self.objective.tolist(),
                "identified": self.identified,
                "near_best_range": [float(near.min()), float(near.max())] if near.size else None}


@dataclass(frozen=True)
class FamilyFit:
    """The fit of one family (a hypothesis or a combination).

    Attributes:
        name: ``"H1"`` or ``"H1+H3"``.
        title: What it says.
        best: The best parameters, setting -> value.
        distance: The best point's :class:`~pusupu.calibration.objective.Distance`.
        profiles: One per parameter (empty when the spec asks for none).
        evaluations: Points evaluated, search and profiles (each a claim point per seed).
        failed: Search points whose runs failed (diverged).
        settings_files: The best point's settings files (``pusupu compare --settings``), one
            per assembly-error seed (the row's E is their mean).
        alternative: A searched point in another basin (more than a quarter of a range away in
            some parameter) whose objective is within :data:`IDENTIFIED_WITHIN` of the best:
            its parameters and objective, or ``None``. With one, the family is not identified
            even where every profile is sharp: the twelve numbers do not tell the two apart.
    """

    name: str
    title: str
    best: Mapping[str, float]
    distance: Distance
    profiles: tuple[Profile, ...]
    evaluations: int
    failed: int
    settings_files: tuple[str, ...]
    alternative: tuple[Mapping[str, float], float] | None = None

    @property
    def identifiable(self) -> bool | None:
        """Every parameter identified and no other basin as good (``None`` without profiles)."""
        if not self.profiles:
            return None
        return self.alternative is None and all(p.identified for p in self.profiles)

    def to_dict(self) -> dict:
        """JSON-friendly dict."""
        return {"name": self.name, "title": self.title, "best": dict(self.best),
                **self.distance.to_dict(), "identifiable": self.identifiable,
                "profiles": {p.name: p.to_dict() for p in self.profiles},
                "evaluations": self.evaluations, "failed": self.failed,
                "settings_files": list(self.settings_files),
                "alternative": None if self.alternative is None else
                {"best": dict(self.alternative[0]), "objective": self.alternative[1]}}


@dataclass(frozen=True)
class ControlRow:
    """One condition of the positive control: where fuzzy-PI should win for the paper's reason.

    Attributes:
        name: The condition.
        fuzzy_wins: Branches where fuzzy-PI has the smaller E (0-6).
        mean_gain: Mean over branches of (E_P - E_T) / E_P [-].
        E_T: Fuzzy-PI E (6,) [N].
        E_P: Force-PI E (6,) [N].
        error: Why the condition has no result ("" when it has).
    """

    name: str
    fuzzy_wins: int
    mean_gain: float
    E_T: np.ndarray
    E_P: np.ndarray
    error: str = ""

    def to_dict(self) -> dict:
        """JSON-friendly dict."""
        return {"name": self.name, "fuzzy_wins": self.fuzzy_wins, "mean_gain": self.mean_gain,
                "E_T": self.E_T.tolist(), "E_P": self.E_P.tolist(), "error": self.error}


@dataclass(frozen=True)
class CalibrationResult:
    """A calibration run.

    Attributes:
        name: The spec's name.
        fits: One per family, in spec order.
        control: The positive control's conditions (empty when off).
        out_dir: Where the files are.
        computed: Claim points computed by this run.
        reused: Claim points found stored (a resumed run recomputes nothing).
        wall_s: Wall time [s].
    """

    name: str
    fits: tuple[FamilyFit, ...]
    control: tuple[ControlRow, ...]
    out_dir: Path
    computed: int
    reused: int
    wall_s: float

    @property
    def survivors(self) -> tuple[FamilyFit, ...]:
        """The families whose best point keeps Fig. 12 and has the paper's pattern.

        Best residual first.
        """
        ok = [f for f in self.fits if f.distance.fig12_holds and f.distance.pattern]
        return tuple(sorted(ok, key=lambda f: f.distance.residual))

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (``pusupu calibrate --json``, ``calibration.json``)."""
        return {"name": self.name, "paper_E": PAPER_E.tolist(),
                "fits": [f.to_dict() for f in self.fits],
                "survivors": [f.name for f in self.survivors],
                "positive_control": [c.to_dict() for c in self.control],
                "out_dir": str(self.out_dir), "computed": self.computed, "reused": self.reused,
                "wall_s": self.wall_s, "table_md": self.table(),
                "branch_table_md": self.branch_table(),
                "control_table_md": self.control_table(), "conclusion": self.conclusion()}

    def table(self) -> str:
        """Markdown table: family, residual, parameters, Fig. 12, pattern, identifiable."""
        lines = ["| hypothesis | best residual (RMS ln E/E_paper) | parameters | Fig. 12 "
                 "holds | pattern reproduced | largest at start and end (fuzzy-PI, force-PI) | "
                 "identifiable |", "|---|---|---|---|---|---|---|"]
        for f in self.fits:
            params = ", ".join(f"{k} = {v:.4g}" for k, v in f.best.items())
            ident = {None: "not profiled", True: "yes", False: "no"}[f.identifiable]
            if f.identifiable is False:
                flat = [p.name for p in f.profiles if not p.identified]
                why = [f"flat: {', '.join(flat)}"] if flat else []
                if f.alternative is not None:
                    other = ", ".join(f"{k} = {v:.4g}" for k, v in f.alternative[0].items())
                    why.append(f"another basin: {other}, objective "
                               f"{f.alternative[1]:.3f}")
                ident = f"no ({'; '.join(why)})"
            d = f.distance
            lines.append(f"| {f.name}: {f.title} | {d.residual:.3f} | {params} | "
                         f"{'yes' if d.fig12_holds else 'no'} "
                         f"({1e3 * d.slider_error:.2f} mm) | {'yes' if d.pattern else 'no'} | "
                         f"{', '.join('yes' if b else 'no' for b in d.beginning_and_end)} | "
                         f"{ident} |")
        return "\n".join(lines)

    def branch_table(self) -> str:
        """Markdown table: each family's best E_T and E_P per branch beside the paper's."""
        head = " | ".join(f"T{i}" for i in range(1, 7)) + " | " + " | ".join(
            f"P{i}" for i in range(1, 7))
        lines = [f"| E [N] | {head} |", "|---|" + "---|" * 12,
                 "| paper | " + " | ".join(f"{x:.2f}" for x in PAPER_E) + " |"]
        for f in self.fits:
            e = np.concatenate([f.distance.E_T, f.distance.E_P])
            lines.append(f"| {f.name} | " + " | ".join(f"{x:.2f}" for x in e) + " |")
        return "\n".join(lines)

    def control_table(self) -> str:
        """Markdown table of the positive control."""
        lines = ["| condition | branches fuzzy-PI wins | mean improvement [%] | E_T [N] | "
                 "E_P [N] |", "|---|---|---|---|---|"]
        for c in self.control:
            if c.error:
                lines.append(f"| {c.name} | failed: {c.error} | | | |")
                continue
            lines.append(f"| {c.name} | {c.fuzzy_wins} of 6 | {100 * c.mean_gain:+.1f} | "
                         f"{' '.join(f'{x:.2f}' for x in c.E_T)} | "
                         f"{' '.join(f'{x:.2f}' for x in c.E_P)} |")
        return "\n".join(lines)

    def conclusion(self) -> str:
        """One sentence: which explanation survives, from the fits alone."""
        if not self.fits:
            return "No hypothesis was fitted."
        best = min(self.fits, key=lambda f: f.distance.objective)
        s = self.survivors
        if s:
            names = ", ".join(f"{f.name} (residual {f.distance.residual:.2f})" for f in s)
            return (f"Survive (Fig. 12 kept, the paper's pattern reproduced): {names}; the "
                    f"closest to the paper's twelve numbers is {s[0].name}.")
        return (f"None of them survives: no family keeps Fig. 12 and reproduces the paper's "
                f"pattern; the closest to the twelve numbers is {best.name} ({best.title}), "
                f"residual {best.distance.residual:.2f} (a factor of about "
                f"{np.exp(best.distance.residual):.1f} per number).")
