"""Shared fixtures: the default robot, its trajectories, and seeded workspace samples."""

from __future__ import annotations

import importlib.util
import os
import sys
import warnings

import pytest


def _load_test_core(path: str) -> None:
    """Make the extension at ``path`` pusupu._core (``.ci/sanitize``'s sanitised build).

    It must be in ``sys.modules`` before :func:`pusupu.compiled.load` imports the installed
    one; pinocchio first, as there (the extension links the same libpinocchio).
    """
    import pinocchio  # noqa: F401

    spec = importlib.util.spec_from_file_location("pusupu._core", path)
    if spec is None or spec.loader is None:
        raise ImportError(f"PUSUPU_TEST_CORE={path!r}: not an extension module")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules["pusupu._core"] = module
    import pusupu

    pusupu._core = module  # as an import of the submodule binds it on the package


if os.environ.get("PUSUPU_TEST_CORE"):
    _load_test_core(os.environ["PUSUPU_TEST_CORE"])

from pusupu import load_robot, reference_trajectory, validation_trajectory  # noqa: E402
from pusupu.description.trajectory import random_states as _random_states  # noqa: E402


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
