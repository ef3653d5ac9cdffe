"""Sweeps on ``dask.distributed``: SPEC -> points -> closed-loop runs or workspaces -> table.

Importing this package does not import dask, pandas or matplotlib (they are imported by the
functions that need them). ``docs/sweep.md`` describes the SPEC format.
"""

from .claim import run_claim_point
from .claim_plots import claim_map_figure
from .command import handle
from .design import run_workspace_point, workspace_metrics
from .evaluate import run_point
from .plots import plot_sweep
from .points import (
    ClaimPoint,
    RobotVariation,
    SweepPoint,
    WorkspacePoint,
    WorkspaceSettings,
    expand_points,
    point_key,
)
from .result import PointResult
from .runner import SweepResult, compute_points, dask_client, local_cluster, run_sweep
from .spec import (
    GridAxis,
    ParameterInfo,
    PlotSpec,
    RandomAxis,
    SpecError,
    SweepSpec,
    load_spec,
    parse_spec,
)
from .store import PointStore, read_table

__all__ = [
    "ClaimPoint",
    "GridAxis",
    "ParameterInfo",
    "PlotSpec",
    "PointResult",
    "PointStore",
    "RandomAxis",
    "RobotVariation",
    "SpecError",
    "SweepPoint",
    "SweepResult",
    "SweepSpec",
    "WorkspacePoint",
    "WorkspaceSettings",
    "claim_map_figure",
    "compute_points",
    "dask_client",
    "expand_points",
    "handle",
    "load_spec",
    "local_cluster",
    "parse_spec",
    "plot_sweep",
    "point_key",
    "read_table",
    "run_claim_point",
    "run_point",
    "run_sweep",
    "run_workspace_point",
    "workspace_metrics",
]
