"""The robot at a glance (``pusupu info``): parameters, home pose, margins, trajectory ranges."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..description.trajectory import reference_trajectory, validation_trajectory


@dataclass(frozen=True)
class TrajectoryInfo:
    """One reference trajectory's extent.

    Attributes:
        name: Trajectory name.
        samples: Number of samples.
        duration_s: Length [s].
        ranges: (min, max) of each task coordinate [m, rad].
        max_slider_speed_m_s: Largest slider speed [m/s].
        min_reach_margin_m: Smallest reach margin over the samples [m].
        max_cond_JH: Largest length-consistent cond(J_H) [-].
    """

    name: str
    samples: int
    duration_s: float
    ranges: dict[str, tuple[float, float]]
    max_slider_speed_m_s: float
    min_reach_margin_m: float
    max_cond_JH: float


@dataclass(frozen=True, eq=False)
class RobotInfo:
    """Parameters, derived quantities, the home configuration and the trajectories.

    Attributes:
        robot: The robot.
        home_sliders_m: Slider positions at home (6,) [m].
        home_link_elevation_deg: Link angles above the horizontal at home (6,) [deg].
        home_reach_margin_m: Reach margins at home (6,) [m].
        home_stroke_margin_m: Smallest distance to either rail end at home (6,) [m].
        home_cond_JH: Length-consistent cond(J_H) at home [-].
        trajectories: The reference and validation trajectories' extents.
        engine: Which closed-loop engine is active, and its build information.
    """

    robot: Robot
    home_sliders_m: np.ndarray
    home_link_elevation_deg: np.ndarray
    home_reach_margin_m: np.ndarray
    home_stroke_margin_m: np.ndarray
    home_cond_JH: float
    trajectories: tuple[TrajectoryInfo, ...]
    engine: dict[str, str]

    def to_dict(self) -> dict:
        """JSON-friendly dict (``pusupu info --json``)."""
        p = self.robot.params
        m = p.motor
        return {
            "parameters": {"source": p.source, "geometry": dataclasses.asdict(p.geometry),
                           "inertia": dataclasses.asdict(p.inertia),
                           "motor": dataclasses.asdict(m),
                           "controller": dataclasses.asdict(p.controller)},
            "derived": {"total_moving_mass_kg": self.robot.total_mass,
                        "force_per_amp_N_per_A": m.force_per_amp,
                        "reflected_rotor_inertia_kg": m.reflected_inertia,
                        "force_bound_N": m.force_bound},
            "home": {"pose": self.robot.home_pose.tolist(),
                     "sliders_m": self.home_sliders_m.tolist(),
                     "link_elevation_deg": self.home_link_elevation_deg.tolist(),
                     "reach_margin_m": self.home_reach_margin_m.tolist(),
                     "stroke_margin_m": self.home_stroke_margin_m.tolist(),
                     "cond_JH": self.home_cond_JH},
            "trajectories": {t.name: {k: v for k, v in dataclasses.asdict(t).items()
                                      if k != "name"} for t in self.trajectories},
            "engine": dict(self.engine),
        }

    def table(self) -> str:
        """The summary ``pusupu info`` prints: parameters, home, trajectories, engine."""
        p = self.robot.params
        g = p.geometry
        lines = [
            f"6PUS-UPU robot ({p.source})",
            f"  link L = {g.link_length} m, rails on R_A = {g.rail_radius} m at "
            f"{list(g.rail_azimuths_deg)} deg, hinges on r = {g.platform_radius} m at "
            f"{list(g.hinge_azimuths_deg)} deg",
            f"  moving mass {self.robot.total_mass:.2f} kg; force per amp "
            f"{p.motor.force_per_amp:.1f} N/A; reflected rotor inertia "
            f"{p.motor.reflected_inertia:.1f} kg per slider",
            f"home pose {np.array2string(self.robot.home_pose, precision=4)}",
            f"  sliders {np.array2string(self.home_sliders_m, precision=4)} m",
            f"  link elevation {np.array2string(self.home_link_elevation_deg, precision=2)} deg",
            f"  reach margin min {self.home_reach_margin_m.min() * 1e3:.1f} mm, stroke margin "
            f"min {self.home_stroke_margin_m.min() * 1e3:.1f} mm, cond(J_H) "
            f"{self.home_cond_JH:.3f}"]
        for t in self.trajectories:
            lines.append(f"trajectory '{t.name}': {t.samples} samples over {t.duration_s} s")
            for k, (lo, hi) in t.ranges.items():
                unit = "m" if k in ("x", "y", "z") else "rad"
                lines.append(f"  {k:>5}: [{lo:+.4f}, {hi:+.4f}] {unit}")
            lines.append(f"  max slider speed {t.max_slider_speed_m_s * 1e3:.1f} mm/s, min reach "
                         f"margin {t.min_reach_margin_m * 1e3:.1f} mm, max cond(J_H) "
                         f"{t.max_cond_JH:.3f}")
        e = self.engine
        lines.append(f"engine: {e['default']} (default); compiled core {e['core']}"
                     + (f", built against Pinocchio {e['core_pinocchio']} and Eigen "
                        f"{e['core_eigen']} with {e['core_compiler']} ({e['core_file']})"
                        if "core_pinocchio" in e else ""))
        return "\n".join(lines)


def robot_info(robot: Robot, engine: dict[str, str] | None = None) -> RobotInfo:
    """Summarise a robot.

    Args:
        robot: The robot.
        engine: The engine description to include (see :func:`pusupu.core_info`).
    """
    home = robot.home_pose
    rep = robot.workspace_report(home)
    mot = robot.motion(home)
    trajs = []
    for tr in (reference_trajectory(robot), validation_trajectory(robot)):
        r = robot.workspace_report(tr.pose)
        m = robot.motion(tr.pose, tr.vel, tr.acc)
        trajs.append(TrajectoryInfo(
            name=tr.name, samples=int(tr.t.size), duration_s=tr.spec.duration,
            ranges=tr.ranges(), max_slider_speed_m_s=float(np.abs(m.sliders_dot).max()),
            min_reach_margin_m=float(r.reach_margin.min()),
            max_cond_JH=float(r.condition.max())))
    return RobotInfo(
        robot=robot, home_sliders_m=mot.sliders[0],
        home_link_elevation_deg=np.degrees(np.arcsin(-mot.n[0, :, 2])),
        home_reach_margin_m=rep.reach_margin[0],
        home_stroke_margin_m=np.minimum(rep.stroke_low[0], rep.stroke_high[0]),
        home_cond_JH=float(rep.condition[0]), trajectories=tuple(trajs),
        engine=dict(engine or {}))
