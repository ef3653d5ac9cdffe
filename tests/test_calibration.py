"""The calibration study (issue 30): spec checks, the search, the distance, resume, re-runs.

* A bad SPEC is a named error before any run (unknown hypothesis, a bound outside the setting's
  domain, ...).
* The search finds a known minimum, and asks for the same points on every run.
* The distance is 0 on the paper's own numbers and ln 2 at a factor of 2 everywhere.
* A tiny calibration: rerun, it computes nothing; with stored points removed, it computes
  exactly those; a row's settings file re-run through ``pusupu compare --settings``
  reproduces the row's E values.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from pusupu.calibration import (
    HYPOTHESES,
    PAPER_E,
    Profile,
    distance,
    parse_calibration_spec,
    run_calibration,
)
from pusupu.calibration.run import sub_family_starts
from pusupu.calibration.search import family_seed, far_alternative, search
from pusupu.calibration.spec import load_calibration_spec
from pusupu.cli import main
from pusupu.errors import InputError
from pusupu.report.calibration_section import calibration_section, read_calibration
from pusupu.sweep import SpecError


@pytest.mark.parametrize("data, key, match", [
    ({"calibration": {"hypotheses": ["H9"]}}, "hypotheses", "unknown hypothesis 'H9'"),
    ({"calibration": {"hypotheses": ["H1", "H1"]}}, "hypotheses", "listed twice"),
    ({"calibration": {"combinations": [["H1", "Hx"]]}}, r"combinations\[0\]", "unknown"),
    ({"bounds": {"sensor_gain": [-1.0, 2.0]}}, "sensor_gain", "outside the setting's domain"),
    ({"bounds": {"sensor_bias": [5.0, 5.0]}}, "sensor_bias", "low < high"),
    ({"bounds": {"force_gain_scale": [1.0, "x"]}}, "force_gain_scale", r"\[low, high\]"),
    ({"bounds": {"dt": [1e-4, 1e-3]}}, r"\[bounds\] dt", "no hypothesis searches it"),
    ({"fixed": {"controller": "force-pi"}}, r"\[fixed\] controller", "both Table 1"),
    ({"fixed": {"sensor_bias": 3.0}}, r"\[fixed\] sensor_bias", "family H1 searches it"),
    ({"fixed": {"dt": -1.0}}, r"\[fixed\] dt", "expected a number > 0"),
    ({"calibration": {"initial": 1}}, "initial", r"integer in \[2, 4096\]"),
    ({"calibration": {"seeds": [-1]}}, "seeds", "integers >= 0"),
    ({"calibration": {"budget": 3}}, "budget", "unknown key"),
    ({"sweep": {}}, r"\[sweep\]", "unknown table"),
])
def test_a_bad_spec_is_a_named_error(data, key, match):
    with pytest.raises(SpecError, match=key) as info:
        parse_calibration_spec(data, "cal.toml")
    assert info.match(match) and str(info.value).startswith("cal.toml: ")


def test_the_default_spec_fits_every_hypothesis_within_its_declared_bounds():
    spec = parse_calibration_spec({"calibration": {"combinations": [["H1", "H3"]]}})
    assert [f.name for f in spec.families] == [*HYPOTHESES, "H1+H3"]
    joint = spec.families[-1]
    assert [p.name for p in joint.parameters] == ["sensor_bias", "sensor_gain",
                                                  "friction_coulomb", "friction_viscous"]
    h4 = spec.families[list(HYPOTHESES).index("H4")]
    assert h4.fixed["delay_initial"] == "zero"


def test_the_search_finds_a_known_minimum_and_repeats_its_points():
    target = np.array([0.3, 0.8])
    calls: list[np.ndarray] = []

    def f(u):
        calls.append(u.copy())
        return np.sum((u - target) ** 2, axis=1)

    trace = search(f, 2, 16, 4, 8, family_seed(0, "quadratic"))
    assert np.linalg.norm(trace.u[trace.best] - target) < 0.05
    assert trace.u.shape == (16 + 4 * 8, 2) and len(calls) == 5
    again = search(f, 2, 16, 4, 8, family_seed(0, "quadratic"))
    np.testing.assert_array_equal(again.u, trace.u)
    other = search(f, 2, 16, 4, 8, family_seed(0, "another"))
    assert not np.array_equal(other.u, trace.u)


def test_a_second_basin_as_deep_is_found_and_reported_and_a_shallow_one_is_not():
    a, b = np.array([0.2, 0.2]), np.array([0.8, 0.75])

    def two(depth_b):
        def f(u):
            return np.minimum(np.sum((u - a) ** 2, axis=1),
                              depth_b + np.sum((u - b) ** 2, axis=1))
        return f

    for depth_b, expect_alternative in ((0.0, True), (1.0, False)):
        f = two(depth_b)
        trace = search(f, 2, 16, 4, 8, family_seed(0, "two basins"), basins=2)
        assert trace.u.shape == (16 + 2 * 4 * 8, 2)
        best = trace.u[trace.best]
        k = far_alternative(trace.u, trace.objective, best, float(trace.objective[trace.best]),
                            0.01)
        assert (k is not None) == expect_alternative
        if k is not None:  # one minimum is the best, the alternative lies in the other's bowl
            near_a = np.linalg.norm(best - a) < 0.05
            other = b if near_a else a
            assert near_a or np.linalg.norm(best - b) < 0.05
            assert np.linalg.norm(trace.u[k] - other) <= 0.1 + 1e-9  # within 0.01 of 0
    # One zoom only: the first basin's zoom is the same points as with two.
    one = search(two(0.0), 2, 16, 4, 8, family_seed(0, "two basins"))
    np.testing.assert_array_equal(one.u, trace.u[:one.u.shape[0]])


def _columns(et, ep, slider=1e-3, windows=(2.0, 1.0, 2.0)):
    cols = {f"E_T{i + 1}": et[i] for i in range(6)} | {f"E_P{i + 1}": ep[i] for i in range(6)}
    cols |= {"slider_error_T": slider, "slider_error_P": slider}
    for tag in "TP":
        for w, v in zip(("first", "middle", "last"), windows, strict=True):
            cols |= {f"{tag}_E_{w}{i}": v for i in range(1, 7)}
    return cols


def test_the_paper_s_own_numbers_are_at_distance_zero_and_have_its_pattern():
    d = distance(_columns(PAPER_E[:6], PAPER_E[6:]), 1.5e-3)
    assert d.residual == 0.0 and d.objective == 0.0 and d.pattern and d.fig12_holds
    assert d.beginning_and_end == (True, True)


def test_a_factor_of_two_is_ln2_and_a_slider_error_beyond_fig12_is_penalised():
    d = distance(_columns(2 * PAPER_E[:6], 0.5 * PAPER_E[6:], slider=3e-3,
                          windows=(1.0, 2.0, 3.0)), 1.5e-3)
    assert d.residual == pytest.approx(math.log(2.0), rel=1e-12)
    assert not d.fig12_holds and d.objective == pytest.approx(math.log(2.0) + 10.0)
    assert not d.pattern and d.beginning_and_end == (False, False)


def test_a_flat_profile_is_not_identified_and_a_sharp_one_is():
    x = np.linspace(0, 1, 7)
    assert not Profile("a", x, np.full(7, 1.0) + 0.01 * x, 1.0).identified
    sharp = Profile("b", x, 1.0 + 3 * (x - 0.5) ** 2, 1.0)  # 0.083 at +-1/6
    assert sharp.identified and sharp.to_dict()["near_best_range"] == [x[2], x[4]]


TINY = """
[calibration]
name = "tiny"
hypotheses = ["H1"]
initial = 4
rounds = 1
per_round = 2
profile_points = 3
positive_control = false
[fixed]
duration = 0.4
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A tiny calibration run once: its spec, output folder and result."""
    folder = tmp_path_factory.mktemp("calibration")
    spec = folder / "tiny.toml"
    spec.write_text(TINY, encoding="utf-8")
    out = folder / "out"
    return spec, out, run_calibration(spec, out=out, serial=True, progress=False)


def test_the_report_section_shows_a_finished_calibration(tiny, tmp_path):
    _, out, result = tiny
    title, text = calibration_section(out, tmp_path)
    assert title.startswith("10. Which explanation")
    assert result.table() in text and result.conclusion() in text
    assert (tmp_path / "calibration.png").read_bytes() == (out / "calibration.png").read_bytes()
    _, without = calibration_section(None, tmp_path)
    assert "pusupu calibrate examples/calibration.toml" in without


def test_a_folder_without_a_calibration_is_a_named_error(tmp_path):
    with pytest.raises(InputError, match="cannot read .*calibration.json"):
        read_calibration(tmp_path)
    (tmp_path / "calibration.json").write_text('{"fits": []}', encoding="utf-8")
    with pytest.raises(InputError, match="is not a calibration's result"):
        read_calibration(tmp_path)
    assert main(["reproduce", "--quick", "--out", str(tmp_path / "r"), "--calibration",
                 str(tmp_path)]) == 2
    assert not (tmp_path / "r").exists()  # refused before the run


def test_a_calibration_resumes_without_recomputing_and_its_rows_re_run(tiny, capsys):
    spec, out, first = tiny
    n = first.computed
    assert n > 0 and (out / "calibration.json").exists()
    again = run_calibration(spec, out=out, serial=True, progress=False, figure=False)
    assert again.computed == 0 and again.reused >= n
    assert again.to_dict()["fits"] == first.to_dict()["fits"]
    # Interrupted: some points never stored. The rerun computes exactly those.
    stored = sorted((out / "points").glob("*.json"))
    for p in stored[:3]:
        p.unlink()
    resumed = run_calibration(spec, out=out, serial=True, progress=False, figure=False)
    assert resumed.computed == 3
    # The row's settings file through the command line: the same E.
    fit = first.fits[0]
    (row_file,) = fit.settings_files
    assert main(["compare", "--settings", row_file, "--json", "--no-progress"]) == 0
    table = json.loads(capsys.readouterr().out)["table1"]
    np.testing.assert_allclose(table["E_T"], fit.distance.E_T, rtol=0, atol=1e-9)
    np.testing.assert_allclose(table["E_P"], fit.distance.E_P, rtol=0, atol=1e-9)


NESTED = """
[calibration]
name = "nested"
hypotheses = ["H4", "S"]
combinations = [["H4", "S"]]
initial = 2
rounds = 0
per_round = 1
profile_points = 0
positive_control = false
[fixed]
duration = 0.4
"""


def test_a_combination_starts_from_its_sub_families_best_and_is_never_worse(tmp_path):
    """H4+S's search holds H4's best (speed at its neutral 1) and S's best (no delay)."""
    spec = tmp_path / "nested.toml"
    spec.write_text(NESTED, encoding="utf-8")
    result = run_calibration(spec, out=tmp_path / "out", serial=True, progress=False,
                             figure=False)
    h4, s, both = result.fits
    assert both.distance.objective <= min(h4.distance.objective, s.distance.objective) + 1e-12
    # The start points are exactly the sub-families' best points, mapped into H4+S's cube.
    fam = load_calibration_spec(spec).families
    starts = sub_family_starts(fam[2], [(fam[0], h4), (fam[1], s)])
    delay, speed = fam[2].parameters
    np.testing.assert_allclose(
        starts, [[delay.coordinate(h4.best["delay"]), speed.coordinate(1.0)],
                 [delay.coordinate(0.0), speed.coordinate(s.best["speed_scale"])]], rtol=1e-12)
    # A family is not its own sub-family, and one with other fixed settings is none.
    assert sub_family_starts(fam[0], [(fam[0], h4)]).shape == (0, 1)


def test_a_second_basin_makes_a_family_unidentified_whatever_its_profiles(tiny):
    _, _, result = tiny
    fit = result.fits[0]
    other = dataclasses.replace(fit, alternative=({"sensor_bias": 50.0, "sensor_gain": 0.6},
                                                  fit.distance.objective + 0.05))
    assert other.identifiable is False
    table = dataclasses.replace(result, fits=(other,)).table()
    assert "another basin: sensor_bias = 50, sensor_gain = 0.6" in table
    assert other.to_dict()["alternative"]["best"] == {"sensor_bias": 50.0, "sensor_gain": 0.6}


def test_the_example_specs_parse_and_the_wide_one_widens_the_bounds():
    """The shipped specs are valid; the wide one searches H2+H4+S to 2 s and x0.15."""
    from pathlib import Path

    examples = Path(__file__).parents[1] / "examples"
    main_spec = load_calibration_spec(examples / "calibration.toml")
    assert {"H1b", "H2+H4+S", "H1b+H2+H4+S"} <= {f.name for f in main_spec.families}
    wide = {f.name: f for f in load_calibration_spec(examples / "calibration_wide.toml").families}
    bounds = {p.name: (p.low, p.high) for p in wide["H2+H4+S"].parameters}
    assert bounds["delay"] == (0.0, 2.0) and bounds["speed_scale"] == (0.15, 3.0)
