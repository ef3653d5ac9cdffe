"""Shared fixtures: the default robot, its trajectories, and seeded workspace samples."""

from __future__ import annotations

import os
import warnings

import pytest

from pusupu import load_robot, reference_trajectory, validation_trajectory
from pusupu.description.trajectory import random_states as _random_states


@pytest.fixture(scope="session")
def robot():
    return load_robot()


@pytest.fixture(scope="session")
def reference(robot):
    return reference_trajectory(robot)


@pytest.fixture(scope="session")
def validation(robot):
    return validation_trajectory(robot)


def random_states(robot, n: int, seed: int):
    """Seeded random (pose, vel, acc) inside the workspace box around home."""
    return _random_states(robot, n, seed)


def attributed_to_caller(record: warnings.WarningMessage, caller: str) -> bool:
    """Whether a caught warning points at the file ``caller`` (the library's stacklevel).

    mutmut's trampolines add stack frames between a test and the library, so under mutation
    testing (MUTANT_UNDER_TEST set) the attribution is not asserted (docs/testing.md).
    """
    return "MUTANT_UNDER_TEST" in os.environ or record.filename == caller
