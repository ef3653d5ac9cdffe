"""pusupu: dynamics and force/position control of the 6PUS-UPU redundantly actuated robot.

``import pusupu`` gives the whole public API: the robot and its trajectories, the Kane and
Pinocchio models and the force allocation, the T–S identification, the closed-loop simulation
with its settings, result and metrics, and the errors. The names are resolved on first use
(PEP 562), so that ``import pusupu`` and the ``pusupu`` command start without importing the
dynamics stack (``pusupu --help`` in under 0.5 s); ``dir(pusupu)`` and ``pusupu.__all__`` list
them all.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._version import __version__

#: Public name -> the module that defines it.
_API = {
    # description and kinematics
    "Robot": "description.robot", "RobotParams": "description.params",
    "load_robot": "description.robot", "load_params": "description.params",
    "Trajectory": "description.trajectory", "TrajectorySpec": "description.trajectory",
    "reference_trajectory": "description.trajectory",
    "validation_trajectory": "description.trajectory",
    "random_states": "description.trajectory",
    "AssemblyErrors": "description.assembly", "parse_assembly_error": "description.assembly",
    "FileTrajectory": "description.trajectory_file",
    "load_trajectory": "description.trajectory_file",
    "save_trajectory": "description.trajectory_file",
    # dynamics and allocation
    "KaneModel": "dynamics", "PinocchioModel": "dynamics", "ConstraintSettings": "dynamics",
    "InverseDynamicsResult": "dynamics", "PlatformWrench": "dynamics",
    "AllocationResult": "dynamics", "distribute": "dynamics", "SliderFriction": "dynamics",
    # workspace
    "workspace_map": "workspace", "WorkspaceMap": "workspace", "WorkspaceLimits": "workspace",
    "constant_orientation_volume": "workspace", "GeometryVariation": "workspace",
    "literal_paper_params": "workspace",
    # identification
    "TSFuzzyModel": "identification", "BranchForceModels": "identification",
    "training_data": "force_data", "identification_sets": "force_data",
    "fit_default_models": "force_models", "LPVFuzzyModel": "identification",
    "PhysicsModel": "physics_regressor", "track_parameters": "physics_regressor",
    "MeasuredData": "measured_data", "MeasuredDataError": "measured_data",
    "load_measured_data": "measured_data", "SensorModels": "sensor_log",
    "identify_from_data": "studies.identification",
    # closed loop
    "SimulationSettings": "simulation", "SimulationResult": "simulation",
    "simulate": "simulation", "simulate_many": "simulation",
    "ScenarioFailure": "simulation", "build_scenario": "simulation", "Scenario": "simulation",
    "RunMetrics": "simulation", "Comparison": "simulation", "run_metrics": "simulation",
    "compare": "simulation", "error_parts": "simulation", "parity_fit": "simulation",
    # errors
    "PusupuError": "errors", "ParameterError": "errors", "InputError": "errors",
    "WorkspaceError": "errors", "ConvergenceError": "errors", "InfeasibleError": "errors",
    "DivergenceError": "errors", "CoreUnavailableError": "errors",
    "TrajectoryFileError": "errors", "AssemblyError": "errors",
}

__all__ = [
    "AllocationResult",
    "AssemblyError",
    "AssemblyErrors",
    "BranchForceModels",
    "Comparison",
    "ConstraintSettings",
    "ConvergenceError",
    "CoreUnavailableError",
    "DivergenceError",
    "FileTrajectory",
    "GeometryVariation",
    "InfeasibleError",
    "InputError",
    "InverseDynamicsResult",
    "KaneModel",
    "LPVFuzzyModel",
    "MeasuredData",
    "MeasuredDataError",
    "ParameterError",
    "PhysicsModel",
    "PinocchioModel",
    "PlatformWrench",
    "PusupuError",
    "Robot",
    "RobotParams",
    "RunMetrics",
    "Scenario",
    "ScenarioFailure",
    "SensorModels",
    "SimulationResult",
    "SimulationSettings",
    "SliderFriction",
    "TSFuzzyModel",
    "Trajectory",
    "TrajectoryFileError",
    "TrajectorySpec",
    "WorkspaceError",
    "WorkspaceLimits",
    "WorkspaceMap",
    "__version__",
    "build_scenario",
    "compare",
    "constant_orientation_volume",
    "distribute",
    "error_parts",
    "fit_default_models",
    "identification_sets",
    "identify_from_data",
    "literal_paper_params",
    "load_measured_data",
    "load_params",
    "load_robot",
    "load_trajectory",
    "parity_fit",
    "parse_assembly_error",
    "random_states",
    "reference_trajectory",
    "run_metrics",
    "save_trajectory",
    "simulate",
    "simulate_many",
    "track_parameters",
    "training_data",
    "validation_trajectory",
    "workspace_map",
]


def __getattr__(name: str) -> Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'pusupu' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # resolved once
    return value


def __dir__() -> list[str]:
    return __all__


if TYPE_CHECKING:  # what the lazy names resolve to, for type checkers and IDEs
    from .description.assembly import AssemblyErrors, parse_assembly_error
    from .description.params import RobotParams, load_params
    from .description.robot import Robot, load_robot
    from .description.trajectory import (
        Trajectory,
        TrajectorySpec,
        random_states,
        reference_trajectory,
        validation_trajectory,
    )
    from .description.trajectory_file import FileTrajectory, load_trajectory, save_trajectory
    from .dynamics import (
        AllocationResult,
        ConstraintSettings,
        InverseDynamicsResult,
        KaneModel,
        PinocchioModel,
        PlatformWrench,
        SliderFriction,
        distribute,
    )
    from .errors import (
        AssemblyError,
        ConvergenceError,
        CoreUnavailableError,
        DivergenceError,
        InfeasibleError,
        InputError,
        ParameterError,
        PusupuError,
        TrajectoryFileError,
        WorkspaceError,
    )
    from .force_data import identification_sets, training_data
    from .force_models import fit_default_models
    from .identification import BranchForceModels, LPVFuzzyModel, TSFuzzyModel
    from .measured_data import MeasuredData, MeasuredDataError, load_measured_data
    from .physics_regressor import PhysicsModel, track_parameters
    from .sensor_log import SensorModels
    from .simulation import (
        Comparison,
        RunMetrics,
        Scenario,
        ScenarioFailure,
        SimulationResult,
        SimulationSettings,
        build_scenario,
        compare,
        error_parts,
        parity_fit,
        run_metrics,
        simulate,
        simulate_many,
    )
    from .studies.identification import identify_from_data
    from .workspace import (
        GeometryVariation,
        WorkspaceLimits,
        WorkspaceMap,
        constant_orientation_volume,
        literal_paper_params,
        workspace_map,
    )
