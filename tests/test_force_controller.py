"""Branch-6 force controller and the Smith model of branch 6."""

from __future__ import annotations

import numpy as np
import pytest

from pusupu.controllers import PIController, PIGains
from pusupu.controllers.force import ForceController, ForceGains, OffsetController
from pusupu.controllers.smith_model import branch6_linear_model
from pusupu.errors import InputError


def test_force_pi_equals_the_generic_pi():
    """The inlined scalar PI gives the same commands as PIController (backward Euler)."""
    rng = np.random.default_rng(41)
    ref, meas = rng.normal(size=200) * 50 + 180, rng.normal(size=200) * 50 + 180
    fc = ForceController(ForceGains(0.05, 1.2), 1e-3, entry="current")
    pi = PIController(PIGains(kp=0.05, ki=1.2), 1e-3)
    a = [fc.step(r, m) for r, m in zip(ref, meas, strict=True)]
    b = [float(pi.step(r, m)) for r, m in zip(ref, meas, strict=True)]
    assert np.allclose(a, b, rtol=0, atol=1e-12)


def test_feedforward_entry_adds_the_reference():
    """With the feed-forward entry the command is F6* plus the PI correction."""
    ff = ForceController(ForceGains(0.05, 1.2), 1e-3, entry="feedforward")
    cur = ForceController(ForceGains(0.05, 1.2), 1e-3, entry="current")
    for r, m in ((180.0, 175.0), (182.0, 181.0), (185.0, 186.5)):
        assert ff.step(r, m) == pytest.approx(r + cur.step(r, m), abs=1e-12)


def test_reset_and_initial_integral():
    """Reset restores the initial integral; zero error then gives the integral as command."""
    fc = ForceController(ForceGains(0.05, 1.2), 1e-3, entry="current", initial_integral=183.0)
    fc.step(200.0, 100.0)
    fc.reset()
    assert fc.step(50.0, 50.0) == pytest.approx(183.0)


def test_offset_controller():
    """The offset wrapper reports the command relative to the operating point."""
    fc = ForceController(ForceGains(0.0, 0.0), 1e-3)
    assert OffsetController(fc, 183.0).step(190.0, 0.0) == pytest.approx(7.0)


def test_bad_force_controller_inputs():
    """Unknown entries, bad periods and NaN feedback are rejected."""
    with pytest.raises(InputError, match="entry"):
        ForceController(ForceGains(0.05, 1.2), 1e-3, entry="torque")
    with pytest.raises(InputError, match="dt"):
        ForceController(ForceGains(0.05, 1.2), 0.0)
    with pytest.raises(InputError, match="non-finite"):
        ForceController(ForceGains(0.05, 1.2), 1e-3).step(1.0, float("nan"))


def test_branch6_model_unit_gain_and_fast(robot):
    """The branch-6 model has unit static gain, no direct feed-through, and settles in 50 ms."""
    m = branch6_linear_model(robot, 1e-3)
    assert m.strictly_proper and np.isclose(m.dc_gain()[0, 0], 1.0)
    x = np.zeros(m.a.shape[0])
    y = []
    for _ in range(60):
        y.append(float((m.c @ x)[0]))
        x = m.a @ x + m.b[:, 0]
    assert abs(y[50] - 1.0) < 0.02 and y[1] > 0.5


def test_the_gains_it_reports_are_the_gains_it_applies():
    """`gains` is what the controller applies.

    One step from a zero integral with the current entry is K_P e + K_I dt e, by hand from
    `controller.gains`.
    """
    fc = ForceController(ForceGains(0.3, 7.0), 2e-3, entry="current")
    g, e = fc.gains, 180.0 - 172.5
    assert fc.step(180.0, 172.5) == pytest.approx(g.kp * e + g.ki * 2e-3 * e, abs=1e-12)
    assert (g.kp, g.ki) == (0.3, 7.0)
