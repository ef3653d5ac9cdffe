"""The reference engine's paths that the engine-agreement cases do not reach.

Limits equal to a run's peak (a limit is a maximum, not a divergence), a non-finite
configuration caught at the next record, the terminal progress bar, the plant left as it was
built after a run with friction, and the inertia feed-forward added after the PI.
"""

import io
import sys

import numpy as np
import pytest
import tqdm
from test_core_engine import _both

from pusupu.simulation import SimulationSettings, build_scenario
from pusupu.simulation.engines import core, python

SHORT = dict(controller="force-pi", duration=0.05, record_dt=1e-3)  # every step recorded


def _peak(robot, engine):
    """A 50-step run recorded at every step: its largest |force|, |current| and gap."""
    out = engine.run(build_scenario(robot, SimulationSettings(**SHORT)))
    assert out.divergence is None and out.t.size == 51
    return {"max_force_n": float(np.abs(out.forces[1:]).max()),
            "max_current_a": float(np.abs(out.currents[1:]).max()),
            "max_closure_m": float(out.closure[1:].max())}


@pytest.mark.parametrize("engine", [python, core], ids=["python", "core"])
def test_a_limit_equal_to_the_runs_peak_is_no_divergence(robot, engine):
    """A divergence is exceeding a bound: a limit at the run's own peak is no divergence.

    At the peak itself (each engine's own: they differ by ulps) the run completes; one ulp
    below it stops the run on that quantity, with the peak as the value.
    """
    peak = _peak(robot, engine)
    for limit, kind in (("max_force_n", "force"), ("max_current_a", "current"),
                        ("max_closure_m", "closure_residual")):
        at = build_scenario(robot, SimulationSettings(**SHORT, **{limit: peak[limit]}))
        assert engine.run(at).divergence is None, limit
        below = np.nextafter(peak[limit], 0.0)
        out = engine.run(build_scenario(robot, SimulationSettings(**SHORT, **{limit: below})))
        assert out.divergence is not None and out.divergence.kind == kind
        assert out.divergence.value == peak[limit]


def test_a_non_finite_configuration_stops_the_run_at_the_next_record(robot, monkeypatch):
    """A NaN configuration with finite forces is stopped by the record check.

    A passive joint's q turns NaN at step 3 while the forces stay finite: the run stops at
    t = 3 ms on "state", value NaN, no branch; samples 0-2 are kept.
    """
    sc = build_scenario(robot, SimulationSettings(**SHORT))
    pm = sc.plant.model
    advance, calls = pm.advance, []

    def poisoned(q, v, tau, dt):
        q, v = advance(q, v, tau, dt)
        calls.append(1)
        if len(calls) == 3:
            q = q.copy()
            q[sc.plant.middle_q[2]] = np.nan
        return q, v

    monkeypatch.setattr(pm, "advance", poisoned)
    out = python.run(sc)
    div = out.divergence
    assert (div.time, div.kind, div.branch) == (3e-3, "state", -1) and np.isnan(div.value)
    np.testing.assert_allclose(out.t, [0.0, 1e-3, 2e-3])


class _Terminal(io.StringIO):
    def isatty(self):
        return True


class _Bar(tqdm.tqdm):
    made: list = []

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        _Bar.made.append(self)


def test_progress_bar_on_a_terminal_counts_the_steps_and_clears(robot, monkeypatch):
    """With progress on a terminal, a bar over the run's steps; off by default.

    The bar is "simulate <controller>", in "step" units, redrawn at most every 0.25 s and
    removed when the run ends.
    """
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", duration=0.05))
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    monkeypatch.setattr(tqdm, "tqdm", _Bar)
    _Bar.made.clear()
    python.run(sc)
    assert terminal.getvalue() == "" and not _Bar.made  # the default: no bar
    python.run(sc, progress=True)
    (bar,) = _Bar.made
    assert (bar.total, bar.n, bar.desc, bar.unit) == (50, 50, "simulate force-pi", "step")
    assert bar.mininterval == 0.25 and bar.leave is False
    shown = terminal.getvalue()
    assert "simulate force-pi:" in shown and "/50 [" in shown
    assert shown.endswith("\r")  # leave=False: the bar line is cleared at the end


def test_a_run_with_friction_leaves_the_plant_as_built(robot):
    """Friction changes the armature per step; after the run the plant's model has its own."""
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", duration=0.05,
                                                  friction_viscous=300.0,
                                                  friction_coulomb=30.0))
    before = np.array(sc.plant.model.model.armature)
    python.run(sc)
    np.testing.assert_array_equal(np.array(sc.plant.model.model.armature), before)
    np.testing.assert_array_equal(before, sc.plant.armature)


def test_engines_agree_with_the_inertia_feedforward_after_the_pi(robot):
    """Both engines add the inertia feed-forward after the PI alike, and it moves the command.

    Without preview it is Scenario.branch6.inertia, not part of the PI's feed-forward.
    """
    s = SimulationSettings(controller="fuzzy-pi", duration=0.6, inertia_feedforward=True)
    assert np.abs(build_scenario(robot, s).branch6.inertia).max() > 0.0
    a, _ = _both(robot, s)
    plain, _ = _both(robot, SimulationSettings(controller="fuzzy-pi", duration=0.6))
    assert np.abs(a.command6 - plain.command6).max() > 1e-3  # [N]
