"""The desired motion of a run at every control instant, and what the nominal model makes of it.

:func:`desired_motion` samples the desired path (pose, rate, acceleration), runs Kane's
minimum-norm inverse dynamics over all the samples in one batch (the theory forces and the
internal-force direction) and the sliders' inverse kinematics (references, rates,
accelerations). It is the largest part of a scenario build (about 20 ms of a 7 s run at 1 ms,
``pusupu bench``'s ``core_build_s``) and depends only on the robot, the shipped path, its
scales and the time grid, so it is computed once per such key and shared (read-only arrays)
by every scenario that asks again: a sweep, the claim map and the studies' repeated runs build
the same desired motion once, also when two threads of
:func:`~pusupu.simulation.simulate_many` ask for it at the same moment (the second waits for
the first). A trajectory *file* is read each time (it can change on disk).
"""

from __future__ import annotations

import threading
import weakref
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..description.robot import Robot
from ..dynamics import KaneModel
from ..options import TRAJECTORIES

#: Desired motions kept per robot (each ~2.5 MB for a 7 s run at 1 ms).
CACHE_PER_ROBOT = 8


@dataclass(frozen=True, eq=False)
class DesiredMotion:
    """The desired path at the control instants t = k dt, k = 0..n_steps (read-only arrays).

    Attributes:
        pose: Desired poses (n_steps + 1, 5) [m, rad].
        vel: Their rates (n_steps + 1, 5) [m/s, rad/s].
        acc: Their accelerations (n_steps + 1, 5) [m/s^2, rad/s^2].
        forces: Kane minimum-norm slider forces (n_steps + 1, 6) [N].
        internal_direction: Unit internal-force direction n (n_steps + 1, 6) [-].
        sliders: Inverse-kinematics slider positions (n_steps + 1, 6) [m].
        slider_rates: Their rates (n_steps + 1, 6) [m/s].
        slider_accelerations: Their accelerations (n_steps + 1, 6) [m/s^2].
    """

    pose: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    forces: np.ndarray
    internal_direction: np.ndarray
    sliders: np.ndarray
    slider_rates: np.ndarray
    slider_accelerations: np.ndarray


_CACHE: weakref.WeakKeyDictionary[Robot, OrderedDict[tuple, DesiredMotion]] = (
    weakref.WeakKeyDictionary())
#: One lock per robot and key being computed: a second thread asking for the same motion
#: waits for the first instead of computing it again (other keys build in parallel).
_BUILDING: weakref.WeakKeyDictionary[Robot, dict[tuple, threading.Lock]] = (
    weakref.WeakKeyDictionary())
_LOCK = threading.Lock()


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _compute(robot: Robot, path: Any, dt: float, n_steps: int) -> DesiredMotion:
    t = np.arange(n_steps + 1) * dt
    pose, vel, acc = path.evaluate(t)
    kane = KaneModel(robot)
    ident = kane.inverse_dynamics(pose, vel, acc)
    s, v, a = kane.slider_motion(pose, vel, acc)
    return DesiredMotion(*(_frozen(np.ascontiguousarray(x)) for x in (
        pose, vel, acc, ident.forces, ident.internal_direction, s, v, a)))


def desired_motion(robot: Robot, path: Any, trajectory: str, speed_scale: float,
                   amplitude_scale: float, dt: float, n_steps: int) -> DesiredMotion:
    """The desired motion of ``path`` (:func:`~pusupu.description.trajectory_file.desired_path`).

    Args:
        robot: The robot (controllers' model: the theory forces are its).
        path: The desired path of ``trajectory`` at these scales.
        trajectory: Its setting: a shipped name (then cached) or a file (computed each call).
        speed_scale: Its speed factor [-].
        amplitude_scale: Its amplitude factor [-].
        dt: Control period [s].
        n_steps: Control steps.

    Returns:
        The motion; the same object for the same (robot, shipped path, scales, dt, n_steps)
        while it is among the robot's last :data:`CACHE_PER_ROBOT`.
    """
    if trajectory not in TRAJECTORIES:
        return _compute(robot, path, dt, n_steps)
    key = (trajectory, float(speed_scale), float(amplitude_scale), float(dt), int(n_steps))
    with _LOCK:
        building = _BUILDING.setdefault(robot, {}).setdefault(key, threading.Lock())
    with building:  # outside _LOCK: threads build other keys in parallel
        with _LOCK:
            entries = _CACHE.setdefault(robot, OrderedDict())
            hit = entries.get(key)
            if hit is not None:
                entries.move_to_end(key)
                return hit
        motion = _compute(robot, path, dt, n_steps)
        with _LOCK:
            entries = _CACHE.setdefault(robot, OrderedDict())
            entries[key] = motion
            while len(entries) > CACHE_PER_ROBOT:
                entries.popitem(last=False)
            _BUILDING[robot].pop(key, None)
    return motion
