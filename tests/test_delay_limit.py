"""Force-PI's K_I stability limit at a 0.2 s delay: the linear prediction against the robot."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from pusupu.errors import InputError, SettingError
from pusupu.simulation import SimulationSettings, simulate
from pusupu.studies.delay_limit import delay_limit_study

#: The issue's bound on the difference between the predicted and the simulated limit [-].
AGREEMENT = 0.10


@pytest.fixture(scope="module")
def study(robot):
    return delay_limit_study(robot, 0.2)


def test_predicted_and_simulated_limits_agree(study):
    """The two limits agree within 10 % and lie near pi / (2 tau) for the paper's small K_P."""
    assert abs(study.relative_difference) < AGREEMENT
    assert study.ki_limit_predicted == pytest.approx(study.quarter_wave, rel=0.2)


def test_the_sweep_is_consistent(study):
    """Margins, spectral radius and the simulated verdict agree away from the limit."""
    for r in study.rows:
        if r.ki < 0.8 * study.ki_limit_predicted:
            assert r.phase_margin > 0 and r.spectral_radius < 1 and not r.unstable
        if r.ki > 1.2 * study.ki_limit_predicted:
            assert r.phase_margin < 0 and r.spectral_radius > 1 and r.unstable
    paper = study.rows[0]  # the robot's own K_I (Table 4: 1.2 1/s)
    assert paper.delay_margin > study.delay  # the paper's gains need no predictor at 0.2 s


def test_bad_delay_is_refused(robot):
    """A delay of 0 s has no limit to find: a named error."""
    with pytest.raises(InputError, match="delay"):
        delay_limit_study(robot, 0.0)


def test_smith_json_carries_the_limits(capsys):
    """`pusupu smith --json`: the limits in 1/s, the margins, each compensator's metrics."""
    from pusupu.cli import main
    from pusupu.studies.delay_compensators import COMPENSATORS

    assert main(["smith", "--controller", "force-pi", "--duration", "0.3", "--json",
                 "--no-progress"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert math.isfinite(out["ki_limit_predicted"]) and math.isfinite(out["ki_limit_simulated"])
    assert out["stability_limit"]["sweep"][0]["phase_margin"] > 0
    assert out["margins"][0]["phase_margin_deg"] == out["stability_limit"]["sweep"][0][
        "phase_margin"]
    rows = out["compensators"]["rows"]
    assert [r["name"] for r in rows] == [c.name for c in COMPENSATORS]
    assert all({"E", "peak_internal_force_N", "settling_time_s"} <= set(r) for r in rows)
    assert out["compensators"]["ki"] > out["ki_limit_predicted"]
    assert out["robustness_controller"] == "force-pi" and {"hold", "zero"} <= set(out)
    (lit,) = out["paper_literal"]  # force-PI's only: the study's controller
    assert lit["controller"] == "force-pi"
    assert lit["rms_feedback_minus_undelayed_N"] < lit["rms_plant_minus_undelayed_N"]


def test_measurement_channel_limit_matches_the_loop(robot, study):
    """With the delay on the feedback the simulated limit is still the linear loop's one.

    A SISO loop's characteristic equation does not depend on where the delay sits.
    """
    meas = delay_limit_study(robot, 0.2, base=SimulationSettings(delay_channel="measurement"))
    assert meas.ki_limit_simulated == pytest.approx(study.ki_limit_predicted, rel=AGREEMENT)


def test_measurement_delay_acts_and_runs_in_the_compiled_engine(robot):
    """A feedback delay changes the run; the default engine (the compiled one) runs it."""
    base = SimulationSettings(controller="force-pi", delay=0.2, duration=1.0)
    on_feedback = dataclasses.replace(base, delay_channel="measurement")
    meas = simulate(robot, on_feedback)
    np.testing.assert_array_equal(meas.forces_actual,
                                  simulate(robot, on_feedback, engine="core").forces_actual)
    cmd = simulate(robot, base)
    free = simulate(robot, SimulationSettings(controller="force-pi", duration=1.0))
    assert np.abs(meas.forces_actual - cmd.forces_actual).max() > 0.1  # ~1 N over 1 s
    assert np.abs(meas.forces_actual - free.forces_actual).max() > 0.1


def test_preview_needs_a_delayed_command():
    """delay_preview with the delay on the feedback is refused by name."""
    with pytest.raises(SettingError, match="delay_preview"):
        SimulationSettings(delay=0.2, delay_channel="measurement", delay_preview=True)
