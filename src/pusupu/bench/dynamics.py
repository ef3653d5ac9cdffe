"""Dynamics benchmarks: Kane batch, Pinocchio closed-loop ID, rnea and constraintDynamics floors.

Every timed function's result is checked first (Kane against Pinocchio, the compiled Kane
against the numpy one), so a wrong answer cannot produce a fast number.

* ``kane_us_per_sample[_N...]``: the numpy Kane (the reference) per sample [us];
  ``kane_core_us_per_sample[_N...]``: the compiled one (``pusupu._core``), called from Python.
* ``rnea_us``: one ``pin.rnea`` called from Python; ``rnea_core_us``: one ``pinocchio::rnea``
  timed in C++ (no Python in the loop). ``kane_core_over_rnea`` = compiled Kane per sample over
  ``rnea_us``; ``kane_core_over_rnea_core`` the same over the C++ rnea.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin

from pusupu import compiled
from pusupu.description.robot import load_robot
from pusupu.description.trajectory import reference_trajectory
from pusupu.dynamics.kane import KaneModel
from pusupu.dynamics.pinocchio_model import PinocchioModel
from pusupu.simulation.core_scenario import core_plant

from .timing import median_seconds, ur5_rnea_us

AGREEMENT_TOL = 1e-9  # relative to max |u*|
CORE_TOL = 1e-12  # compiled vs numpy Kane, relative to max |u*| (tests/test_kane_core.py)


def run(quick: bool = False) -> dict[str, float]:
    """Time the dynamics layer; returns numbers with stable keys (us, ratios)."""
    robot = load_robot()
    kane = KaneModel(robot, engine="numpy")
    kane_core = KaneModel(robot, engine="core")
    pm = PinocchioModel(robot)
    tr = reference_trajectory(robot)
    n_check = 100 if quick else 1400
    ref = pm.inverse_dynamics(tr.pose[:n_check], tr.vel[:n_check], tr.acc[:n_check])
    got = kane.inverse_dynamics(tr.pose[:n_check], tr.vel[:n_check], tr.acc[:n_check])
    err = np.max(np.abs(ref.forces - got.forces)) / np.max(np.abs(ref.forces))
    assert err < AGREEMENT_TOL, f"Kane and Pinocchio disagree by {err:.2e} (relative)"
    idx = np.arange(1400) % tr.t.size
    core_err = (np.abs(kane_core.inverse_dynamics(tr.pose[idx], tr.vel[idx], tr.acc[idx]).forces
                       - kane.inverse_dynamics(tr.pose[idx], tr.vel[idx], tr.acc[idx]).forces)
                .max() / np.abs(ref.forces).max())
    assert core_err < CORE_TOL, f"compiled and numpy Kane disagree by {core_err:.2e}"

    out: dict[str, float] = {"kane_vs_pinocchio_rel_error": float(err),
                             "kane_core_vs_numpy_rel_error": float(core_err)}
    sizes = (1400,) if quick else (1400, 100_000)
    repeat = 3 if quick else 7
    for n in sizes:
        idx = np.arange(n) % tr.t.size
        P, V, A = tr.pose[idx], tr.vel[idx], tr.acc[idx]
        for model, key in ((kane, "kane"), (kane_core, "kane_core")):
            sec = median_seconds(functools.partial(model.inverse_dynamics, P, V, A), repeat)
            out[f"{key}_us_per_sample_N{n}"] = 1e6 * sec / n
    out["kane_us_per_sample"] = out["kane_us_per_sample_N1400"]
    out["kane_core_us_per_sample"] = out["kane_core_us_per_sample_N1400"]
    n_pin = 200 if quick else 1400
    sec = median_seconds(lambda: pm.inverse_dynamics(tr.pose[:n_pin], tr.vel[:n_pin],
                                                     tr.acc[:n_pin]), max(1, repeat // 2))
    out["pin_id_us_per_sample"] = 1e6 * sec / n_pin

    q, v, a = pm.full_state(tr.pose[:1], tr.vel[:1], tr.acc[:1])
    q, v, a = q[0], v[0], a[0]
    model, data = pm.model, pm.model.createData()
    number = 500 if quick else 5000
    out["rnea_us"] = 1e6 * median_seconds(lambda: pin.rnea(model, data, q, v, a), repeat, number)
    core = compiled.load()
    out["rnea_core_us"] = 1e6 * float(np.median(
        [core.rnea_seconds(core_plant(pm), q, v, a, number) for _ in range(repeat)]))
    u = ref.forces[0]
    fd = pm.forward_dynamics(q, v, u)
    assert np.max(np.abs(fd.acc - a)) < 1e-6 * max(1.0, np.abs(a).max())
    tau = pm.joint_torques(q, u)
    cm, cd = pm.constraint_models, pm.constraint_datas
    prox = pin.ProximalSettings(pm.settings.accuracy, pm.settings.mu, pm.settings.max_iter)
    cdata = pm.model.createData()
    pin.initConstraintDynamics(pm.model, cdata, cm, cd)
    ddq = pin.constraintDynamics(pm.model, cdata, q, v, tau, cm, cd, prox)
    assert np.max(np.abs(ddq - a)) < 1e-6 * max(1.0, np.abs(a).max())
    out["constraint_dynamics_us"] = 1e6 * median_seconds(
        lambda: pin.constraintDynamics(pm.model, cdata, q, v, tau, cm, cd, prox), repeat,
        number // 5)
    out["forward_dynamics_wrapper_us"] = 1e6 * median_seconds(
        lambda: pm.forward_dynamics(q, v, u), repeat, number // 5)
    out["ur5_rnea_us"] = ur5_rnea_us(repeat, number)
    out["kane_over_rnea"] = out["kane_us_per_sample"] / out["rnea_us"]
    out["kane_core_over_rnea"] = out["kane_core_us_per_sample"] / out["rnea_us"]
    out["kane_core_over_rnea_core"] = out["kane_core_us_per_sample"] / out["rnea_core_us"]
    out["kane_core_speedup"] = out["kane_us_per_sample"] / out["kane_core_us_per_sample"]
    if "kane_us_per_sample_N100000" in out:
        out["kane_over_rnea_N100000"] = out["kane_us_per_sample_N100000"] / out["rnea_us"]
    out["pin_id_over_rnea"] = out["pin_id_us_per_sample"] / out["rnea_us"]
    out["rnea_over_ur5_rnea"] = out["rnea_us"] / out["ur5_rnea_us"]
    return out
