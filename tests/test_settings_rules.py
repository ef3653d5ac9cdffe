"""SimulationSettings' cross-field rules at their bounds, their full messages, and the fields.

Each bound is probed on both sides with values whose ratio or difference is worked out by
hand in the comments (float64 round-off where it matters).
"""

from __future__ import annotations

import dataclasses

import pytest

from pusupu.errors import SettingError
from pusupu.schema import SETTINGS
from pusupu.simulation import SimulationSettings
from pusupu.simulation.settings import _declared, as_settings


def test_record_dt_may_be_up_to_1e9_steps_of_dt():
    """1e6 s of 1 ms is exactly 1e9 steps (1e6 / 1e-3 rounds to 1e9 in float64): accepted."""
    assert SimulationSettings(dt=1e-3, record_dt=1e6).record_dt == 1e6


def test_record_dt_a_multiple_of_dt_up_to_decimal_round_off():
    """A record_dt off a multiple of dt by decimal round-off only is a multiple.

    0.3 s over 10 us is 29999.999999999996 in float64: 3.6e-12 off 30000, far below the
    tolerance 1e-9 x 30000 = 3e-5 (a tolerance of 1e-9 / 30000 = 3.3e-14 would refuse it).
    """
    assert SimulationSettings(dt=1e-5, record_dt=0.3).record_dt == 0.3


def test_duration_short_of_one_period_by_round_off_only_is_accepted():
    """A duration of record_dt (1 - 1e-9) is one period up to round-off: accepted.

    The rule refuses only what is strictly shorter than that.
    """
    duration = 0.005 * (1 - 1e-9)
    assert SimulationSettings(duration=duration).duration == duration


def test_cross_field_refusals_carry_their_field_and_whole_reason():
    """Smith without a delay and reading (b) with preview: the field and the whole sentence."""
    with pytest.raises(SettingError) as info:
        SimulationSettings(smith=True)
    assert (info.value.field, info.value.reason) == (
        "smith", "true needs a delay > 0 s (the predictor compensates a delay)")
    with pytest.raises(SettingError) as info:
        SimulationSettings(controller="fuzzy-pi", reading="model-reference", delay=0.1,
                           delay_preview=True)
    assert (info.value.field, info.value.reason) == (
        "reading", "'model-reference' takes the T-S estimate on the measured pose as reference "
        "and feed-forward, which cannot be sent ahead: it excludes delay_preview")
    assert str(info.value).startswith("reading: 'model-reference' takes")


def test_delay_preview_is_refused_only_with_the_fuzzy_pis_model_reference():
    """Only fuzzy-PI with 'model-reference' excludes delay_preview.

    Preview with reading (a) of the fuzzy-PI, or with force-PI (which ignores the reading), is
    a valid combination.
    """
    assert SimulationSettings(controller="fuzzy-pi", reading="model-feedback", delay=0.1,
                              delay_preview=True).delay_preview
    assert SimulationSettings(controller="force-pi", reading="model-reference", delay=0.1,
                              delay_preview=True).delay_preview


def test_a_settings_field_is_declared_by_its_schema_option():
    """A field carries its option (type, unit, domain) and the option's default: dt 1 ms."""
    f = _declared("dt")
    assert f.default == 1e-3
    assert f.metadata["option"] is SETTINGS["dt"]
    fields = {x.name: x for x in dataclasses.fields(SimulationSettings)}
    assert fields["record_dt"].default == 0.005
    assert fields["record_dt"].metadata["option"] is SETTINGS["record_dt"]


def test_settings_of_another_type_are_refused_under_the_name_settings_by_default():
    """as_settings() names the argument 'settings' unless told otherwise, and says the type."""
    with pytest.raises(SettingError, match=r"^settings: expected a SimulationSettings \(or "
                                           r"None\), got str 'fuzzy-pi'$"):
        as_settings("fuzzy-pi")
