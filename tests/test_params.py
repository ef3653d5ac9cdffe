"""Parameter file loading and validation."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from pusupu.description.params import default_parameter_file, load_params
from pusupu.errors import ParameterError


def _write_variant(tmp_path: Path, old: str, new: str) -> Path:
    text = default_parameter_file().read_text()
    assert old in text
    p = tmp_path / "robot.toml"
    p.write_text(text.replace(old, new, 1))
    return p


def test_default_values_are_the_papers():
    """The shipped file holds the values of paper Tables 2, 3 and 4 in SI units."""
    p = load_params()
    assert p.inertia.platform_mass == 32.65 and p.inertia.slider_mass == 6.4
    assert p.inertia.link_mass == 5.8 and p.geometry.link_length == 0.371
    assert p.geometry.frame_radius == 0.5 and p.geometry.platform_radius == 0.135
    assert p.motor.inductance == 0.00027 and p.motor.resistance == 13.0
    assert p.controller.position_kp == 15.0 and p.controller.force_ki == 1.2
    assert math.isclose(p.motor.ks * 1e3, 5.0 / math.pi, rel_tol=1e-12)


def test_derived_motor_quantities():
    """Force per amp is K_e 2 pi / lead and the reflected rotor inertia J (2 pi / lead)^2."""
    m = load_params().motor
    assert math.isclose(m.force_per_amp, 0.617 * 2 * math.pi / 0.010, rel_tol=1e-12)
    assert math.isclose(m.reflected_inertia, 0.000188 * (2 * math.pi / 0.010) ** 2, rel_tol=1e-12)


def test_missing_field_names_file_and_field(tmp_path):
    """A missing field raises an error that names the file and the dotted field."""
    p = _write_variant(tmp_path, "link_length = 0.371", "")
    with pytest.raises(ParameterError) as info:
        load_params(p)
    assert str(p) in str(info.value) and "geometry.link_length" in str(info.value)
    assert info.value.field == "geometry.link_length"


def test_wrong_type_names_field(tmp_path):
    """A non-numeric value is rejected with the field's name."""
    p = _write_variant(tmp_path, "resistance = 13.0", 'resistance = "thirteen"')
    with pytest.raises(ParameterError, match="motor.resistance"):
        load_params(p)


def test_non_positive_mass_rejected(tmp_path):
    """A mass of zero is not a valid parameter."""
    p = _write_variant(tmp_path, "link_mass = 5.8", "link_mass = 0.0")
    with pytest.raises(ParameterError, match="inertia.link_mass"):
        load_params(p)


def test_unknown_field_rejected(tmp_path):
    """A misspelt field is reported rather than silently ignored."""
    p = _write_variant(tmp_path, "link_mass = 5.8", "link_mass = 5.8\nlink_mas = 5.8")
    with pytest.raises(ParameterError, match="link_mas"):
        load_params(p)


def test_malformed_toml_and_missing_file(tmp_path):
    """Broken TOML and a missing file both raise ParameterError naming the file."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[geometry\nlink_length = ")
    with pytest.raises(ParameterError, match="bad.toml"):
        load_params(bad)
    with pytest.raises(ParameterError, match="nope.toml"):
        load_params(tmp_path / "nope.toml")


def test_wrong_list_length(tmp_path):
    """The rail azimuth list must hold six values."""
    p = _write_variant(tmp_path, "rail_azimuths_deg = [10.0, 110.0, 130.0, 230.0, 250.0, 350.0]",
                       "rail_azimuths_deg = [10.0, 110.0]")
    with pytest.raises(ParameterError, match="geometry.rail_azimuths_deg"):
        load_params(p)


def test_public_api_resolves_every_name():
    """Every name in pusupu.__all__ resolves from the one import, and __dir__ lists them."""
    import pusupu

    assert sorted(pusupu.__all__) == pusupu.__all__
    for name in pusupu.__all__:
        assert getattr(pusupu, name) is not None, name
    assert set(dir(pusupu)) == set(pusupu.__all__)
    with pytest.raises(AttributeError, match="no attribute"):
        _ = pusupu.not_a_name
