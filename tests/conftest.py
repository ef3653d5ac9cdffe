"""Shared fixtures: the default robot, its trajectories, and seeded workspace samples."""

from __future__ import annotations

import numpy as np
import pytest

from pusupu import load_robot, reference_trajectory, validation_trajectory

#: Half-widths of the random-pose box around home (x, y, z [m], alpha, beta [rad]).
POSE_BOX = np.array([0.05, 0.05, 0.05, 0.10, 0.10])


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
    rng = np.random.default_rng(seed)
    pose = robot.home_pose + rng.uniform(-1.0, 1.0, (n, 5)) * POSE_BOX
    vel = rng.normal(size=(n, 5)) * np.array([0.05, 0.05, 0.05, 0.2, 0.2])
    acc = rng.normal(size=(n, 5)) * np.array([0.5, 0.5, 0.5, 2.0, 2.0])
    return pose, vel, acc
