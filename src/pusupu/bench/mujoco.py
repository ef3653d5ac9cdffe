"""MuJoCo anchor: one ``mj_step`` of this mechanism, bare and with the project's servos in Python.

``mujoco_step_us`` is one control period on the MuJoCo plant written as a MuJoCo user would:
the project's own servo law (:class:`~pusupu.actuators.ActuatorBank`: five PMSM position servos
and the force-commanded branch 6 with its force PI) computed in Python, its forces put in
``qfrc_applied``, one ``mj_step``, the actuator update
(the one closed loop, :class:`pusupu.simulation.engines.python.ClosedLoop`, on the MuJoCo
plant of the project's scenario, timed step by step without the set-up).
``mujoco_bare_step_us`` is ``mj_step`` alone on the loaded mechanism.
``sim_over_mujoco`` is the project's :func:`~pusupu.simulation.simulate` per 1 ms step (its whole
wall time over the steps, as :mod:`pusupu.bench.simulation` reports it; here
``sim_1s_us_per_step``, the same 1 s force-PI run) over ``mujoco_step_us``, both measured in
this run; ``sim_over_mujoco_run`` compares whole runs (building included on both sides).
``core_over_mujoco`` / ``core_over_mujoco_bare``: the compiled engine's own loop per step (its
C++ clock, the same 1 s force-PI scenario) over ``mujoco_step_us`` / ``mujoco_bare_step_us``
(the issue's goal <= 1.0; moonshot: below the bare ``mj_step``).
``minimal_over_mujoco_bare``: the compiled loop per step on the minimal-coordinate plant
(``minimal_1s_step_us``, the same scenario, checked against the project's plant) over the bare
``mj_step`` (issue 28's goal <= 0.5), the median of per-round ratios measured back to back
(the two figures above are measured apart, so the machine's load moves their ratio). Before
any time counts, the MuJoCo run is checked against the project's plant (the tolerances of
``pusupu check --engine mujoco``). Without MuJoCo installed only ``mujoco_available = 0`` is
reported.
"""

from __future__ import annotations

import dataclasses
import statistics
import time

import numpy as np

from pusupu.description.robot import load_robot
from pusupu.errors import MissingDependencyError
from pusupu.simulation import SimulationSettings, build_scenario, simulate
from pusupu.simulation.engines import core

from .timing import median_seconds

#: Largest closure gap allowed after the bare-step timing (the robot held at rest) [m].
BARE_CLOSURE_MAX = 1e-5


def _servo_step_us(robot, settings: SimulationSettings, steps: int, repeat: int) -> float:
    """Median time of one servo + ``mj_step`` period over fresh runs of ``steps`` steps [us]."""
    from pusupu.simulation.engines.python import ClosedLoop

    times = []
    for _ in range(repeat):
        loop = ClosedLoop(build_scenario(robot, dataclasses.replace(settings, plant="mujoco")))
        t0 = time.perf_counter()
        for _ in range(steps):
            loop.step()
        times.append((time.perf_counter() - t0) / steps)
    return 1e6 * statistics.median(times)


def _bare_step_us(robot, repeat: int, number: int) -> float:
    """One ``mj_step`` with the static holding forces applied, at rest at home [us]."""
    from pusupu.dynamics import KaneModel
    from pusupu.peers.mujoco import MujocoPlant

    plant = MujocoPlant(robot)
    q, _, _ = robot.tree_state(robot.home_pose[None])
    plant.set_state(q[0])
    hold = KaneModel(robot).inverse_dynamics(robot.home_pose, np.zeros(5), np.zeros(5)).forces[0]
    plant.apply_slider_forces(hold)
    us = 1e6 * median_seconds(plant.bare_step, repeat, number)
    gap = plant.closure_gap()
    assert not plant.unstable() and gap < BARE_CLOSURE_MAX, f"bare run drifted: gap {gap:.3g} m"
    return us


def run(quick: bool = False) -> dict[str, float]:
    """Time the MuJoCo anchor and the project's step in the same run; returns us and ratios."""
    try:
        from pusupu.studies.cross_engine import CheckTolerances, loop_differences
    except MissingDependencyError:
        return {"mujoco_available": 0.0}
    robot = load_robot()
    duration = 1.0
    s = SimulationSettings(controller="force-pi", duration=duration)
    steps = int(round(duration / s.dt))
    repeat = 3 if quick else 7

    ours = simulate(robot, s)
    on_mujoco = dataclasses.replace(s, plant="mujoco")
    theirs = simulate(robot, on_mujoco)
    tol = CheckTolerances()
    d = loop_differences(theirs, ours)
    assert theirs.completed and ours.completed
    assert d["slider"] < tol.slider and d["internal"] < tol.internal, \
        f"MuJoCo and the project's plant disagree ({d}): a wrong run must not be timed"

    rounds = 1 if quick else 3
    walls = [simulate(robot, s).wall_s for _ in range(rounds)]
    mj_walls = [simulate(robot, on_mujoco).wall_s for _ in range(rounds)]
    out: dict[str, float] = {"mujoco_available": 1.0,
                             "mujoco_loop_slider_error_m": d["slider"],
                             "mujoco_loop_internal_error_N": d["internal"]}
    out["sim_1s_us_per_step"] = 1e6 * float(np.median(walls)) / steps
    out["mujoco_step_us"] = _servo_step_us(robot, s, steps // (4 if quick else 1), repeat)
    out["mujoco_bare_step_us"] = _bare_step_us(robot, repeat, 500 if quick else 3000)
    out["mujoco_servo_python_us"] = out["mujoco_step_us"] - out["mujoco_bare_step_us"]
    out["mujoco_run_us_per_step"] = 1e6 * float(np.median(mj_walls)) / steps
    out["sim_over_mujoco"] = out["sim_1s_us_per_step"] / out["mujoco_step_us"]
    out["sim_over_mujoco_bare"] = out["sim_1s_us_per_step"] / out["mujoco_bare_step_us"]
    out["sim_over_mujoco_run"] = out["sim_1s_us_per_step"] / out["mujoco_run_us_per_step"]
    sc = build_scenario(robot, s)  # the run checked above is this scenario on the core
    out["core_1s_step_us"] = 1e6 * float(np.median(
        [core.run_timed(sc)[1] / sc.n_steps for _ in range(repeat)]))
    out["core_over_mujoco"] = out["core_1s_step_us"] / out["mujoco_step_us"]
    out["core_over_mujoco_bare"] = out["core_1s_step_us"] / out["mujoco_bare_step_us"]
    # The same scenario on the minimal-coordinate plant, checked against the project's plant.
    sm = build_scenario(robot, dataclasses.replace(s, plant="minimal"))
    minimal = core.run(sm)
    assert minimal.divergence is None
    assert np.abs(minimal.sliders - core.run(sc).sliders).max() < tol.slider
    steps_us, ratios = [], []
    for _ in range(repeat):  # back to back, so that both see the same machine load
        steps_us.append(1e6 * core.run_timed(sm)[1] / sm.n_steps)
        ratios.append(steps_us[-1] / _bare_step_us(robot, 1, 500 if quick else 3000))
    out["minimal_1s_step_us"] = float(np.median(steps_us))
    out["minimal_over_mujoco_bare"] = float(np.median(ratios))
    return out
