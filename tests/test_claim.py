"""The error decomposition, the Table 1 arithmetic and the claim map (issue 16).

* the two parts of the force error add back to it at every sample, the common part is
  orthogonal to n, and an error along n has no common part (and is equal in all branches);
* the odd/even arithmetic of a table: its identities hold for any signals, exactly for
  constant parts, and the model cannot tell the common part from the internal one;
* a claim point runs both controllers on one scenario (our Table 1 there); the conclusion's
  "only when" is a necessary condition computed from the rows; the sweep's claim points are
  keyed apart from simulation points and run in-process as on a worker.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from pusupu import SimulationSettings
from pusupu.errors import InputError
from pusupu.simulation import PAPER_TABLE1, error_parts, parity_fit, run_metrics, simulate
from pusupu.simulation.decomposition import SIGMA
from pusupu.studies.claim_map import (
    CLAIM_SLICE,
    CLAIM_SLICE_PLANT,
    ClaimRow,
    claim_columns,
    claim_conclusion,
    claim_map_study,
    claim_point,
)
from pusupu.studies.comparison import compare_controllers
from pusupu.sweep import ClaimPoint, SpecError, SweepPoint, expand_points, parse_spec, run_point

#: Agreement of sums of the same numbers in another order (a few ulp of a ~100 N signal).
SUM_RTOL = 1e-12
#: Agreement of a run's mean E between the minimal and the Pinocchio plant [N] (measured
#: 4.5e-3 N at most over the reproduction's slice; the plants differ by 8.5e-3 N in force at
#: 1 ms, docs/simulation.md).
PLANT_E_ATOL = 1e-2


def _signals(seed: int, m: int = 500):
    rng = np.random.default_rng(seed)
    n = SIGMA / np.sqrt(6.0) + rng.normal(0.0, 0.02, (m, 6))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    theory = rng.normal(200.0, 50.0, (m, 6))
    return theory + rng.normal(0.0, 30.0, (m, 6)), theory, n


def test_parts_add_back_to_the_error_exactly():
    """The internal and common parts add back to F_actual - F_theory at every sample."""
    actual, theory, n = _signals(1)
    p = error_parts(actual, theory, n)
    e = actual - theory
    assert np.array_equal(p.error, e)
    total = p.internal + p.common
    # common = e - internal is one rounding away: adding internal back is exact to 1 ulp
    assert np.all(np.abs(total - e) <= np.spacing(np.maximum(np.abs(e), np.abs(p.internal))))
    assert np.allclose(np.einsum("mk,mk->m", p.common, n), 0.0, atol=1e-12)
    assert np.allclose(p.internal_force, np.einsum("mk,mk->m", e, n), rtol=SUM_RTOL)


def test_an_error_along_n_has_no_common_part():
    """An error s(t) n has no common part, and E_internal_i = mean |s n_i|."""
    _, theory, n = _signals(2)
    s = np.random.default_rng(3).normal(0.0, 10.0, n.shape[0])
    p = error_parts(theory + s[:, None] * n, theory, n)
    assert np.abs(p.common).max() < 1e-12
    assert np.allclose(p.E_internal, np.abs(s[:, None] * n).mean(axis=0), rtol=1e-9)
    # and an error orthogonal to n has no internal part
    w = np.random.default_rng(4).normal(0.0, 5.0, n.shape)
    w -= np.einsum("mk,mk->m", w, n)[:, None] * n
    q = error_parts(theory + w, theory, n)
    assert np.abs(q.internal).max() < 1e-12 and np.allclose(q.E_common, np.abs(w).mean(0))


def test_error_parts_refuse_bad_shapes():
    """Arrays that are not (M, 6) alike are a named error."""
    with pytest.raises(InputError, match="error_parts"):
        error_parts(np.zeros((3, 6)), np.zeros((3, 5)), np.zeros((3, 6)))


def test_parity_identities_hold_for_any_signals():
    """(E_odd + E_even)/2 = mean max(|c|, |u|); |E_odd - E_even|/2 <= mean min(|c|, |u|)."""
    rng = np.random.default_rng(7)
    c, u = rng.normal(3.0, 5.0, 4000), rng.normal(-1.0, 8.0, 4000)
    e = c[:, None] + SIGMA * u[:, None]
    fit = parity_fit(np.abs(e).mean(axis=0))
    assert fit.larger == pytest.approx(np.maximum(np.abs(c), np.abs(u)).mean(), rel=SUM_RTOL)
    assert fit.smaller <= np.minimum(np.abs(c), np.abs(u)).mean()
    assert fit.residual_max < 1e-9  # the model's pattern exactly: odd equal, even equal


def test_parity_fit_of_constant_parts_is_exact_and_symmetric():
    """Constant c and u give larger = max, smaller = min; swapping c and u gives one table."""
    e1 = np.abs(4.0 + SIGMA * -9.0)
    e2 = np.abs(-9.0 + SIGMA * 4.0)
    assert np.array_equal(e1, e2)  # |c + s u| = |u + s c|: the table cannot tell them apart
    fit = parity_fit(e1)
    assert (fit.larger, fit.smaller, fit.opposite) == (9.0, 4.0, True)
    assert np.array_equal(fit.fitted, e1)


def test_paper_table1_arithmetic():
    """The paper's columns: group means, their half sum and half difference, the spread."""
    for key in ("E_T", "E_P"):
        E = np.array(PAPER_TABLE1[key])
        odd, even = E[[0, 2, 4]].sum() / 3, E[[1, 3, 5]].sum() / 3
        fit = parity_fit(E)
        assert fit.larger == pytest.approx((odd + even) / 2)
        assert fit.smaller == pytest.approx(abs(odd - even) / 2)
        spread = np.concatenate([E[[0, 2, 4]] - odd, E[[1, 3, 5]] - even])
        assert fit.residual_rms == pytest.approx(np.sqrt(np.mean(spread**2)))
        r = fit.readings()
        assert r["internal larger"]["internal_force_N"] == pytest.approx(np.sqrt(6) * fit.larger)
    assert parity_fit(PAPER_TABLE1["E_T"]).opposite and not parity_fit(PAPER_TABLE1["E_P"]).opposite


def test_run_metrics_and_table1_carry_the_parts(robot):
    """RunMetrics and the comparison hold the parts; the common part is the same for both."""
    cmp = compare_controllers(robot, SimulationSettings(duration=1.0))
    t1 = cmp.table1
    m = cmp.metrics["fuzzy-pi"]
    assert np.array_equal(m.E_internal, t1.E_T_internal)
    assert np.array_equal(cmp.metrics["force-pi"].E_common, t1.E_P_common)
    assert np.all(t1.E_T <= t1.E_T_internal + t1.E_T_common + 1e-12)
    # Branches 1-5 hold the same pose in both runs: the part the platform feels agrees.
    assert np.allclose(t1.E_T_common, t1.E_P_common, rtol=0.05)
    d = t1.to_dict()["decomposition"]
    assert set(d) >= {"E_T_internal", "E_P_common", "table_fit", "paper_table_fit"}


def test_compare_json_holds_the_decomposition():
    """`pusupu compare --json` prints the parts of both errors and the table arithmetic."""
    out = subprocess.run([sys.executable, "-m", "pusupu.cli", "compare", "--duration", "0.2",
                          "--json", "--no-progress"], capture_output=True, text=True,
                         check=True).stdout
    data = json.loads(out)
    assert len(data["table1"]["decomposition"]["E_T_internal"]) == 6
    assert "E_internal_N" in data["runs"]["fuzzy-pi"]


def test_a_claim_point_is_table1_on_one_scenario(robot):
    """A claim point's columns are the two controllers' E on the same settings."""
    s = SimulationSettings(duration=0.5, sensor_bias=2.0, reading="model-reference")
    cols = claim_columns(claim_point(robot, s))
    for c, name in (("fuzzy-pi", "E_T"), ("force-pi", "E_P")):
        m = run_metrics(simulate(robot, dataclasses.replace(s, controller=c)))
        assert [cols[f"{name}{i}"] for i in range(1, 7)] == m.E.tolist()
    wins = sum(cols[f"E_T{i}"] < cols[f"E_P{i}"] for i in range(1, 7))
    assert cols["fuzzy_wins"] == wins == sum(cols[f"fuzzy_better{i}"] for i in range(1, 7))


def _row(wins: float, gain: float, **values) -> ClaimRow:
    return ClaimRow(values=tuple(values.items()),
                    columns={"fuzzy_wins": wins, "mean_gain": gain, "E_T_mean": 1.0,
                             "E_P_mean": 2.0})


def test_conclusion_states_the_necessary_conditions():
    """'Only when' lists the values every six-branch win shares, and how often they suffice."""
    axes = {"reading": ("a", "b"), "bias": (0.0, 5.0)}
    rows = [_row(0, -0.3, reading="a", bias=0.0), _row(6, 0.5, reading="a", bias=5.0),
            _row(2, -0.1, reading="b", bias=0.0), _row(3, 0.0, reading="b", bias=5.0)]
    text = claim_conclusion(rows, axes)
    assert text[0] == ("Fuzzy-PI wins in all six branches in 1 of the 4 points, only when "
                       "reading = a and bias = 5; it does in 1 of the 1 points that meet this.")
    assert "+50 %" in text[1] and "-30 %" in text[1]
    # a stray win blurs "only when"; the largest all-winning cell still shows the pattern
    axes3 = {**axes, "speed": (1.0, 3.0)}
    rows3 = [_row(6 if (r == "a" and b == 5.0) or (r, b, v) == ("b", 0.0, 3.0) else 1, 0.0,
                  reading=r, bias=b, speed=v)
             for r in ("a", "b") for b in (0.0, 5.0) for v in (1.0, 3.0)]
    text3 = claim_conclusion(rows3, axes3)
    assert text3[0] == ("Fuzzy-PI wins in all six branches in 3 of the 8 points, with every "
                        "value of every axis among them.")
    assert text3[1] == ("It wins in all six branches at every one of the 2 points with "
                        "reading = a and bias = 5, and at 1 other point(s).")
    none = claim_conclusion([_row(0, -0.3, reading="a", bias=0.0)], axes)
    assert none[0].startswith("Fuzzy-PI wins in all six branches in none of the 1 points")


def test_claim_map_study_grid(robot):
    """An in-process map has one row per grid point, the last axis fastest."""
    study = claim_map_study(robot, {"sensor_bias": (0.0, 4.0), "force_entry": ("feedforward",
                                                                              "current")},
                            SimulationSettings(duration=0.2))
    assert [dict(r.values) for r in study.rows] == [
        {"sensor_bias": b, "force_entry": e} for b in (0.0, 4.0)
        for e in ("feedforward", "current")]
    assert study.grid().shape == (2, 2) and all(r.ok for r in study.rows)
    assert json.loads(json.dumps(study.to_dict()))["conclusion"] == study.conclusion()


def test_reproduction_claim_slice_plant_is_minimal_and_concludes_as_pinocchio(robot):
    """The slice's plant is the minimal one, concluding as Pinocchio's where fuzzy-PI wins 0-6.

    On a sub-slice where fuzzy-PI wins 0, 1 and 6 branches: the same sentences, the same wins.
    """
    assert CLAIM_SLICE_PLANT == "minimal"
    axes = {"reading": ("model-feedback",), "sensor_bias": CLAIM_SLICE["sensor_bias"],
            "friction_coulomb": CLAIM_SLICE["friction_coulomb"]}
    fast, ref = (claim_map_study(robot, axes, SimulationSettings(plant=p))
                 for p in (CLAIM_SLICE_PLANT, "pinocchio"))
    assert fast.base.plant == "minimal" and ref.base.plant == "pinocchio"
    assert fast.conclusion() == ref.conclusion()
    assert np.array_equal(fast.grid("fuzzy_wins"), ref.grid("fuzzy_wins"))
    assert len(set(ref.grid("fuzzy_wins").ravel())) > 1  # a conclusion with something to say
    for name in ("E_T_mean", "E_P_mean"):
        np.testing.assert_allclose(fast.grid(name), ref.grid(name), atol=PLANT_E_ATOL)


def test_claim_spec_points_and_keys(robot):
    """A claim SPEC refuses a controller; its points are keyed apart and run as on a worker."""
    spec = {"sweep": {"evaluate": "claim"}, "fixed": {"duration": 0.2},
            "parameters": {"sensor_bias": {"values": [0.0, 3.0]}}}
    points = expand_points(parse_spec(spec))
    assert all(isinstance(p, ClaimPoint) for p in points)
    plain = expand_points(parse_spec({"fixed": {"duration": 0.2},
                                      "parameters": {"sensor_bias": {"values": [0.0, 3.0]}}}))
    assert not isinstance(plain[0], ClaimPoint) and isinstance(plain[0], SweepPoint)
    assert points[0].key != plain[0].key
    # the ignored controller field is not part of a claim point's key
    other = dataclasses.replace(points[0], settings=dataclasses.replace(
        points[0].settings, controller="force-pi"))
    assert other.canonical() == points[0].canonical()
    res = run_point(points[1])
    assert res.stable, res.error
    direct = claim_columns(claim_point(robot, points[1].settings))
    assert all(res.metrics[k] == pytest.approx(v, rel=1e-9, nan_ok=True)
               for k, v in direct.items())
    with pytest.raises(SpecError, match=r"\[sweep\] controller"):
        parse_spec({"sweep": {"evaluate": "claim", "controller": "fuzzy-pi"}})
    with pytest.raises(SpecError, match="controller"):
        parse_spec({"sweep": {"evaluate": "claim"},
                    "parameters": {"controller": {"values": ["fuzzy-pi"]}}})
