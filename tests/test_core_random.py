"""The compiled loop on random scenarios: odd steps, NaN references, divergent gains.

Hypothesis draws the scenario; the properties hold for any draw: the run returns (it never
crashes or hangs), its recorded arrays agree in length, a completed run recorded every sample,
and no NaN or inf is ever recorded (a non-finite state stops the run with a divergence
instead). ``.ci/sanitize`` runs this file against the core built with AddressSanitizer and
UndefinedBehaviorSanitizer, where any out-of-bounds access, use after free or undefined
arithmetic in these paths aborts the run.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pusupu.compiled import load
from pusupu.options import ALL_POSITION_CONTROLLERS, CONTROLLERS
from pusupu.simulation import SimulationSettings, build_scenario
from pusupu.simulation.core_scenario import CoreScenario, core_scenario

#: Recorded arrays of the core's output dict and their row widths.
RECORDED = {"t": 1, "pose": 5, "sliders": 6, "forces": 6, "command6": 1, "currents": 6,
            "closure": 1}
#: Steps per random run (short: the sanitised build is several times slower).
STEPS = 40
#: What a divergence may be (pusupu.simulation.recording.Divergence.kind).
KINDS = ("state", "force", "current", "closure_residual", "exception")

_SCENARIOS: dict[tuple, CoreScenario] = {}


#: The delay variants of a scenario with a Smith predictor: (delay_channel, smith_filter [s]).
DELAYS = {"command": ("command", 0.0), "filtered": ("command", 0.01),
          "measurement": ("measurement", 0.01)}


def _scenario(robot, controller: str, dt: float, smith: bool,
              delay: str = "command") -> CoreScenario:
    """The core scenario of a short run (built once per distinct draw of these).

    With ``smith`` the scenario has a 3-step delay in the channel of ``DELAYS[delay]``, the
    predictor's model-error filter of its time constant, and records the predictor's feedback.
    """
    key = (controller, dt, smith, delay)
    if key not in _SCENARIOS:
        delayed = smith and controller not in ALL_POSITION_CONTROLLERS  # they have no branch 6
        channel, filt = DELAYS[delay] if delayed else ("command", 0.0)
        s = SimulationSettings(controller=controller, dt=dt, record_dt=dt, duration=STEPS * dt,
                               smith=delayed, delay=3 * dt if delayed else 0.0,
                               delay_channel=channel, smith_filter=filt)
        sc = build_scenario(robot, s)
        _SCENARIOS[key] = core_scenario(dataclasses.replace(sc, record_feedback=delayed))
    return _SCENARIOS[key]


def _with_nan(a: np.ndarray, row: int, column: int) -> np.ndarray:
    out = np.array(a, copy=True)
    if out.ndim == 1:
        out[row] = np.nan
    else:
        out[row, column % out.shape[1]] = np.nan
    out.flags.writeable = False
    return out


def _check(raw: dict, sc: CoreScenario) -> None:
    """The properties every run's output has."""
    m = raw["t"].size
    for name, width in RECORDED.items():
        a = raw[name]
        assert a.shape == ((m,) if width == 1 else (m, width)), name
        assert np.isfinite(a).all(), f"{name}: a non-finite value was recorded"
    assert 1 <= m <= sc.n_records
    fb = raw["feedback"]
    assert fb.shape == raw["model_output"].shape == ((m - 1,) if sc.record_feedback else (0,))
    assert np.isfinite(fb).all() and np.isfinite(raw["model_output"]).all()
    div = raw["divergence"]
    if div is None:
        assert m == sc.n_records
        assert raw["t"][-1] == pytest.approx(sc.n_steps * sc.dt, rel=1e-12)
    else:
        time, kind = div[0], div[1]
        assert kind in KINDS
        assert 0.0 < time <= sc.n_steps * sc.dt * (1 + 1e-12)
        assert raw["t"][-1] <= time


#: Odd control periods [s] (none divides the 5 ms recording period evenly).
ODD_DT = st.floats(min_value=3.1e-4, max_value=2.7e-3, allow_nan=False).map(
    lambda x: float(f"{x:.6g}"))


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(controller=st.sampled_from(CONTROLLERS), dt=ODD_DT, smith=st.booleans(),
       delay=st.sampled_from(list(DELAYS)),
       gain=st.floats(min_value=0.0, max_value=6.0), what=st.sampled_from(
           ("law_kp", "law_ki", "bank_position_kp", "bank_speed_gain", "internal_kp")))
def test_divergent_gains(robot, controller, dt, smith, delay, gain, what):
    """Gains up to 1e6 times their value either run or stop with a divergence, never NaN."""
    sc = _scenario(robot, controller, dt, smith, delay)
    value = getattr(sc, what)
    sc = dataclasses.replace(sc, **{what: (value if value else 1.0) * 10.0 ** gain})
    _check(load().run_closed_loop(sc), sc)


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(controller=st.sampled_from(CONTROLLERS), dt=ODD_DT, smith=st.booleans(),
       delay=st.sampled_from(list(DELAYS)),
       row=st.integers(min_value=1, max_value=STEPS), column=st.integers(0, 5),
       field=st.sampled_from(("slider_ref", "f6_reference", "f6_noise", "f6_inertia")))
def test_nan_references(robot, controller, dt, smith, delay, row, column, field):
    """A NaN in a signal the loop reads stops the run when it is read; none is recorded."""
    sc = _scenario(robot, controller, dt, smith, delay)
    sc = dataclasses.replace(sc, **{field: _with_nan(getattr(sc, field), row, column)})
    raw = load().run_closed_loop(sc)
    _check(raw, sc)
    if field == "slider_ref":  # every controller servoes its sliders to these every step
        assert raw["divergence"] is not None
        assert raw["divergence"][0] == pytest.approx(row * sc.dt, rel=1e-12)


def test_wrong_sizes_are_errors(robot):
    """An array of the wrong length is an error naming the field, not a read past its end."""
    sc = _scenario(robot, "force-pi", 1e-3, False)
    short = np.zeros(sc.n_steps)  # one control instant short
    short.flags.writeable = False
    with pytest.raises(ValueError, match="f6_reference: expected"):
        load().run_closed_loop(dataclasses.replace(sc, f6_reference=short))
