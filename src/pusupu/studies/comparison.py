"""The controller comparison (paper Sect. 6.2, Table 1, Figs. 10-12): fuzzy-PI against force-PI.

Both branch-6 controllers run the same scenario on the Pinocchio plant; our Table 1 is their
force errors side by side (Eq. (48)).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..description.robot import Robot
from ..identification import TSFuzzyModel
from ..simulation import (
    Comparison,
    RunMetrics,
    SimulationResult,
    SimulationSettings,
    compare,
    run_metrics,
    simulate,
)
from ..simulation.scenario import Feedback
from ..simulation.settings import as_settings

#: The two controllers of Table 1, in the order the paper's figures show them (a, b).
CONTROLLERS = ("force-pi", "fuzzy-pi")

#: The report's name of each, then the paper's (Figs. 10, 11 captions): one source for every
#: legend and table.
CONTROLLER_LABELS = {"force-pi": "force-PI (traditional PI, force feedback)",
                     "fuzzy-pi": "fuzzy-PI (PI, T–S model feedback)",
                     "feedforward": "feed-forward only (no PI)"}


@dataclass(frozen=True, eq=False)
class ControllerComparison:
    """Both controllers on one scenario.

    Attributes:
        runs: The result of each controller of :data:`CONTROLLERS`.
        metrics: Their metrics.
        table1: Our Table 1 (E_T fuzzy-PI, E_P force-PI, Q_P).
    """

    runs: dict[str, SimulationResult]
    metrics: dict[str, RunMetrics]
    table1: Comparison

    def to_dict(self) -> dict:
        """JSON-friendly dict (``pusupu compare --json`` and the report's results.json)."""
        return {"table1": self.table1.to_dict(),
                "runs": {c: self.metrics[c].to_dict() for c in ("fuzzy-pi", "force-pi")}}

    def table(self) -> str:
        """Table 1, its split along the internal-force direction, and each run's figures."""
        return "\n".join([
            self.table1.table(),
            "\nerror along the internal-force direction n and the rest, per branch [N]:",
            self.table1.decomposition_table(),
            *(f"{c}: max slider error {1e3 * m.max_position_error:.3f} mm, peak internal "
              f"force {m.peak_internal_force:.2f} N, wall {m.wall_s:.2f} s"
              for c, m in self.metrics.items())])

    @property
    def fuzzy_better(self) -> int:
        """Branches in which fuzzy-PI has the smaller force error."""
        return int((self.table1.signed_improvement > 0).sum())


def compare_controllers(robot: Robot, base: SimulationSettings | None = None,
                        branch6_model: Feedback | TSFuzzyModel | None = None, *,
                        engine: str | None = None,
                        progress: bool = False) -> ControllerComparison:
    """Run fuzzy-PI and force-PI on the same scenario and tabulate their force errors.

    Args:
        robot: The robot.
        base: Settings of the scenario (its ``controller`` is overridden).
        branch6_model: The fuzzy-PI feedback model (``None``: the default T–S fit).
        engine: Closed-loop engine (``None``: the default for the settings' plant).
        progress: Progress bars (Python engine).

    Returns:
        The comparison.
    """
    b = as_settings(base, "base")
    runs = {c: simulate(robot, dataclasses.replace(b, controller=c),
                        branch6_model if c == "fuzzy-pi" else None, progress, engine=engine)
            for c in ("fuzzy-pi", "force-pi")}
    return ControllerComparison(runs=runs, metrics={c: run_metrics(r) for c, r in runs.items()},
                                table1=compare(runs["fuzzy-pi"], runs["force-pi"]))
