"""Type stub of the compiled extension pusupu._core (src/core; see docs/core.md)."""

from typing import Any

import numpy as np

from pusupu.simulation.core_scenario import CorePlant, CoreScenario

pinocchio_version: str
eigen_version: str
compiler: str

def run_closed_loop(scenario: CoreScenario) -> dict[str, Any]:
    """Run a CoreScenario; the recorded arrays, T–S and saturation counts, divergence, loop time."""

def constraint_dynamics_seconds(plant: CorePlant, q: np.ndarray, v: np.ndarray,
                                tau: np.ndarray, number: int) -> float:
    """Seconds per constraintDynamics call on a CorePlant, timed in C++."""

def rnea_seconds(plant: CorePlant, q: np.ndarray, v: np.ndarray, a: np.ndarray,
                 number: int) -> float:
    """Seconds per rnea call on a CorePlant's tree, timed in C++."""

class Kane:
    """Kane's-method inverse dynamics with a robot's constants."""

    def __init__(self, *, gravity: float, platform_mass: float, platform_inertia: np.ndarray,
                 slider_mass: float, link_mass: float, link_inertias: np.ndarray,
                 link_axial_inertia: float, link_lengths: np.ndarray,
                 rail_z_offset: np.ndarray, middle_upper_mass: float,
                 middle_lower_mass: float, middle_upper_inertia: float,
                 middle_lower_inertia: float, middle_axial_inertia: float,
                 middle_upper_length: float, middle_lower_length: float, cross_mass: float,
                 cross_inertia: float, u_axes: np.ndarray, rail_xy: np.ndarray,
                 hinge_local: np.ndarray, min_reach_margin: float, slider_min: float,
                 slider_max: float, jacobian_scale: np.ndarray,
                 max_condition: float) -> None: ...
    def inverse_dynamics(
        self, pose: np.ndarray, vel: np.ndarray, acc: np.ndarray,
        force: np.ndarray | None = None, moment: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
        """(G (N, 5, 6), rhs (N, 5), u* (N, 6), n (N, 6), all samples pass the fast test)."""
    def slider_motion(self, pose: np.ndarray, vel: np.ndarray,
                      acc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(sliders, sliders_dot, sliders_ddot), (N, 6) each [m, m/s, m/s^2]."""
