r"""The minimal-coordinate plant against the Pinocchio plant: agreement as dt shrinks.

Both plants take the same linearly implicit semi-implicit Euler step of the same mechanism, in
different coordinates (:class:`~pusupu.simulation.plants.MinimalPlant`: the pose and its rates;
:class:`~pusupu.simulation.plants.PinocchioPlant`: the 23-joint tree held by six
Baumgarte-stabilised closures). Each is first order, with its own O(dt) error, so their
difference must shrink at first order too: a difference that does not shrink would be a
modelling difference, not a discretisation one. :func:`plant_agreement` measures it on the
reference scenario (both hybrid controllers, 0.2 s delay with the Smith predictor, a plant with
a 0.3 mm assembly error and a 1.2x heavier platform) at dt = 1, 0.5, 0.25 and 0.125 ms.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..simulation import SimulationSettings, simulate
from ..simulation.settings import as_settings

#: Control periods of the study [s].
DTS = (1e-3, 5e-4, 2.5e-4, 1.25e-4)
#: The study's controllers (the paper's two hybrid schemes).
CONTROLLERS = ("fuzzy-pi", "force-pi")
#: Platform mass of the study's plant over the model's [-].
PLATFORM_FACTOR = 1.2
#: The study's scenario: 0.2 s delay with the Smith predictor, a 0.3 mm assembly error
#: (seed 1), the 7 s reference trajectory.
BASE = SimulationSettings(delay=0.2, smith=True, assembly_error=(0.3e-3, 1))


def heavier_plant(robot: Robot, factor: float = PLATFORM_FACTOR) -> Robot:
    """The robot with its platform mass times ``factor`` [-] (the study's plant)."""
    p = robot.params
    inertia = dataclasses.replace(p.inertia, platform_mass=factor * p.inertia.platform_mass)
    return Robot.from_params(dataclasses.replace(p, inertia=inertia))


@dataclass(frozen=True)
class AgreementRow:
    """One controller at one dt: the largest differences over the run, minimal vs Pinocchio.

    Attributes:
        controller: Branch-6 controller.
        dt: Control period and step [s].
        slider_m: Largest slider difference [m].
        position_m: Largest platform position difference [m].
        angle_rad: Largest alpha / beta difference [rad].
        force_n: Largest screw-force difference [N].
        completed: Both runs completed.
        minimal_s: Wall time of the minimal plant's run (:func:`simulate`'s) [s].
        pinocchio_s: Wall time of the Pinocchio plant's run [s].
    """

    controller: str
    dt: float
    slider_m: float
    position_m: float
    angle_rad: float
    force_n: float
    completed: bool
    minimal_s: float
    pinocchio_s: float


@dataclass(frozen=True)
class PlantAgreement:
    """The study: one :class:`AgreementRow` per controller and dt.

    Attributes:
        rows: Rows in the order controllers x dts.
        controllers: Controllers run.
        dts: Control periods run [s], largest first.
        duration: Simulated time of the longest reference run [s].
    """

    rows: tuple[AgreementRow, ...]
    controllers: tuple[str, ...]
    dts: tuple[float, ...]
    duration: float

    def rows_of(self, controller: str) -> tuple[AgreementRow, ...]:
        """The rows of one controller, largest dt first."""
        return tuple(r for r in self.rows if r.controller == controller)

    def orders(self, controller: str, field: str = "slider_m") -> np.ndarray:
        """Observed orders log2(d(dt) / d(dt/2)) of a difference between successive dts [-]."""
        d = np.array([getattr(r, field) for r in self.rows_of(controller)])
        ratio = np.array(self.dts[:-1]) / np.array(self.dts[1:])
        return np.log(d[:-1] / d[1:]) / np.log(ratio)

    def table(self) -> str:
        """The differences per controller and dt, and the observed slider order, as Markdown."""
        lines = ["| controller | dt [ms] | sliders [m] | position [m] | angles [rad] | "
                 "forces [N] | slider order |", "|---|---|---|---|---|---|---|"]
        for c in self.controllers:
            orders = ["-"] + [f"{o:.2f}" for o in self.orders(c)]
            for r, o in zip(self.rows_of(c), orders, strict=True):
                lines.append(f"| {c} | {r.dt * 1e3:g} | {r.slider_m:.2e} | {r.position_m:.2e} "
                             f"| {r.angle_rad:.2e} | {r.force_n:.2e} | {o} |")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """Plain dict (JSON-serialisable), with the observed orders."""
        return {"duration": self.duration, "dts": list(self.dts),
                "rows": [dataclasses.asdict(r) for r in self.rows],
                "orders": {c: {f: self.orders(c, f).tolist() for f in ("slider_m", "force_n")}
                           for c in self.controllers}}


def plant_agreement(robot: Robot, controllers: tuple[str, ...] = CONTROLLERS,
                    dts: tuple[float, ...] = DTS, base: SimulationSettings | None = None,
                    plant_robot: Robot | None = None, branch6_model=None,
                    engine: str | None = None) -> PlantAgreement:
    """Run each controller at each dt on both plants and compare the recorded signals.

    Args:
        robot: The model robot.
        controllers: Controllers to run.
        dts: Control periods [s] (each a divisor of the recording period).
        base: The scenario (``None``: :data:`BASE`); ``controller``, ``dt`` and ``plant`` are
            overridden.
        plant_robot: The plant (``None``: :func:`heavier_plant` of ``robot``).
        branch6_model: The fuzzy-PI's feedback model (``None``: the default fit).
        engine: Closed-loop engine of both plants (``None``: the default, the compiled one).

    Returns:
        The study.
    """
    b = BASE if base is None else as_settings(base, "base")
    plant = heavier_plant(robot) if plant_robot is None else plant_robot
    rows, duration = [], 0.0
    for ctl in controllers:
        for dt in dts:
            s = dataclasses.replace(b, controller=ctl, dt=dt, plant="pinocchio")
            ref = simulate(robot, s, branch6_model, plant_robot=plant, engine=engine)
            ours = simulate(robot, dataclasses.replace(s, plant="minimal"), branch6_model,
                            plant_robot=plant, engine=engine)
            n = min(ref.t.size, ours.t.size)
            duration = max(duration, round(float(ref.t[-1]), 9))
            rows.append(AgreementRow(
                controller=ctl, dt=dt,
                slider_m=float(np.abs(ours.sliders[:n] - ref.sliders[:n]).max()),
                position_m=float(np.abs(ours.pose_actual[:n, :3]
                                        - ref.pose_actual[:n, :3]).max()),
                angle_rad=float(np.abs(ours.pose_actual[:n, 3:] - ref.pose_actual[:n, 3:]).max()),
                force_n=float(np.abs(ours.forces_actual[:n] - ref.forces_actual[:n]).max()),
                completed=ref.completed and ours.completed,
                minimal_s=ours.wall_s, pinocchio_s=ref.wall_s))
    return PlantAgreement(rows=tuple(rows), controllers=tuple(controllers), dts=tuple(dts),
                          duration=duration)
