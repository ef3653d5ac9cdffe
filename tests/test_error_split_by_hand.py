"""The error split along n and the Table 1 arithmetic of issue 16, on hand-built numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pusupu.errors import InputError
from pusupu.simulation import SimulationResult, SimulationSettings, compare, run_metrics
from pusupu.simulation.decomposition import SIGMA, error_parts, parity_fit

HAND = 1e-12  # [-] a few float64 operations
N = SIGMA / math.sqrt(6.0)  # the internal-force direction's sign pattern, unit length


def test_parity_fit_of_a_two_value_table_by_hand():
    """Odd branches 5 N, even 3 N: larger part 4 N, smaller 1 N, opposite signs, no residual."""
    fit = parity_fit([5, 3, 5, 3, 5, 3])
    assert (fit.odd, fit.even, fit.larger, fit.smaller) == (5.0, 3.0, 4.0, 1.0)
    assert fit.opposite and fit.residual_rms == 0.0 and fit.residual_max == 0.0
    np.testing.assert_array_equal(fit.fitted, [5.0, 3.0, 5.0, 3.0, 5.0, 3.0])
    r = fit.readings()
    assert r["internal larger"] == {"internal_per_branch_N": 4.0, "common_N": 1.0,
                                    "internal_force_N": pytest.approx(4.0 * math.sqrt(6))}
    assert r["common larger"] == {"internal_per_branch_N": 1.0, "common_N": 4.0,
                                  "internal_force_N": pytest.approx(math.sqrt(6))}
    d = fit.to_dict()
    assert d == {"E": [5.0, 3.0, 5.0, 3.0, 5.0, 3.0], "odd_N": 5.0, "even_N": 3.0,
                 "larger_part_N": 4.0, "smaller_part_at_least_N": 1.0, "opposite_signs": True,
                 "residual_rms_N": 0.0, "residual_max_N": 0.0, "readings": r}


def test_parity_fit_residuals_and_a_flat_table():
    """Spread inside the groups is the residual; a flat table has no sign to tell (not opposite)."""
    fit = parity_fit([4.0, 2.0, 6.0, 2.0, 5.0, 2.0])  # odd mean 5, residuals -1, 1, 0
    assert fit.odd == 5.0 and fit.even == 2.0 and fit.opposite
    assert fit.residual_max == pytest.approx(1.0, rel=HAND)
    assert fit.residual_rms == pytest.approx(math.sqrt(2.0 / 6.0), rel=HAND)
    flat = parity_fit([3.0] * 6)
    assert flat.larger == 3.0 and flat.smaller == 0.0 and flat.opposite is False
    assert parity_fit([1, 4, 1, 4, 1, 4]).opposite is False  # even larger: same signs
    for bad in ([1.0] * 5, [1.0] * 5 + [math.nan], [[1.0] * 6]):
        with pytest.raises(InputError, match=r"^parity_fit: expected six finite errors \[N\]"):
            parity_fit(bad)


def test_error_parts_of_a_pure_internal_and_a_pure_common_error():
    """An error 2 sigma is all internal (n^T e = 2 sqrt 6); an error of 1 N is all common."""
    m = 3
    theory = np.full((m, 6), 100.0)
    n = np.tile(N, (m, 1))
    internal = error_parts(theory + 2.0 * SIGMA, theory, n)
    np.testing.assert_allclose(internal.internal_force, 2.0 * math.sqrt(6.0), rtol=HAND)
    np.testing.assert_allclose(internal.common, 0.0, atol=1e-12)
    np.testing.assert_allclose(internal.E_internal, 2.0, rtol=HAND)
    assert internal.internal_force_error == pytest.approx(2.0 * math.sqrt(6.0), rel=HAND)
    common = error_parts(theory + 1.0, theory, n)
    np.testing.assert_allclose(common.internal_force, 0.0, atol=1e-12)
    np.testing.assert_allclose(common.E_common, 1.0, rtol=HAND)
    np.testing.assert_allclose(common.error, 1.0, rtol=HAND)
    with pytest.raises(InputError, match=r"^error_parts: expected three \(M, 6\) arrays, got "
                                         r"\(3, 6\), \(3, 6\), \(3, 5\)$"):
        error_parts(theory, theory, n[:, :5])


def _run(error: np.ndarray) -> SimulationResult:
    m = error.shape[0]
    theory = np.full((m, 6), 100.0)
    z5, z6 = np.zeros((m, 5)), np.zeros((m, 6))
    return SimulationResult(t=np.arange(m) * 0.005, pose_desired=z5, pose_actual=z5,
                            slider_ref=z6, sliders=z6, forces_actual=theory + error,
                            forces_theory=theory, internal_direction=np.tile(N, (m, 1)),
                            command6=np.zeros(m), currents=z6, closure_residual=np.zeros(m),
                            settings=SimulationSettings(), wall_s=1.0)


def test_run_and_comparison_json_carry_the_split_under_their_names():
    """RunMetrics and Comparison JSON: each split quantity under its own key, by hand."""
    fuzzy = _run(np.tile(2.0 * SIGMA + 1.0, (2, 1)))  # internal 2 per branch, common 1
    force = _run(np.tile(4.0 * SIGMA, (2, 1)))        # internal 4 per branch only
    d = run_metrics(fuzzy).to_dict()
    assert d["E_internal_N"] == pytest.approx([2.0] * 6)
    assert d["E_common_N"] == pytest.approx([1.0] * 6)
    assert d["internal_force_error_N"] == pytest.approx(2.0 * math.sqrt(6.0))
    dec = compare(fuzzy, force).to_dict()["decomposition"]
    assert dec["E_T_internal"] == pytest.approx([2.0] * 6)
    assert dec["E_T_common"] == pytest.approx([1.0] * 6)
    assert dec["E_P_internal"] == pytest.approx([4.0] * 6)
    assert dec["E_P_common"] == pytest.approx([0.0] * 6, abs=1e-12)
    assert dec["internal_force_error_T_N"] == pytest.approx(2.0 * math.sqrt(6.0))
    assert dec["internal_force_error_P_N"] == pytest.approx(4.0 * math.sqrt(6.0))
    # E_T: |1 - 2| = 1 in odd branches, |1 + 2| = 3 in even ones; E_P = 4 everywhere.
    assert dec["table_fit"]["E_T"]["odd_N"] == pytest.approx(1.0)
    assert dec["table_fit"]["E_T"]["even_N"] == pytest.approx(3.0)
    assert dec["table_fit"]["E_P"]["larger_part_N"] == pytest.approx(4.0)
    assert set(dec) == {"E_T_internal", "E_T_common", "E_P_internal", "E_P_common",
                        "internal_force_error_T_N", "internal_force_error_P_N", "table_fit",
                        "paper_table_fit"}


def test_decomposition_table_rows_by_hand():
    """The decomposition table: a header, F1..F6 rows with both controllers' parts, n^T e row."""
    fuzzy = _run(np.tile(2.0 * SIGMA + 1.0, (2, 1)))
    force = _run(np.tile(4.0 * SIGMA, (2, 1)))
    lines = compare(fuzzy, force).decomposition_table().splitlines()
    assert lines[0] == "| branch | E_T [N] | along n | rest | E_P [N] | along n | rest |"
    assert lines[1] == "|---|---|---|---|---|---|---|"
    assert lines[2] == "| F1 | 1.000 | 2.000 | 1.000 | 4.000 | 4.000 | 0.000 |"
    assert lines[3] == "| F2 | 3.000 | 2.000 | 1.000 | 4.000 | 4.000 | 0.000 |"
    assert lines[7].startswith("| F6 | ")
    assert lines[8] == (f"| internal force, mean abs(n^T e) | {2 * math.sqrt(6):.3f} | | | "
                        f"{4 * math.sqrt(6):.3f} | | |")
    assert len(lines) == 9


def test_error_parts_of_unsigned_integer_forces_is_the_signed_difference():
    """Forces given as unsigned integers [N] split as floats: 1 - 3 is -2 N, not 65534 N.

    The inputs are converted to float before the subtraction; uint16 arithmetic would wrap.
    """
    actual = np.array([[1, 2, 3, 4, 5, 6]], dtype=np.uint16)
    theory = np.array([[3, 2, 3, 4, 5, 6]], dtype=np.uint16)
    parts = error_parts(actual, theory, N[None, :])
    assert parts.error.dtype == np.float64
    np.testing.assert_array_equal(parts.error, [[-2.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    # n^T e = -2 * (-1 / sqrt 6) = 2 / sqrt 6 [N]
    np.testing.assert_allclose(parts.internal_force, [2.0 / math.sqrt(6.0)], rtol=HAND)


def test_parity_fit_of_integer_errors_is_a_float_column():
    """An E column of integers [N] is stored and written to JSON as floats (5.0, not 5)."""
    fit = parity_fit([5, 3, 5, 3, 5, 3])
    assert fit.E.dtype == np.float64
    assert all(type(v) is float for v in fit.to_dict()["E"])
