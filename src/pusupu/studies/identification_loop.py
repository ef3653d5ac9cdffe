r"""Identified models in the closed loop on a mismatched plant (issue 29, item 4).

The plant differs from the nominal model the controllers were designed on: by default its
platform carries a tool of 10 % of the platform's mass and its sliders have viscous and Coulomb
friction (:class:`PlantMismatch`). Each model of :func:`~.identification.identify_from_data`,
fitted on a log of that plant (the ``pusupu simulate --log`` pipeline: the closed loop, its
sensors, the log file, the loader and its filter), then drives branch 6 on the reference
trajectory in one of two roles:

* ``"feedforward"``: force-PI (measured feedback), with the model's F6 along the desired path
  (pose, rates, accelerations) as the PI's setpoint F6* and its feed-forward. The nominal
  Kane model in this role is the paper's force-PI.
* ``"feedback"``: fuzzy-PI, the model on the *measured* pose as the PI's feedback and, as
  the setpoint, the same model along the path (so that a model which differs from the nominal
  one does not make the PI integrate that difference into an internal force). Models of the
  rates and accelerations are evaluated on the measured pose with the desired path's rates and
  accelerations at that instant (:class:`PathFeedback`); the physics model, too slow to call
  every millisecond, to first order about the path (value plus pose gradient by central
  differences times the pose deviation), an expansion the study checks against the model
  itself at the recorded poses (``linearisation_error_N``).

Scores (mean over the recorded samples, as Table 1's E):

* ``E_plant``: mean |F - F_plant*| per branch, F_plant* the **plant's** minimum-norm forces
  on the desired path (Kane's regressor with the plant's true parameters). This is Table 1's E
  with the theory of the robot that runs: the force it needs. Branch 6's E_plant is the
  issue's "branch-6 E"; the goal is that the identified feed-forward has a lower one than the
  nominal Kane feed-forward.
* ``E_nominal``: Table 1's E literally, against the nominal Kane forces (the run's
  ``forces_theory``). On a mismatched plant it scores agreement with a model known to be
  wrong: the nominal feed-forward sets branch 6 to exactly that force and wins it by
  construction.
* ``internal_peak_N``, ``internal_rms_N``: n^T F over the run (n of the desired path).
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import time
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..description.robot import Robot
from ..description.trajectory_file import desired_path
from ..dynamics import KaneModel
from ..errors import InputError
from ..identification import TSFuzzyModel
from ..identification.exceptions import IdentificationWarning
from ..measured_data import SG_ORDER, SG_WINDOW
from ..physics_regressor import PARAMETER_NAMES, nominal_parameters, parameter_forces
from ..sensor_log import NoiseFloor, SensorModels, measure, noise_floor, write_log
from ..simulation import ScenarioFailure, SimulationResult, SimulationSettings, simulate_many
from ..simulation.engines import get_engine, resolve_engine
from ..simulation.run import assemble
from ..simulation.scenario import Scenario, build_scenario
from .identification import DataIdentificationStudy, identify_from_data

#: Branch-6 models in the loop, in table order (``kane``: the nominal model, no fit).
LOOP_MODELS = ("kane", "physics", "lpv", "ts", "affine", "static")
#: Their labels.
LOOP_LABELS = {"kane": "Kane nominal", "physics": "physics regressor", "lpv": "LPV T–S",
               "ts": "T–S (pose)", "affine": "affine LS", "static": "Kane static"}
#: The models' roles in branch 6.
ROLES = ("feedforward", "feedback")
#: Relative step of the central differences of a model's pose gradient [-] (of each pose
#: coordinate's range over the path; 1e-3 of the ~0.03 m / 0.1 rad ranges).
GRADIENT_STEP = 1e-3
#: Control instants between two pose gradients (interpolated linearly in between).
GRADIENT_EVERY = 5
#: Models the feedback role evaluates to first order about the path (too slow per call).
LINEARISED = ("physics",)
#: Friction of the default mismatched plant: viscous [N s/m], Coulomb [N].
PLANT_VISCOUS = 200.0
PLANT_COULOMB = 5.0
#: The default plant's tool as a fraction of the platform's mass [-].
PLANT_TOOL_FRACTION = 0.1
#: The simulated plant of the training logs (``SimulationSettings.plant``): the Pinocchio
#: plant, the reference. The data-only models' pose gradients off the logged path are barely
#: determined by one path's log (docs/identification.md), so their runs as the feedback move
#: with differences in the log far below the sensors' noise: measured on the reference log,
#: the LPV T–S feedback's branch-6 E_plant is 18.8 N from this plant's log and 97.4 N from the
#: minimal plant's, whose sliders differ by less than 1e-6 m.
LOG_PLANT = "pinocchio"
#: The simulated plant of the loop runs: the minimal-coordinate plant, about a quarter of the
#: Pinocchio plant's step, the same equations in other coordinates (docs/simulation.md); with
#: the same models every branch-6 E_plant of the study is within 0.3 % of the Pinocchio
#: plant's (``tests/test_measured_identification.py`` checks the goal on both).
LOOP_PLANT = "minimal"


@dataclass(frozen=True)
class PlantMismatch:
    """How the simulated plant differs from the nominal model.

    Attributes:
        tool_mass: Point mass at the platform origin [kg] (``None``: 10 % of the robot's
            platform mass).
        friction_viscous: Viscous friction on each slider [N s/m].
        friction_coulomb: Coulomb friction on each slider [N] (tanh-smoothed, the plant's
            default 1 mm/s scale).
    """

    tool_mass: float | None = None
    friction_viscous: float = PLANT_VISCOUS
    friction_coulomb: float = PLANT_COULOMB

    def tool(self, robot: Robot) -> float:
        """The tool mass [kg]."""
        return (PLANT_TOOL_FRACTION * robot.params.inertia.platform_mass
                if self.tool_mass is None else float(self.tool_mass))

    def settings(self, robot: Robot, base: SimulationSettings) -> SimulationSettings:
        """``base`` with this plant's tool and friction."""
        return dataclasses.replace(base, tool_mass=self.tool(robot),
                                   friction_viscous=self.friction_viscous,
                                   friction_coulomb=self.friction_coulomb)

    def parameters(self, robot: Robot) -> np.ndarray:
        """The plant's true parameters (p,) in :data:`PARAMETER_NAMES` order.

        The tool sits at the platform origin, the platform's centre of mass, so it adds to the
        platform mass and nothing to its inertia there; the load cells read the screw force, so
        no rotor inertia (``reflected_mass`` 0).
        """
        theta = nominal_parameters(robot)
        theta[PARAMETER_NAMES.index("platform_mass")] += self.tool(robot)
        theta[PARAMETER_NAMES.index("friction_viscous")] = self.friction_viscous
        theta[PARAMETER_NAMES.index("friction_coulomb")] = self.friction_coulomb
        return theta

    def to_dict(self, robot: Robot) -> dict:
        """JSON-friendly dict."""
        return {"tool_mass_kg": self.tool(robot),
                "platform_mass_kg": robot.params.inertia.platform_mass + self.tool(robot),
                "friction_viscous_N_s_per_m": self.friction_viscous,
                "friction_coulomb_N": self.friction_coulomb}


@dataclass(frozen=True)
class TrainingRun:
    """A simulated log of the plant to identify the models on.

    Attributes:
        name: Label of the training set.
        trajectory: The run's desired trajectory.
        duration: Simulated time [s].
        record_dt: Logging period [s].
        window: Savitzky–Golay window of the loader [samples].
        order: Its polynomial order.
    """

    name: str
    trajectory: str
    duration: float
    record_dt: float
    window: int
    order: int


#: The held-out log of each simulated training set (10 s, the next seed's sensors).
TEST_TRAJECTORY = "validation"
#: The issue's goal on noisy logs: the physics model's held-out RMSE within this factor of the
#: noise floor [-].
FLOOR_GOAL = 1.2
#: The training logs: the task's own path (10 s, 200 Hz, the default filter), and the
#: built-in excitation (10 s, logged at 1 kHz, window 51 order 5, -3 dB at 33 Hz: its 0.6-1.8 Hz
#: harmonics need order 5, docs/identification.md).
TRAINING_RUNS = (TrainingRun("reference", "reference", 10.0, 0.005, SG_WINDOW, SG_ORDER),
                 TrainingRun("excitation", "excitation", 10.0, 0.001, 51, 5))


class PathFeedback:
    """A branch-6 model on the measured pose, with the desired path's rates at that instant.

    At control instant k, k the number of calls so far (both engines call the feedback once
    per control period, in order, at the start of the step: ``simulation.engines.python``,
    ``src/core/engine.cpp``), ``f(pose) = model(pose, vel[k], acc[k])``; or, ``linear``, its
    first-order expansion about the path, ``value[k] + gradient[k] . (pose - pose_ref[k])``
    (for a model too slow to call every millisecond: the physics regressor's 17 Kane columns
    take ~30 ms a state). Use a fresh object per run.

    Args:
        model: The model's F6 as a batch function of (pose, rate, acceleration) [N].
        pose_ref: The desired poses (n_steps + 1, 5) [m, rad].
        vel: The desired rates (n_steps + 1, 5) [m/s, rad/s].
        acc: The desired accelerations (n_steps + 1, 5) [m/s^2, rad/s^2].
        linear: Evaluate the first-order expansion instead of the model.
    """

    def __init__(self, model: F6Model, pose_ref: np.ndarray, vel: np.ndarray,
                 acc: np.ndarray, linear: bool = False):
        self.model, self.pose_ref, self.vel, self.acc = model, pose_ref, vel, acc
        self.value = model(pose_ref, vel, acc) if linear else None
        self.gradient = _gradient(model, pose_ref, vel, acc) if linear else None
        self.calls = 0

    def __call__(self, pose: np.ndarray) -> float:
        """F6 estimate [N] at the measured pose (5,) [m, rad] of the next control instant."""
        k = self.calls
        self.calls += 1
        q = np.asarray(pose, dtype=float)
        if self.gradient is None:
            return float(self.model(q[None], self.vel[k:k + 1], self.acc[k:k + 1])[0])
        assert self.value is not None
        return float(self.value[k] + self.gradient[k] @ (q - self.pose_ref[k]))

    def linear_at(self, idx: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """The first-order expansion at instants idx (M,) and poses (M, 5) [N]."""
        assert self.value is not None and self.gradient is not None
        return self.value[idx] + np.einsum("mj,mj->m", self.gradient[idx],
                                           poses - self.pose_ref[idx])


#: A branch-6 model as a batch function: (pose, rate, acceleration) each (N, 5) -> F6 (N,).
F6Model = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def _f6_models(robot: Robot, study: DataIdentificationStudy | None) -> dict[str, F6Model]:
    """Each model's F6 (minimum-norm / projected forces) as a batch function of the state."""
    kane = KaneModel(robot)

    def static(p: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        z = np.zeros_like(p)
        return kane.inverse_dynamics(p, z, z).forces[:, 5]

    out: dict[str, F6Model] = {
        "kane": lambda p, v, a: kane.inverse_dynamics(p, v, a).forces[:, 5],
        "static": static}
    if study is not None:
        out["physics"] = lambda p, v, a: study.physics.predict(p, v, a)[:, 5]
        out["lpv"] = lambda p, v, a: study.lpv.predict(p, v, a)[:, 5]
        out["ts"] = lambda p, v, a: study.ts.predict(p)[:, 5]
        out["affine"] = lambda p, v, a: study.affine.predict(p)[:, 5]
    return out


def _gradient(fn: F6Model, p: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Pose gradient (N, 5) of fn by central differences at every GRADIENT_EVERY-th state."""
    idx = np.unique(np.append(np.arange(0, p.shape[0], GRADIENT_EVERY), p.shape[0] - 1))
    span = np.ptp(p, axis=0)
    h = GRADIENT_STEP * np.where(span > 0, span, 1.0)
    g = np.empty((idx.size, 5))
    for j in range(5):
        dp = np.zeros(5)
        dp[j] = h[j]
        g[:, j] = (fn(p[idx] + dp, v[idx], a[idx]) - fn(p[idx] - dp, v[idx], a[idx])) / (2 * h[j])
    k = np.arange(p.shape[0])
    return np.stack([np.interp(k, idx, g[:, j]) for j in range(5)], axis=1)


@dataclass(frozen=True)
class LoopRun:
    """One branch-6 model in one role on the plant.

    Attributes:
        model: Key of :data:`LOOP_MODELS`.
        role: ``"feedforward"`` or ``"feedback"``.
        E_plant: Mean |F - F_plant*| per branch (6,) [N] (the plant's own min-norm forces).
        E_nominal: Mean |F - F_nominal*| per branch (6,) [N] (Table 1's literal E).
        E6_setpoint: Mean |F6 - F6*| [N], F6* the model's own setpoint.
        internal_peak: Largest |n^T F| [N].
        internal_rms: RMS of n^T F [N].
        linearisation_error: Largest |first-order feedback - model at the recorded pose| [N]
            (feedback role; NaN otherwise).
        completed: Whether the run reached its end.
        error: The divergence, if any.
    """

    model: str
    role: str
    E_plant: np.ndarray
    E_nominal: np.ndarray
    E6_setpoint: float
    internal_peak: float
    internal_rms: float
    linearisation_error: float
    completed: bool
    error: str = ""

    def to_dict(self) -> dict:
        """JSON-friendly dict."""
        return {"E_plant_N": self.E_plant.tolist(), "E_nominal_N": self.E_nominal.tolist(),
                "E6_plant_N": float(self.E_plant[5]), "E6_nominal_N": float(self.E_nominal[5]),
                "E6_setpoint_N": self.E6_setpoint, "internal_peak_N": self.internal_peak,
                "internal_rms_N": self.internal_rms,
                "linearisation_error_N": (None if np.isnan(self.linearisation_error)
                                          else self.linearisation_error),
                "completed": self.completed, "error": self.error}


@dataclass(frozen=True, eq=False)
class InLoopStudy:
    """Identified branch-6 models in the closed loop of a mismatched plant.

    Attributes:
        robot: The nominal model robot.
        plant: The plant's mismatch.
        trajectory: The loop's desired trajectory.
        runs: ``runs[set][model][role]``: set a training set's name (``"-"`` for the models
            with no fit: ``kane``, ``static``).
        identified: The identification study of each training set.
        floors: Per simulated training set, the physics model on its held-out log against
            that log's noise floor (:func:`~pusupu.sensor_log.noise_floor`).
        wall_s: Wall time of the study [s].
        log_plant: The simulated plant of the training logs (``SimulationSettings.plant``;
            ``None`` when the models came identified).
        loop_plant: The simulated plant of the loop runs.
    """

    robot: Robot = field(repr=False)
    plant: PlantMismatch
    trajectory: str
    runs: dict[str, dict[str, dict[str, LoopRun]]] = field(repr=False)
    identified: dict[str, DataIdentificationStudy] = field(repr=False)
    floors: dict[str, NoiseFloor] = field(repr=False)
    wall_s: float
    log_plant: str | None = LOG_PLANT
    loop_plant: str = LOOP_PLANT

    def baseline(self, role: str = "feedforward") -> LoopRun:
        """The nominal Kane model's run in ``role``."""
        return self.runs["-"]["kane"][role]

    def goal(self) -> dict[str, bool]:
        """Per training set: the physics feed-forward's branch-6 E_plant below the nominal's."""
        e0 = self.baseline().E_plant[5]
        return {s: bool(by["physics"]["feedforward"].E_plant[5] < e0)
                for s, by in self.runs.items() if s != "-" and "physics" in by}

    def to_dict(self) -> dict:
        """JSON-friendly dict (``pusupu identify --in-loop --json``, key ``in_loop``)."""
        return {
            "plant": self.plant.to_dict(self.robot), "trajectory": self.trajectory,
            "metric": "E_plant: Table 1's mean |F - F*| with F* the plant's own minimum-norm "
                      "forces on the desired path; E_nominal: against the nominal Kane "
                      "forces (Table 1 literally)",
            "runs": {s: {m: {r: run.to_dict() for r, run in by_r.items()}
                         for m, by_r in by_m.items()} for s, by_m in self.runs.items()},
            "training": {s: {"logs": [{k: v for k, v in log.items()
                                       if not (s in self.floors and k == "file")}
                                      for log in st.logs],
                             "platform_mass": st.physics.estimates()["platform_mass"].to_dict(),
                             "rmse_N": {m: {r: e.rmse.tolist() for r, e in by.items()}
                                        for m, by in st.errors.items()},
                             "mean_rmse_N": {m: {r: e.mean_rmse for r, e in by.items()}
                                             for m, by in st.errors.items()},
                             **({"noise_floor": self.floors[s].to_dict(),
                                 "goal_within_1_2x_floor": self.floors[s].ratio <= FLOOR_GOAL}
                                if s in self.floors else {})}
                         for s, st in self.identified.items()},
            "goal_feedforward_lowers_E6": self.goal(), "wall_s": self.wall_s,
            "plants": {"logs": self.log_plant, "loop": self.loop_plant},
        }

    def table(self) -> str:
        """Markdown: per model and role, branch-6 E (plant, nominal), the internal-force peak."""
        rows = ["| training set | branch-6 model | role | E6 plant [N] | E6 nominal [N] | "
                "E plant, mean of 6 [N] | peak internal force [N] |",
                "|---|---|---|---|---|---|---|"]
        for s, by_m in self.runs.items():
            for m, by_r in by_m.items():
                for r, run in by_r.items():
                    if not run.completed:
                        rows.append(f"| {s} | {LOOP_LABELS[m]} | {r} | diverged: {run.error} "
                                    "| | | |")
                        continue
                    rows.append(f"| {s} | {LOOP_LABELS[m]} | {r} | {run.E_plant[5]:.3f} | "
                                f"{run.E_nominal[5]:.3f} | {run.E_plant.mean():.3f} | "
                                f"{run.internal_peak:.2f} |")
        return "\n".join(rows)


def _training_logs(robot: Robot, plant: PlantMismatch, training: Sequence[TrainingRun],
                   log_plant: str, folder: Path, seed: int, threads: int | None
                   ) -> dict[str, tuple[DataIdentificationStudy, NoiseFloor]]:
    """Per training run: fit on its log, score on a held-out log (``TEST_TRAJECTORY``), floor.

    Every log's closed loop (the run's path with sensor seed ``seed + 2 i``, the held-out
    path with ``seed + 2 i + 1``) is one :func:`~pusupu.simulation.simulate_many` call; each
    goes through the sensors into a log file in ``folder``.

    Raises:
        PusupuError: A log's run failed (a divergence names its scenario).
    """
    runs = [(tr, traj, seed + 2 * i + j, folder / f"{tr.name}{'_test' if j else ''}.csv")
            for i, tr in enumerate(training)
            for j, traj in enumerate((tr.trajectory, TEST_TRAJECTORY))]
    settings = [plant.settings(robot, SimulationSettings(
        trajectory=traj, duration=tr.duration, record_dt=tr.record_dt, seed=sd,
        plant=log_plant)) for tr, traj, sd, _ in runs]
    results: list[SimulationResult] = []
    for (_, _, sd, path), entry in zip(runs, simulate_many(robot, settings, threads=threads),
                                         strict=True):
        if isinstance(entry, ScenarioFailure):
            raise entry.error
        write_log(path, measure(robot, entry.t, entry.sliders, entry.currents,
                                entry.forces_actual, SensorModels(seed=sd)))
        results.append(entry)
    out = {}
    for i, tr in enumerate(training):
        train, test = runs[2 * i][3], runs[2 * i + 1][3]
        res, sd = results[2 * i + 1], runs[2 * i + 1][2]
        study = identify_from_data(robot, [train], [test], window=tr.window, order=tr.order)
        floor = noise_floor(robot, res.t, res.sliders, res.currents, res.forces_actual,
                            SensorModels(seed=sd), study.physics.predict, tr.window, tr.order)
        out[tr.name] = (study, floor)
    return out


def _scenario(robot: Robot, settings: SimulationSettings, setpoint: np.ndarray,
              feedback: PathFeedback | TSFuzzyModel | None) -> Scenario:
    """The loop's scenario with branch 6's setpoint (n_steps + 1,) [N] replaced."""
    sc = build_scenario(robot, settings, feedback)
    b6 = dataclasses.replace(sc.branch6, reference=np.ascontiguousarray(setpoint))
    return dataclasses.replace(sc, branch6=b6)


def _run_all(scenarios: Sequence[Scenario], engine: str | None, threads: int | None
             ) -> list[SimulationResult]:
    """The scenarios' results in order, each as a single run gives it, on ``threads`` threads.

    The compiled loop releases the GIL between Python feedback calls.
    """
    def one(sc: Scenario) -> SimulationResult:
        run_engine = get_engine(resolve_engine(engine, sc.settings))
        t0 = time.perf_counter()
        out = run_engine(sc, False)
        return assemble(sc, out, time.perf_counter() - t0)

    n = min(len(scenarios), threads if threads is not None else (os.cpu_count() or 1))
    if n <= 1:
        return [one(sc) for sc in scenarios]
    with ThreadPoolExecutor(max_workers=n, thread_name_prefix="pusupu-in-loop") as pool:
        return list(pool.map(one, scenarios))


def _score(res: SimulationResult, record_every: int, setpoint: np.ndarray,
           plant_forces: np.ndarray) -> tuple[LoopRun, np.ndarray]:
    """A loop run's scores, and the control instants of its samples."""
    idx = np.arange(res.t.size) * record_every
    F = res.forces_actual
    lam = np.einsum("mk,mk->m", F, res.internal_direction)
    run = LoopRun(model="", role="", E_plant=np.abs(F - plant_forces[idx]).mean(axis=0),
                  E_nominal=np.abs(F - res.forces_theory).mean(axis=0),
                  E6_setpoint=float(np.abs(F[:, 5] - setpoint[idx]).mean()),
                  internal_peak=float(np.abs(lam).max()),
                  internal_rms=float(np.sqrt(np.mean(lam ** 2))),
                  linearisation_error=float("nan"), completed=res.completed, error=res.error)
    return run, idx


def in_loop_study(robot: Robot, plant: PlantMismatch | None = None,
                  training: Sequence[TrainingRun] = TRAINING_RUNS,
                  identified: dict[str, DataIdentificationStudy] | None = None,
                  trajectory: str = "reference", engine: str | None = None,
                  seed: int = 0, models: Sequence[str] = LOOP_MODELS,
                  duration: float | None = None, log_plant: str = LOG_PLANT,
                  loop_plant: str = LOOP_PLANT, threads: int | None = None) -> InLoopStudy:
    """Identify the models on logs of a mismatched plant, then run each in branch 6 on it.

    Args:
        robot: The nominal model (controllers, theory, identification's model robot).
        plant: The plant's mismatch (default: :class:`PlantMismatch`, 10 % heavier platform,
            200 N s/m and 5 N friction).
        training: The simulated training logs (each through ``simulate --log``'s sensors).
        identified: Instead of ``training``: models already identified, by set name (e.g.
            :func:`~.identification.identify_from_data` on a user's logs of the plant that
            ``plant`` describes).
        trajectory: The loop's desired trajectory.
        engine: Closed-loop engine (``None``: the default).
        seed: Seed of the training runs' sensors.
        models: The branch-6 models to run (keys of :data:`LOOP_MODELS`; ``kane`` always
            runs, as the baseline).
        duration: The loop's simulated time [s] (``None``: the trajectory's).
        log_plant: The simulated plant of the training logs (``SimulationSettings.plant``;
            default :data:`LOG_PLANT`).
        loop_plant: The simulated plant of the loop runs (default :data:`LOOP_PLANT`).
        threads: Simulation threads (``None``: the CPU count): the logs run through
            :func:`~pusupu.simulation.simulate_many`, the loop runs side by side. The numbers
            do not depend on it.

    Returns:
        The study. The T–S models' range warnings are silenced in the loop: the data-only
        models leave their training path there, and their errors say by how much.

    Raises:
        InputError: An unknown model in ``models``.
    """
    t_start = time.perf_counter()
    if unknown := set(models) - set(LOOP_MODELS):
        raise InputError(f"in-loop models: unknown {sorted(unknown)}; known: "
                         f"{', '.join(LOOP_MODELS)}")
    plant = PlantMismatch() if plant is None else plant
    floors: dict[str, NoiseFloor] = {}
    logged = identified is None
    if identified is None:
        with tempfile.TemporaryDirectory(prefix="pusupu-in-loop-") as tmp:
            logs = _training_logs(robot, plant, training, log_plant, Path(tmp), seed, threads)
        identified = {k: st for k, (st, _) in logs.items()}
        floors = {k: fl for k, (_, fl) in logs.items()}
    base = plant.settings(robot, SimulationSettings(trajectory=trajectory, duration=duration,
                                                    plant=loop_plant))
    spec = desired_path(robot, trajectory)
    sc0 = build_scenario(robot, dataclasses.replace(base, controller="force-pi"))
    t_all = np.arange(sc0.n_steps + 1) * sc0.dt
    p, v, a = spec.evaluate(t_all)
    plant_forces = parameter_forces(robot, plant.parameters(robot), p, v, a)
    sets: list[tuple[str, DataIdentificationStudy | None]] = [
        ("-", None), *identified.items()]
    jobs = []  # (set, model, f6, feedback of the feedback role, its scenarios)
    with warnings.catch_warnings():
        # The data-only models leave their training path here; their errors say by how much
        # (global filters: the loop's threads call the models too).
        warnings.simplefilter("ignore", IdentificationWarning)
        for set_name, study in sets:
            fns = _f6_models(robot, study)
            keys = [m for m in (("kane", "static") if study is None
                                else ("physics", "lpv", "ts", "affine"))
                    if m in models or m == "kane"]
            for m in keys:
                fn = fns[m]
                f6 = fn(p, v, a)
                feedback: PathFeedback | TSFuzzyModel
                if m == "ts" and study is not None:
                    feedback = study.ts[5]  # pose only: the engine evaluates its tables
                else:
                    feedback = PathFeedback(fn, p, v, a, linear=m in LINEARISED)
                pair = (_scenario(robot, dataclasses.replace(base, controller="force-pi"),
                                  f6, None),
                        _scenario(robot, dataclasses.replace(base, controller="fuzzy-pi"),
                                  f6, feedback))
                jobs.append((set_name, m, fn, f6, feedback, pair))
        results = _run_all([sc for *_, pair in jobs for sc in pair], engine, threads)
        runs: dict[str, dict[str, dict[str, LoopRun]]] = {s: {} for s, _ in sets}
        for k, (set_name, m, fn, f6, feedback, pair) in enumerate(jobs):
            ff, _ = _score(results[2 * k], pair[0].record_every, f6, plant_forces)
            fb, idx = _score(results[2 * k + 1], pair[1].record_every, f6, plant_forces)
            lin_err = float("nan")
            if isinstance(feedback, PathFeedback) and feedback.gradient is not None:
                poses = results[2 * k + 1].pose_actual
                lin_err = float(np.abs(feedback.linear_at(idx, poses)
                                       - fn(poses, v[idx], a[idx])).max())
            runs[set_name][m] = {
                "feedforward": dataclasses.replace(ff, model=m, role="feedforward"),
                "feedback": dataclasses.replace(fb, model=m, role="feedback",
                                                linearisation_error=lin_err)}
    return InLoopStudy(robot=robot, plant=plant, trajectory=trajectory, runs=runs,
                       identified=identified, floors=floors,
                       wall_s=time.perf_counter() - t_start,
                       log_plant=log_plant if logged else None, loop_plant=loop_plant)


@dataclass(frozen=True, eq=False)
class DataAndLoop:
    """``pusupu identify --in-loop``: the data study of ``--data`` (if any) and the loop.

    Attributes:
        data: The study of the user's logs (``--data``), or ``None``.
        loop: The in-loop study.
    """

    data: DataIdentificationStudy | None
    loop: InLoopStudy

    def to_dict(self) -> dict:
        """The data study's dict (``--data``) with the loop's under ``in_loop``."""
        return {**({} if self.data is None else self.data.to_dict()),
                "in_loop": self.loop.to_dict()}

    def table(self) -> str:
        """The data study's tables (``--data``), then the loop's."""
        return "\n\n".join([*([] if self.data is None else [self.data.table()]),
                              self.loop.table()])
