r"""The candidate explanations of the paper's Table 1, each a family of continuous parameters.

Our Table 1 (E 0.8-2.5 N, fuzzy-PI worse) is 10x below the paper's (13-47 N, fuzzy-PI better in
all six branches). Each hypothesis names a cause that could put the paper's numbers there; its
parameters are fields of :class:`~pusupu.simulation.SimulationSettings` (so that a fitted row
re-runs through ``pusupu compare --settings FILE``), searched between the bounds given here
(a spec may narrow them), on a log scale where the range spans decades.

==== ============================================= =============================================
H1   sensor bias and gain (branch-6 force sensor)  ``sensor_bias`` [N], ``sensor_gain`` [-]
H1b  the reference booked differently: the       ``theory_rotor_share`` [-],
     rotor inertia in F*, the slider weight not,    ``theory_slider_weight_share`` [-],
     a distribution other than min-norm             ``theory_internal_force`` [N]
H2   plant masses differ from the model's (CAD)    ``plant_link_mass_scale``,
                                                   ``plant_platform_mass_scale`` [-]
H3   slider friction the model lacks               ``friction_coulomb`` [N],
                                                   ``friction_viscous`` [N s/m]
H4   start-up state: no branch-6 force until the   ``delay`` [s] with ``delay_initial = "zero"``
     first command arrives (a cold start)
H5   force-gain units (gains meant in A/N read     ``force_gain_scale`` [-] (log)
     as N/N: 388 N/A)
H6   assembly errors of the plant                  ``assembly_error`` size [m] (averaged over
                                                   the spec's seeds)
S    the path's speed (Fig. 12's 1.5 mm bounds it) ``speed_scale`` [-] (log)
==== ============================================= =============================================

H1b changes only F* (branch 6's force reference and what E is measured against), not the
plant, the T–S model or the servos. Any force distribution of the same platform wrench differs
from the minimum-norm one only along the internal-force direction n, so a constant internal
force c n stands for "a distribution other than min-norm".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

#: The settings name of the assembly-error size (the seed comes from the spec's seeds).
ASSEMBLY_SIZE = "assembly_error"


@dataclass(frozen=True)
class Parameter:
    """One searched setting.

    Attributes:
        name: The :class:`~pusupu.simulation.SimulationSettings` field (``assembly_error``:
            its size [m]; the seed is the spec's).
        low: Lower bound, in the setting's unit.
        high: Upper bound (> low).
        log: Search on a log scale (``low > 0``).
    """

    name: str
    low: float
    high: float
    log: bool = False

    def value(self, u: float) -> float:
        """The value at the unit-interval coordinate ``u`` in [0, 1]."""
        if self.log:
            return float(math.exp(math.log(self.low) + u * (math.log(self.high)
                                                             - math.log(self.low))))
        return float(self.low + u * (self.high - self.low))


@dataclass(frozen=True)
class Hypothesis:
    """A candidate explanation: its parameters and the settings it holds.

    Attributes:
        key: Its short name (``"H1"``).
        title: What it says, in a few words.
        parameters: The searched settings.
        fixed: Settings the family holds at every point (e.g. ``delay_initial = "zero"``).
    """

    key: str
    title: str
    parameters: tuple[Parameter, ...]
    fixed: Mapping[str, Any] = field(default_factory=dict)


#: Every hypothesis, by key, with its default bounds.
HYPOTHESES: dict[str, Hypothesis] = {h.key: h for h in (
    Hypothesis("H1", "branch-6 force sensor bias and gain",
               (Parameter("sensor_bias", -60.0, 60.0), Parameter("sensor_gain", 0.5, 2.0))),
    Hypothesis("H1b", "the theory force booked differently (rotor inertia, slider weight)",
               (Parameter("theory_rotor_share", 0.0, 1.0),
                Parameter("theory_slider_weight_share", -1.0, 1.0),
                Parameter("theory_internal_force", -60.0, 60.0))),
    Hypothesis("H2", "plant masses differ from the model's",
               (Parameter("plant_link_mass_scale", 0.5, 2.0),
                Parameter("plant_platform_mass_scale", 0.5, 2.0))),
    Hypothesis("H3", "slider friction the model lacks",
               (Parameter("friction_coulomb", 0.0, 100.0),
                Parameter("friction_viscous", 0.0, 3000.0))),
    Hypothesis("H4", "cold start: no branch-6 force until its first command arrives",
               (Parameter("delay", 0.0, 1.0),), {"delay_initial": "zero"}),
    Hypothesis("H5", "force-PI gains in other units (scale on K_P, K_I)",
               (Parameter("force_gain_scale", 0.1, 1000.0, log=True),)),
    Hypothesis("H6", "assembly errors of the plant",
               (Parameter(ASSEMBLY_SIZE, 0.0, 1e-3),)),
    Hypothesis("S", "the path's speed",
               (Parameter("speed_scale", 0.3, 3.0, log=True),)),
)}
