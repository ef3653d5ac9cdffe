"""The all-position baseline fights a geometric misfit; the internal-force PI along n stops it.

Controller ``position`` servos all six sliders to the nominal inverse kinematics; on a plant
whose rail 1 sits 0.3 mm further out the rigid closures cannot follow all six references, and
the speed loops' integrators build internal force along n. Controller ``internal-force`` adds a
PI on n . F applied only along n: it holds the internal force near zero and, since a force
along n is balanced inside the rigid mechanism, leaves the platform where it was.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from pusupu.errors import SettingError
from pusupu.simulation import SimulationSettings, internal_force, run_metrics, simulate
from pusupu.simulation.engines import resolve_engine

DURATION = 2.0


def _misfit(robot, mm: float = 0.3):
    """The robot with rail 1 moved radially outward by ``mm`` millimetres."""
    rail = robot.rail_xy.copy()
    rail[0] *= 1.0 + 1e-3 * mm / np.linalg.norm(rail[0])
    return dataclasses.replace(robot, rail_xy=rail)


@pytest.fixture(scope="module")
def runs(robot):
    out = {}
    for ctl in ("position", "internal-force"):
        for plant in ("nominal", "misfit"):
            pr = _misfit(robot) if plant == "misfit" else None
            out[ctl, plant] = simulate(robot, SimulationSettings(controller=ctl,
                                                                 duration=DURATION),
                                       plant_robot=pr, engine="python")
    return out


def test_on_the_nominal_plant_both_track_without_internal_force(robot, runs):
    """Nominal geometry: the six servos agree, the internal force stays a few newtons."""
    hybrid = run_metrics(simulate(robot, SimulationSettings(controller="force-pi",
                                                            duration=DURATION)))
    for ctl in ("position", "internal-force"):
        m = run_metrics(runs[ctl, "nominal"])
        assert m.completed and m.peak_internal_force < 5.0
        assert m.max_position_error == pytest.approx(hybrid.max_position_error, rel=0.05)


def test_position_control_builds_internal_force_on_a_misfit(runs):
    """0.3 mm misfit: all-position control's internal force is hundreds of N and still grows."""
    n_f = np.abs(internal_force(runs["position", "misfit"]))
    t = runs["position", "misfit"].t
    assert n_f.max() > 300.0
    assert n_f[np.searchsorted(t, 2.0)] > n_f[np.searchsorted(t, 1.0)]  # the integrators ramp


def test_internal_force_pi_holds_it_down(runs):
    """The internal-force PI keeps n . F at a few newtons after the start-up transient."""
    pos, ifc = runs["position", "misfit"], runs["internal-force", "misfit"]
    late = ifc.t >= 1.0
    assert np.abs(internal_force(ifc))[late].max() < 0.02 * np.abs(internal_force(pos))[late].max()
    assert run_metrics(ifc).internal_force_rms < 0.2 * run_metrics(pos).internal_force_rms


def test_the_correction_along_n_does_not_move_the_platform(runs):
    """Position and internal-force runs have the same pose (nominal: 1e-8; misfit: 1e-5)."""
    for plant, tol in (("nominal", 1e-8), ("misfit", 1e-5)):
        a, b = runs["position", plant], runs["internal-force", plant]
        assert np.abs(a.pose_actual - b.pose_actual).max() < tol
    # ... while the internal force differs by hundreds of newtons on the misfit plant.
    d = internal_force(runs["position", "misfit"]) - internal_force(runs["internal-force",
                                                                          "misfit"])
    assert np.abs(d).max() > 300.0


def test_command6_records_the_internal_force_command(runs):
    """command6 is the PI's output lambda (internal-force) and 0 for the plain position control."""
    assert np.all(runs["position", "misfit"].command6 == 0.0)
    lam = runs["internal-force", "misfit"].command6
    assert lam[0] == 0.0 and np.abs(lam).max() > 100.0


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"delay": 0.2}, "delay"),
    ({"delay": 0.2, "smith": True}, "delay"),
    ({"excitation6": (0.1, 5.0)}, "excitation6"),
    ({"inertia_feedforward": True}, "inertia_feedforward"),
])
def test_branch6_options_are_refused_by_name(kwargs, field):
    """Options of the branch-6 force command are refused for the all-position controllers."""
    for ctl in ("position", "internal-force"):
        with pytest.raises(SettingError, match=field):
            SimulationSettings(controller=ctl, **kwargs)


def test_json_reports_the_internal_force(runs):
    """run_metrics' dict carries internal_force_rms_N and internal_force_peak_N."""
    d = run_metrics(runs["position", "misfit"]).to_dict()
    n_f = internal_force(runs["position", "misfit"])
    assert d["internal_force_peak_N"] == pytest.approx(np.abs(n_f).max())
    assert d["internal_force_rms_N"] == pytest.approx(np.sqrt(np.mean(n_f ** 2)))


def test_compiled_engine_runs_them(robot):
    """With no engine named the compiled engine runs both controllers, as the Python one does."""
    for ctl in ("position", "internal-force"):
        s = SimulationSettings(controller=ctl, duration=0.2, assembly_error=(0.3e-3, 1))
        assert resolve_engine(None, s) == "core"
        a, b = simulate(robot, s), simulate(robot, s, engine="python")
        for name in ("forces_actual", "command6", "pose_actual"):
            x, y = getattr(a, name), getattr(b, name)
            assert np.abs(x - y).max() <= 1e-9 * np.abs(y).max(), (ctl, name)


def test_cli_assembly_error_option(capsys):
    """`--assembly-error 0.3,1` is (0.3 mm in metres, seed 1); a bad value exits 2, named."""
    from pusupu.cli import main

    args = ["simulate", "--controller", "position", "--duration", "0.05", "--no-progress"]
    assert main([*args, "--assembly-error", "0.3,1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["settings"]["assembly_error"] == [pytest.approx(3e-4), 1]
    assert out["internal_force_peak_N"] > 10.0
    assert main([*args, "--assembly-error", "-1"]) == 2
    assert "--assembly-error: size" in capsys.readouterr().err
