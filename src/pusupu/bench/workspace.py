"""Workspace benchmarks: classification and force maps per pose, and the report's study.

The results are checked first (the classification's verdict and cond(J_H) against
:func:`pusupu.description.kinematics.workspace_report` on the same poses), so a wrong answer cannot
produce a
fast number.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from pusupu.description.robot import load_robot
from pusupu.studies.workspace import workspace_study
from pusupu.workspace import (
    COARSE_CELLS,
    WorkspaceLimits,
    classify,
    orientation_box,
    pose_grid,
    workspace_map,
)

from .timing import median_seconds

COND_RTOL = 1e-9


def run(quick: bool = False) -> dict[str, float]:
    """Time the workspace layer; returns numbers with stable keys (us per pose, s)."""
    robot = load_robot()
    limits = WorkspaceLimits.from_geometry(robot.params.geometry)
    cells = COARSE_CELLS if quick else 40
    box = orientation_box(robot, limits)
    assert box is not None
    P = pose_grid(("x", "y", "z"), box, cells, robot.home_pose).poses
    plain = dataclasses.replace(limits, middle_min_length=None, middle_max_length=None)
    got, ref = classify(robot, P, plain), robot.workspace_report(P)
    assert np.array_equal(got.valid, ref.valid), "classification disagrees with workspace_report"
    v = got.valid
    assert np.allclose(got.condition[v], ref.condition[v], rtol=COND_RTOL, atol=0)
    repeat = 3 if quick else 5
    out: dict[str, float] = {"workspace_grid_poses": float(P.shape[0]),
                             "workspace_grid_valid": float(v.sum())}
    t_cls = median_seconds(functools.partial(classify, robot, P, limits), repeat)
    out["workspace_classify_us_per_pose"] = 1e6 * t_cls / P.shape[0]
    t_map = median_seconds(functools.partial(workspace_map, robot, P), repeat)
    out["workspace_map_us_per_pose"] = 1e6 * t_map / P.shape[0]
    out["workspace_map_us_per_valid_pose"] = 1e6 * (t_map - t_cls) / max(1, int(v.sum()))
    out["workspace_poses_per_s"] = P.shape[0] / t_map
    out["workspace_study_s"] = median_seconds(functools.partial(workspace_study, robot),
                                              max(1, repeat - 2))
    return out
