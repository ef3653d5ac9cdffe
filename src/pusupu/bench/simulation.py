"""Simulation benchmarks: the 7 s closed-loop scenario against its Pinocchio floor.

The floor is (number of steps) x (one ``pin.constraintDynamics`` call on the same plant),
measured in the same run; the result's correctness (closure residual, force error against the
theory, and for the compiled engine its equality with the reference engine) is asserted before
its time counts.

* ``sim_*``: :func:`simulate` with the Python reference engine (``engine="python"``), the
  figures before the compiled core; ``sim_over_floor`` against ``pin.constraintDynamics``
  called from Python.
* ``core_step_us`` / ``core_fuzzy_step_us``: the compiled engine's loop per 1 ms step (its own
  C++ clock, force-PI / fuzzy-PI); ``core_over_floor``: that over one ``constraintDynamics``
  timed in C++ on the scenario's own plant (``core_constraint_dynamics_floor_us``), the median
  of per-round ratios measured back to back; ``core_fuzzy_over_force``: fuzzy-PI step over
  force-PI step.
* ``core_sim_wall_s`` / ``core_fuzzy_sim_wall_s``: the whole :func:`simulate` with the core
  (scenario build, loop, result); ``sim_core_realtime_factor`` /
  ``sim_core_fuzzy_realtime_factor``: simulated over wall time.
* ``core_<variant>_over_<base>``: the compiled loop's step (its own ``loop_s`` per step) on a
  scenario with one option changed over the same scenario without it, the median of per-round
  ratios measured back to back (each pair first checked against the reference engine):
  ``errored`` (a plant with ``assembly_error = (0.3 mm, seed 1)``), ``saturation`` (the limits
  checked every step; on the nominal plant no drive reaches them), ``compliance``, ``wrench``
  (force-PI, over ``nominal``), and ``saturating_over_free`` (controller ``position`` on a plant
  with 1 A drives and rail 1 moved 1 mm out: drives on their limit, over the same run with
  ``saturation`` off).
* ``simulate_many_speedup_2threads`` (``_1thread``): N :func:`simulate` calls over one
  :func:`simulate_many` call of the same N scenarios on 2 (1) threads, the median of per-round
  ratios measured back to back (the results first checked equal, bit for bit);
  ``simulate_many_n``: N.
* ``core_build_s`` / ``core_convert_s`` / ``core_loop_s``: one 1 ms force-PI :func:`simulate`'s
  parts with the core (:func:`build_scenario`, its conversion to the core's input, the C++
  loop), medians; ``core_build_share``: build and conversion over the three.
* ``minimal_sim_wall_s``: the whole :func:`simulate` of the force-PI scenario on the minimal
  plant (scenario build from the cached desired motion, loop, result), median;
  ``sim_minimal_realtime_factor``: simulated over wall time (issue 28's goal >= 200 for 7 s).
* ``minimal_step_us``: the compiled loop per 1 ms step on the minimal-coordinate plant
  (``plant="minimal"``, force-PI, the same scenario as ``core_step_us``); ``minimal_over_core``:
  that over the Pinocchio plant's step, the median of per-round ratios measured back to back
  (the minimal run first checked against the reference engine and the Pinocchio plant);
  ``minimal_rk4_over_euler``: its RK4 step (``plant_integrator="rk4"``, checked against the
  reference engine) over its Euler step, per-round ratios back to back;
  ``minimal_vs_pinocchio_slider_m`` / ``minimal_vs_pinocchio_force_n``: the two plants' largest
  slider / screw-force difference at dt = 0.125 ms on the agreement study's force-PI scenario
  (:func:`pusupu.studies.plant_agreement.plant_agreement`).
"""

from __future__ import annotations

import dataclasses
import functools
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from pusupu import compiled
from pusupu.description.robot import load_robot
from pusupu.dynamics import PinocchioModel
from pusupu.io import OutputFolder
from pusupu.report import REPORT_FILES, write_report
from pusupu.report.stage_figures import StageFigures
from pusupu.simulation import (
    SimulationResult,
    SimulationSettings,
    build_scenario,
    run_metrics,
    simulate,
    simulate_many,
)
from pusupu.simulation.core_scenario import core_plant, core_scenario
from pusupu.simulation.engines import core, python
from pusupu.studies.plant_agreement import plant_agreement
from pusupu.studies.reproduction import reproduce

from .timing import median_seconds


def _constraint_dynamics_us(robot, repeat: int, number: int) -> float:
    pm = PinocchioModel(robot, slider_armature=robot.params.motor.reflected_inertia)
    q, v, _ = pm.full_state(robot.home_pose[None])
    q, v = q[0], v[0]
    tau = pm.joint_torques(q, np.full(6, 183.0))
    data = pm.model.createData()
    cm, cd = pm.constraint_models, pm.constraint_datas
    prox = pin.ProximalSettings(pm.settings.accuracy, pm.settings.mu, pm.settings.max_iter)
    pin.initConstraintDynamics(pm.model, data, cm, cd)
    assert np.all(np.isfinite(pin.constraintDynamics(pm.model, data, q, v, tau, cm, cd, prox)))
    return 1e6 * median_seconds(
        lambda: pin.constraintDynamics(pm.model, data, q, v, tau, cm, cd, prox), repeat, number)


#: Compiled vs reference engine, relative to each signal's largest |value| (the equality test's).
ENGINE_TOL = 1e-9


def _check_run(res) -> None:
    m = run_metrics(res)
    assert res.completed and m.max_closure_residual < 1e-6
    assert np.all(m.E < 10.0), f"force error {m.E} N: a wrong run must not be timed"


def _core(robot, duration: float, rounds: int, number: int) -> dict[str, float]:
    """The compiled engine on both controllers; checked against the reference engine first."""
    out: dict[str, float] = {}
    ratios = []
    for ctl, key in (("force-pi", "core"), ("fuzzy-pi", "core_fuzzy")):
        s = SimulationSettings(controller=ctl, duration=duration)
        sc = build_scenario(robot, s)
        ref, (got, _) = python.run(sc), core.run_timed(sc)
        assert got.divergence is None and got.t.size == ref.t.size
        for name in ("pose", "sliders", "forces", "command6", "currents"):
            a, b = getattr(ref, name), getattr(got, name)
            assert np.abs(a - b).max() <= ENGINE_TOL * np.abs(a).max(), name
        _check_run(simulate(robot, s))
        p = sc.plant
        tau = np.zeros(p.model.model.nv)
        tau[p.slider_v] = sc.initial_forces
        floor = functools.partial(compiled.load().constraint_dynamics_seconds,
                                  core_plant(p.model), p.q0, p.v0, tau, number)
        steps, floors = [], []
        for _ in range(rounds):  # back to back, so that both see the same machine load
            steps.append(core.run_timed(sc)[1] / sc.n_steps)
            floors.append(floor())
            if key == "core":
                ratios.append(steps[-1] / floors[-1])
        out[f"{key}_step_us"] = 1e6 * float(np.median(steps))
        if key == "core":
            out["core_constraint_dynamics_floor_us"] = 1e6 * float(np.median(floors))
        walls = [simulate(robot, s).wall_s for _ in range(rounds)]
        out[f"{key}_sim_wall_s"] = float(np.median(walls))
        out[f"sim_{key}_realtime_factor"] = duration / out[f"{key}_sim_wall_s"]
    out["core_over_floor"] = float(np.median(ratios))
    out["core_fuzzy_over_force"] = out["core_fuzzy_step_us"] / out["core_step_us"]
    return out


def _weak_misfit(robot):
    """The plant with 1 A drives and rail 1 moved 1 mm out (its drives saturate)."""
    p = robot.params
    weak = type(robot).from_params(dataclasses.replace(
        p, motor=dataclasses.replace(p.motor, peak_current=1.0)))
    rail = weak.rail_xy.copy()
    rail[0] *= 1.0 + 1e-3 / np.linalg.norm(rail[0])
    return dataclasses.replace(weak, rail_xy=rail)


#: The option changed, per key: (key, controller, the option, on the 1 A / 1 mm plant).
_VARIANTS: tuple[tuple[str, str, dict[str, Any], bool], ...] = (
    ("core_errored_over_nominal", "force-pi", {"assembly_error": (0.3e-3, 1)}, False),
    ("core_saturation_over_nominal", "force-pi", {"saturation": True}, False),
    ("core_compliance_over_nominal", "force-pi", {"compliance": True}, False),
    ("core_wrench_over_nominal", "force-pi", {"wrench": (20.0, -10.0, -50.0, 2.0, -1.0, 3.0)},
     False),
    ("core_saturating_over_free", "position", {"saturation": True}, True),
)


def _core_variants(robot, duration: float, rounds: int) -> dict[str, float]:
    """The compiled step with one option changed over the step without it (same run)."""
    out: dict[str, float] = {}
    for key, ctl, variant, weak in _VARIANTS:
        plant = _weak_misfit(robot) if weak else None
        pair = [build_scenario(robot, SimulationSettings(controller=ctl, duration=duration,
                                                         **opts), plant_robot=plant)
                for opts in ({}, variant)]
        for sc in pair:  # a wrong run must not be timed
            ref, got = python.run(sc), core.run(sc)
            assert got.divergence is None and got.t.size == ref.t.size
            for name in ("pose", "sliders", "forces", "currents"):
                a, b = getattr(ref, name), getattr(got, name)
                assert np.abs(a - b).max() <= ENGINE_TOL * np.abs(a).max(), (key, name)
            assert np.array_equal(ref.saturated_steps, got.saturated_steps), key
        if weak:  # the saturating run does saturate
            assert core.run(pair[1]).saturated_steps.sum() > 0
        ratios = []
        for _ in range(rounds):  # back to back, so that both see the same machine load
            steps = [core.run_timed(sc)[1] / sc.n_steps for sc in pair]
            ratios.append(steps[1] / steps[0])
        out[key] = float(np.median(ratios))
    return out


#: The simulate_many benchmark's scenarios: a claim-map-like mix (both controllers, both
#: readings, two speeds), each varying what a sweep varies.
MANY_CASES = tuple(dict(controller=c, reading=r, speed_scale=v)
                   for c in ("fuzzy-pi", "force-pi") for r in ("model-feedback", "model-reference")
                   for v in (1.0, 2.0))


def _same(a: SimulationResult, b: SimulationResult) -> bool:
    """Every array of two results identical, bit for bit."""
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name))
               for f in dataclasses.fields(SimulationResult)
               if isinstance(getattr(a, f.name), np.ndarray))


def _many(robot, duration: float, rounds: int) -> dict[str, float]:
    """N single calls over one simulate_many call (1 and 2 threads), results checked first."""
    cases = [SimulationSettings(duration=duration, **kw) for kw in MANY_CASES]  # type: ignore[arg-type]
    singles = [simulate(robot, s) for s in cases]
    for threads in (1, 2):
        got = simulate_many(robot, cases, threads=threads)
        assert all(isinstance(g, SimulationResult) and _same(a, g)
                   for a, g in zip(singles, got, strict=True)), "simulate_many differs"
    ratios: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(rounds):  # back to back, so that all see the same machine load
        t0 = time.perf_counter()
        for s in cases:
            simulate(robot, s)
        single = time.perf_counter() - t0
        for threads in (1, 2):
            t0 = time.perf_counter()
            simulate_many(robot, cases, threads=threads)
            ratios[threads].append(single / (time.perf_counter() - t0))
    return {"simulate_many_n": float(len(cases)),
            "simulate_many_speedup_1thread": float(np.median(ratios[1])),
            "simulate_many_speedup_2threads": float(np.median(ratios[2]))}


def _build_share(robot, duration: float, rounds: int) -> dict[str, float]:
    """The parts of one simulate call with the core: build, conversion, loop [s]."""
    s = SimulationSettings(controller="force-pi", duration=duration)
    _check_run(simulate(robot, s))
    build, convert, loop = [], [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        sc = build_scenario(robot, s)
        t1 = time.perf_counter()
        csc = core_scenario(sc)
        t2 = time.perf_counter()
        raw = compiled.load().run_closed_loop(csc)
        assert raw["divergence"] is None
        build.append(t1 - t0)
        convert.append(t2 - t1)
        loop.append(float(raw["loop_s"]))
    out = {"core_build_s": float(np.median(build)), "core_convert_s": float(np.median(convert)),
           "core_loop_s": float(np.median(loop))}
    out["core_build_share"] = (out["core_build_s"] + out["core_convert_s"]) / sum(out.values())
    return out
#: The minimal and the Pinocchio plant's sliders at dt = 1 ms [m] (docs/simulation.md: 3.5e-7
#: m on the agreement study's scenario, 7e-10 m on the nominal force-PI one).
PLANT_SLIDER_TOL = 1e-6


def _minimal(robot, duration: float, rounds: int) -> dict[str, float]:
    """The compiled minimal plant's step over the Pinocchio plant's, its RK4's over its Euler's.

    Also the minimal plant's agreement with the Pinocchio plant at the finest dt.
    """
    s = SimulationSettings(controller="force-pi", duration=duration)
    pair = [build_scenario(robot, dataclasses.replace(s, plant=kind))
            for kind in ("pinocchio", "minimal")]
    ref, got = python.run(pair[1]), core.run(pair[1])  # a wrong run must not be timed
    assert got.divergence is None and got.t.size == ref.t.size
    for name in ("pose", "sliders", "forces", "currents"):
        a, b = getattr(ref, name), getattr(got, name)
        assert np.abs(a - b).max() <= ENGINE_TOL * np.abs(a).max(), name
    assert np.abs(got.sliders - core.run(pair[0]).sliders).max() < PLANT_SLIDER_TOL
    rk4 = build_scenario(robot, dataclasses.replace(s, plant="minimal", plant_integrator="rk4"))
    ref4, got4 = python.run(rk4), core.run(rk4)
    assert got4.divergence is None and got4.t.size == ref4.t.size
    for name in ("pose", "sliders", "forces", "currents"):
        a, b = getattr(ref4, name), getattr(got4, name)
        assert np.abs(a - b).max() <= ENGINE_TOL * np.abs(a).max(), name
    steps, ratios, rk4_ratios = [], [], []
    for _ in range(rounds):  # back to back, so that all three see the same machine load
        t = [core.run_timed(sc)[1] / sc.n_steps for sc in (*pair, rk4)]
        steps.append(t[1])
        ratios.append(t[1] / t[0])
        rk4_ratios.append(t[2] / t[1])
    minimal = dataclasses.replace(s, plant="minimal")
    _check_run(simulate(robot, minimal))
    wall = float(np.median([simulate(robot, minimal).wall_s for _ in range(rounds)]))
    finest = plant_agreement(robot, controllers=("force-pi",), dts=(1.25e-4,)).rows[0]
    assert finest.completed
    return {"minimal_sim_wall_s": wall, "sim_minimal_realtime_factor": duration / wall,
            "minimal_step_us": 1e6 * float(np.median(steps)),
            "minimal_over_core": float(np.median(ratios)),
            "minimal_rk4_over_euler": float(np.median(rk4_ratios)),
            "minimal_vs_pinocchio_slider_m": finest.slider_m,
            "minimal_vs_pinocchio_force_n": finest.force_n}


def run(quick: bool = False) -> dict[str, float]:
    """Time the closed-loop scenario (both controllers) and, unless quick, the reproduction."""
    robot = load_robot()
    duration = 1.0 if quick else 7.0
    out: dict[str, float] = {}
    for ctl, key in (("force-pi", "sim"), ("fuzzy-pi", "sim_fuzzy")):
        s = SimulationSettings(controller=ctl, duration=duration)
        simulate(robot, s, engine="python")  # warm-up: imports, T-S fit cache
        walls = []
        for _ in range(1 if quick else 3):
            res = simulate(robot, s, engine="python")
            _check_run(res)
            walls.append(res.wall_s)
        out[f"{key}_wall_s"] = float(np.median(walls))
        out[f"{key}_realtime_factor"] = duration / out[f"{key}_wall_s"]
    steps = int(round(duration / 1e-3))
    cd_us = _constraint_dynamics_us(robot, 3 if quick else 7, 300 if quick else 3000)
    out["sim_steps"] = float(steps)
    out["sim_duration_s"] = duration
    out["constraint_dynamics_floor_us"] = cd_us
    out["sim_floor_s"] = steps * cd_us * 1e-6
    out["sim_over_floor"] = out["sim_wall_s"] / out["sim_floor_s"]
    out["sim_us_per_step"] = 1e6 * out["sim_wall_s"] / steps
    out.update(_core(robot, duration, 3 if quick else 7, 300 if quick else 3000))
    out.update(_core_variants(robot, duration, 5 if quick else 15))
    out.update(_many(robot, duration, 3 if quick else 5))
    out.update(_build_share(robot, duration, 3 if quick else 7))
    out.update(_minimal(robot, duration, 5 if quick else 15))
    out["core_speedup_over_python"] = out["sim_us_per_step"] / out["core_step_us"]
    if not quick:
        with tempfile.TemporaryDirectory() as d:  # as `pusupu reproduce` runs it
            folder = OutputFolder(Path(d) / "reproduction", "reproduce", planned=REPORT_FILES)
            with folder, StageFigures(robot, folder.path, False, folder.run_id) as early:
                rep = write_report(reproduce(robot, on_stage=early), folder, early=early)
        for k, v in rep["stage_wall_s"].items():
            out[f"reproduce_{k.replace(' ', '_')}_s"] = float(v)
        out["reproduce_total_s"] = float(rep["total_wall_s"])
    return out
