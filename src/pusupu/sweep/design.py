"""One workspace sweep point: a robot design's constant-orientation workspace, summarised.

:func:`run_workspace_point` is what a Dask worker runs for a point of a SPEC with
``[sweep] evaluate = "workspace"`` (:func:`pusupu.sweep.run_point` dispatches to it). Like the
simulation points, a failing design (e.g. its home pose out of reach) is a result with
``stable = False`` and the error, never an exception.
"""

from __future__ import annotations

import math
import os
import time
import warnings

import numpy as np

from ..description.robot import Robot
from ..workspace import constant_orientation_volume
from .points import WorkspacePoint
from .result import PointResult, worker_address
from .spec import WORKSPACE_METRICS


def _nan_metrics() -> dict[str, float]:
    return dict.fromkeys(WORKSPACE_METRICS, math.nan)


def workspace_metrics(robot: Robot, cells: int, accel: float) -> dict[str, float]:
    """Every :data:`~pusupu.sweep.spec.WORKSPACE_METRICS` column of one design (NaN if none).

    Args:
        robot: The design.
        cells: Cells per axis of the volume grid.
        accel: Scaled acceleration of the peak-force map [m/s^2].
    """
    vol = constant_orientation_volume(robot, cells, accel)
    stats = vol.stats()
    out: dict[str, float] = {}
    for k in WORKSPACE_METRICS:
        v = stats.get(k)
        out[k] = math.nan if v is None else float(v)
    # At home, whatever the limits: the design's own J_H (the home pose reaches, or
    # Robot.from_params would have refused the design).
    home = robot.motion(robot.home_pose, check=False)
    s = np.linalg.svd(home.jacobian[0] * robot.jacobian_scale, compute_uv=False)
    out["home_cond"] = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
    g = robot.params.geometry
    d = np.hypot(home.B[0, :, 0] - robot.rail_xy[:, 0], home.B[0, :, 1] - robot.rail_xy[:, 1])
    out["home_reach_margin_m"] = float((g.link_length - d).min())
    return out


def run_workspace_point(point: WorkspacePoint) -> PointResult:
    """Evaluate one design's workspace and summarise it (never raises for a failing design).

    Args:
        point: The point.

    Returns:
        Its metrics (:data:`~pusupu.sweep.spec.WORKSPACE_METRICS`), or its error with
        ``stable = False``; ``sim_wall_s`` is the wall time of the workspace evaluation.
    """
    t0 = time.perf_counter()
    key, worker, pid = point.key, worker_address(), os.getpid()
    caught: list[warnings.WarningMessage] = []
    eval_wall = math.nan
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            robot = Robot.from_params(point.design())
            t1 = time.perf_counter()
            metrics = workspace_metrics(robot, point.settings.cells, point.settings.accel)
            eval_wall = time.perf_counter() - t1
        out = PointResult(key=key, metrics=metrics, worker=worker, pid=pid)
    except Exception as exc:  # noqa: BLE001 - a failing design is a result, the sweep goes on
        out = PointResult(key=key, metrics=_nan_metrics(), stable=False,
                          error_type=type(exc).__name__, error=str(exc) or repr(exc),
                          worker=worker, pid=pid)
    text = " | ".join(dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in caught))
    return PointResult(key=out.key, metrics=out.metrics, stable=out.stable,
                       error_type=out.error_type, error=out.error, warnings=text,
                       wall_s=time.perf_counter() - t0, sim_wall_s=eval_wall, worker=out.worker,
                       pid=out.pid)
