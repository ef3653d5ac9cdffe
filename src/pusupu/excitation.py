"""The identification excitation: Fourier phases that make the physics regressor well posed.

The built-in trajectory ``excitation``
(:func:`pusupu.description.trajectory.excitation_spec`) is a three-harmonic Fourier series per
coordinate inside the reference's box. Its phases minimise
the condition number of the physics regressor's default columns
(:data:`pusupu.physics_regressor.DEFAULT_FIT`, each scaled to unit norm) over a seeded random
search (:func:`optimise_excitation`); the winner is stored in
:data:`pusupu.description.trajectory.EXCITATION_PHASES`, and a test re-derives it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .description.robot import Robot
from .description.trajectory import (
    EXCITATION_HARMONICS,
    FourierSpec,
    excitation_spec,
    sample_trajectory,
)
from .physics_regressor import DEFAULT_FIT, PARAMETER_NAMES, kane_regressor

#: Candidates of the random search and its seed.
SEARCH_CANDIDATES = 48
SEARCH_SEED = 29
#: Samples of a candidate when its condition number is scored (10 s at 20 Hz).
SCORE_SAMPLES = 200


def regressor_condition(robot: Robot, spec: object, n_samples: int = SCORE_SAMPLES) -> float:
    """Condition number of the default regressor columns (unit-norm) along a trajectory."""
    tr = sample_trajectory(spec, robot, n_samples)
    Y, _ = kane_regressor(robot, tr.pose, tr.vel, tr.acc)
    cols = [PARAMETER_NAMES.index(n) for n in DEFAULT_FIT]
    A = Y[:, :, cols].reshape(-1, len(cols))
    A = A / np.linalg.norm(A, axis=0)
    s = np.linalg.svd(A, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


@dataclass(frozen=True)
class ExcitationSearch:
    """The result of :func:`optimise_excitation`.

    Attributes:
        spec: The best excitation.
        condition_number: Its regressor condition number [-].
        candidates: Condition number of every candidate, in draw order.
    """

    spec: FourierSpec
    condition_number: float
    candidates: tuple[float, ...]


def optimise_excitation(robot: Robot, candidates: int = SEARCH_CANDIDATES,
                        seed: int = SEARCH_SEED) -> ExcitationSearch:
    """Seeded random search over the phases (5, 3) for the lowest regressor condition number."""
    rng = np.random.default_rng(seed)
    best: tuple[float, FourierSpec] | None = None
    scores = []
    for _ in range(candidates):
        ph = rng.uniform(0.0, 2 * np.pi, (5, EXCITATION_HARMONICS))
        spec = excitation_spec(robot, phases=tuple(tuple(float(x) for x in r) for r in ph))
        c = regressor_condition(robot, spec)
        scores.append(c)
        if best is None or c < best[0]:
            best = (c, spec)
    assert best is not None
    return ExcitationSearch(spec=best[1], condition_number=best[0], candidates=tuple(scores))
