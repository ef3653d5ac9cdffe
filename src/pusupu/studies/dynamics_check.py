"""The dynamics cross-check (paper Sect. 2): Kane's method against the Pinocchio reference.

On both 1400-sample trajectories and on seeded random states around home, the Kane minimum-norm
forces and internal-force direction are compared with the Pinocchio closed-loop inverse dynamics
(null space of the loop Jacobian), and the tree states' loop-closure residuals are measured.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..description.trajectory import random_states, reference_trajectory, validation_trajectory
from ..dynamics import KaneModel, PinocchioModel
from ..errors import SettingError
from ..schema import MAX_INT, Option
from ..validation import require_memory

#: Tolerances of the check: relative force error [-] and closure residual [m].
FORCE_TOLERANCE = 1e-9
CLOSURE_TOLERANCE = 1e-10
_TOLERANCES = (Option("force_tolerance", float, minimum=0.0, strict=True),
               Option("closure_tolerance", float, unit="m", minimum=0.0, strict=True))
#: Peak memory per random state of the check [bytes]: 7.2 kB measured with tracemalloc on 5e4
#: states (2026-12-15): Kane and Pinocchio batches side by side.
RANDOM_STATE_PEAK_BYTES = 7500
_TRAJECTORY_SAMPLES = Option("trajectory_samples", int, minimum=1, optional=True)
_RANDOM_SAMPLES = Option("random_samples", int, minimum=1, maximum=10**6)
_SEED = Option("seed", int, minimum=0, maximum=MAX_INT)


@dataclass(frozen=True)
class CaseCheck:
    """Agreement on one set of states.

    Attributes:
        name: ``"reference"``, ``"validation"`` or ``"random"``.
        samples: Number of states.
        max_rel_force_error: max |u_Kane - u_Pinocchio| / max |u_Pinocchio| [-].
        max_internal_direction_error: Largest entry of |n_Kane - n_Pinocchio| [-].
        max_closure_residual_m: Largest tip-to-hinge distance of the tree states [m].
        max_closure_velocity_residual_m_s: Largest tip-minus-hinge velocity [m/s].
        max_closure_acceleration_residual_m_s2: Largest tip-minus-hinge acceleration [m/s^2].
        max_abs_force_N: Largest |u*| [N].
        force_range_N: (min, max) of the Kane u* [N].
        ranges: (min, max) of each task coordinate of a trajectory [m, rad]; ``None`` for the
            random states.
    """

    name: str
    samples: int
    max_rel_force_error: float
    max_internal_direction_error: float
    max_closure_residual_m: float
    max_closure_velocity_residual_m_s: float
    max_closure_acceleration_residual_m_s2: float
    max_abs_force_N: float
    force_range_N: tuple[float, float]
    ranges: dict[str, tuple[float, float]] | None = None

    def to_dict(self) -> dict:
        """JSON-friendly dict (the case name is the key it is stored under)."""
        return {"samples": self.samples, "max_rel_force_error": self.max_rel_force_error,
                "max_internal_direction_error": self.max_internal_direction_error,
                "max_closure_residual_m": self.max_closure_residual_m,
                "max_closure_velocity_residual_m_s": self.max_closure_velocity_residual_m_s,
                "max_closure_acceleration_residual_m_s2":
                    self.max_closure_acceleration_residual_m_s2,
                "max_abs_force_N": self.max_abs_force_N,
                "force_range_N": list(self.force_range_N),
                **({"ranges": {k: list(v) for k, v in self.ranges.items()}}
                   if self.ranges is not None else {})}


@dataclass(frozen=True)
class DynamicsCheck:
    """Kane against Pinocchio on every case.

    Attributes:
        cases: One entry per set of states.
        force_tolerance: Bound on the relative force and direction errors [-].
        closure_tolerance: Bound on the closure residual [m].
    """

    cases: tuple[CaseCheck, ...]
    force_tolerance: float = FORCE_TOLERANCE
    closure_tolerance: float = CLOSURE_TOLERANCE

    def __post_init__(self) -> None:
        for option in _TOLERANCES:
            object.__setattr__(self, option.name, option.check(getattr(self, option.name)))
        if not self.cases:
            raise SettingError("cases", "expected at least one case")

    @property
    def max_rel_force_error(self) -> float:
        """Worst relative force or internal-direction error over the cases [-]."""
        return max(max(c.max_rel_force_error, c.max_internal_direction_error)
                   for c in self.cases)

    @property
    def max_closure_residual(self) -> float:
        """Worst closure residual over the cases [m]."""
        return max(c.max_closure_residual_m for c in self.cases)

    @property
    def ok(self) -> bool:
        """Whether every figure is below its tolerance."""
        return (self.max_rel_force_error < self.force_tolerance
                and self.max_closure_residual < self.closure_tolerance)

    def to_dict(self) -> dict:
        """JSON-friendly dict (the keys of ``pusupu check --json``)."""
        return {"cases": {c.name: c.to_dict() for c in self.cases},
                "max_rel_force_error": self.max_rel_force_error,
                "max_closure_residual_m": self.max_closure_residual,
                "tolerances": {"force": self.force_tolerance,
                               "closure_m": self.closure_tolerance},
                "ok": self.ok}

    def table(self) -> str:
        """Markdown table of the cases."""
        lines = ["| states | samples | Kane u* range [N] | Kane vs Pinocchio (rel.) | "
                 "closure residual [m] |", "|---|---|---|---|---|"]
        for c in self.cases:
            lo, hi = c.force_range_N
            lines.append(f"| {c.name} | {c.samples} | {lo:.1f} .. {hi:.1f} | "
                         f"{c.max_rel_force_error:.1e} | {c.max_closure_residual_m:.1e} |")
        return "\n".join(lines)




def check_dynamics(robot: Robot, random_samples: int = 200, seed: int = 0,
                   trajectory_samples: int | None = None) -> DynamicsCheck:
    """Compare Kane with Pinocchio on both trajectories and on random states.

    Args:
        robot: The robot.
        random_samples: Number of seeded random states around home (>= 1).
        seed: Seed of the random states.
        trajectory_samples: Use only the first samples of each trajectory (``None``: all 1400),
            >= 1.

    Returns:
        The agreement per case.

    Raises:
        SettingError: A count < 1 or a seed < 0 (named).
    """
    n = _TRAJECTORY_SAMPLES.check(trajectory_samples)
    random_samples, seed = _RANDOM_SAMPLES.check(random_samples), _SEED.check(seed)
    require_memory(random_samples, RANDOM_STATE_PEAK_BYTES, "random_samples", "random states")
    kane, pm = KaneModel(robot), PinocchioModel(robot)
    trajs = (reference_trajectory(robot), validation_trajectory(robot))
    cases = {tr.name: (tr.pose[:n], tr.vel[:n], tr.acc[:n]) for tr in trajs}
    cases["random"] = random_states(robot, random_samples, seed)
    ranges = {tr.name: tr.ranges() for tr in trajs}
    out = []
    for name, (p, v, a) in cases.items():
        rk, rp = kane.inverse_dynamics(p, v, a), pm.inverse_dynamics(p, v, a)
        pos, vel, acc = pm.closure_residuals(*pm.full_state(p, v, a)).max_norms()
        scale = float(np.max(np.abs(rp.forces)))
        out.append(CaseCheck(
            name=name, samples=int(p.shape[0]),
            max_rel_force_error=float(np.max(np.abs(rk.forces - rp.forces)) / scale),
            max_internal_direction_error=float(np.max(np.abs(rk.internal_direction
                                                             - rp.internal_direction))),
            max_closure_residual_m=pos, max_closure_velocity_residual_m_s=vel,
            max_closure_acceleration_residual_m_s2=acc, max_abs_force_N=scale,
            force_range_N=(float(rk.forces.min()), float(rk.forces.max())),
            ranges=ranges.get(name)))
    return DynamicsCheck(cases=tuple(out))
