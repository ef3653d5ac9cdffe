"""Tests of the T-S fuzzy identification layer (paper Sect. 3, Eqs. (34)-(44))."""

from __future__ import annotations

import dataclasses
import itertools
import re
import warnings

import numpy as np
import pytest

from pusupu.errors import InputError, PusupuError
from pusupu.identification import (
    DEFAULT_PARTITIONS,
    PAPER_PARTITIONS,
    POSE_INPUT_NAMES,
    BranchForceModels,
    ConstantInputWarning,
    ExtrapolationWarning,
    IdentificationError,
    RuleBase,
    TSFuzzyModel,
    UncoveredInputWarning,
    UnderdeterminedWarning,
    rls_information,
    rls_recursive,
    triangular_memberships,
)

EXACT = 1e-12  # [-] round-off level of a few float64 operations
RECOVERY = 1e-8  # [-] relative, noise-free recovery through a least-squares solve
RLS_VS_RIDGE = 1e-6  # [-] relative, recursive RLS against its closed form


def smooth_target(x: np.ndarray) -> np.ndarray:
    """A smooth nonlinear function of the columns of x, of shape (N,)."""
    return np.sin(3.0 * x[:, 0]) + x[:, 1] ** 2 * np.cos(x[:, -1]) + 0.3 * x.sum(axis=1)


def trajectory_poses(n: int = 1400, rate: float = 200.0) -> np.ndarray:
    """Platform poses along a smooth multi-sine trajectory, of shape (n, 5) [m, rad]."""
    t = np.arange(n) / rate
    return np.column_stack([
        0.05 * np.sin(2 * np.pi * 0.31 * t),
        0.04 * np.sin(2 * np.pi * 0.53 * t + 1.0),
        0.50 + 0.02 * np.sin(2 * np.pi * 0.71 * t),
        0.10 * np.sin(2 * np.pi * 0.43 * t + 2.0),
        0.08 * np.sin(2 * np.pi * 0.61 * t + 0.5),
    ])


def branch_forces(poses: np.ndarray) -> np.ndarray:
    """Six smooth synthetic driving forces of shape (N, 6) [N]."""
    x, y, z, a, b = poses.T
    return np.column_stack([
        800 + 3e3 * x * (i + 1) - 2e3 * y + 1e4 * (z - 0.5) ** 2 * i
        + 200 * np.sin(15 * a + i) + 150 * np.cos(12 * b - i) for i in range(6)])


def quiet_fit(cls, *args, **kwargs):
    """Fit while ignoring the identification warnings the test does not look at."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnderdeterminedWarning)
        return cls.fit(*args, **kwargs)


def independent_prediction(model: TSFuzzyModel, x: np.ndarray) -> np.ndarray:
    """Eqs. (37)-(40) evaluated rule by rule over the stored rules, with dense memberships."""
    rb = model.rule_base
    act = np.flatnonzero(rb.active)
    sizes = np.array(rb.partitions)[act]
    u = np.clip((x[:, act] - rb.lower[act]) / (rb.upper[act] - rb.lower[act]), 0.0, 1.0)
    out = np.empty(x.shape[0])
    nodes = rb.rule_grid_indices()
    for p in range(x.shape[0]):
        mu = [triangular_memberships(u[p, k], int(sizes[k])) for k in range(act.size)]
        deg = np.array([[mu[k][j[k]] for k in range(act.size)] for j in nodes])  # (R, n)
        w = deg.prod(1) if rb.tnorm == "product" else deg.min(1)
        xi = u[p] * (sizes - 1) - nodes  # (u - a_j) / b
        y_rule = model.consequents[:, 0] + (model.consequents[:, 1:] * xi).sum(1)
        out[p] = w @ y_rule / w.sum()
    return out


# ---------------------------------------------------------------------- membership, Eq. (37)
@pytest.mark.parametrize("k", range(2, 9))
def test_triangles_are_a_partition_of_unity(k):
    """The K triangles of Eq. (37) sum to 1 on [0, 1], with at most two adjacent nonzero."""
    rng = np.random.default_rng(k)
    u = np.concatenate([rng.uniform(size=500), np.linspace(0.0, 1.0, 2 * k + 1)])
    mu = triangular_memberships(u, k)
    np.testing.assert_allclose(mu.sum(axis=1), 1.0, rtol=0, atol=EXACT)
    nonzero = mu > 0.0
    assert nonzero.sum(axis=1).max() <= 2
    first = nonzero.argmax(axis=1)
    rows = np.arange(u.size)
    assert np.all(nonzero.sum(axis=1) == 1 + nonzero[rows, np.minimum(first + 1, k - 1)]
                  * (first + 1 < k))
    np.testing.assert_allclose(triangular_memberships(np.arange(k) / (k - 1), k), np.eye(k),
                               atol=EXACT)


@pytest.mark.parametrize("sizes", [(2,), (5,), (3, 4), (2, 3, 5), (4, 2, 3, 2)])
def test_grid_product_is_partition_of_unity_and_matches_regressors(sizes):
    """Product strengths over the full grid sum to 1 and equal the g_r column of X."""
    rng = np.random.default_rng(len(sizes))
    n = len(sizes)
    x = rng.uniform(size=(3000, n))
    rb = RuleBase.from_data(x, sizes)
    assert rb.n_rules == int(np.prod(sizes))  # dense data fires every rule
    probe = rng.uniform(0.01, 0.99, size=(200, n))
    u = (probe - rb.lower) / (rb.upper - rb.lower)
    mus = [triangular_memberships(u[:, k], sizes[k]) for k in range(n)]
    dense = mus[0]
    for mu in mus[1:]:
        dense = np.einsum("pa,pb->pab", dense, mu).reshape(probe.shape[0], -1)
    np.testing.assert_allclose(dense.sum(axis=1), 1.0, atol=EXACT)
    g = rb.regression_matrix(probe).toarray()[:, ::n + 1]  # (N, R), rules in C order
    np.testing.assert_allclose(g, dense, atol=EXACT)


# ---------------------------------------------------------------------- identifiability
@pytest.mark.parametrize("sizes", [(4,), (4, 3), (3, 2, 3)])
def test_regression_rank_has_the_structural_null_space(sizes):
    """The rank of X is prod K + sum_k (K_k - 1) prod_{i!=k} K_i, below its column count."""
    rng = np.random.default_rng(7)
    x = rng.uniform(size=(2000, len(sizes)))
    a = RuleBase.from_data(x, sizes).regression_matrix(x).toarray()
    k = np.array(sizes)
    expected = np.prod(k) + sum((k[i] - 1) * np.prod(np.delete(k, i)) for i in range(k.size))
    assert np.linalg.matrix_rank(a) == expected
    assert a.shape[1] - expected == sum(np.prod(np.delete(k, i)) for i in range(k.size))


@pytest.mark.parametrize("lam", [0.0, 1e-10])
def test_known_model_is_recovered_from_noise_free_data(lam):
    """Fitting noise-free data of a random T-S model recovers its identifiable parameters."""
    rng = np.random.default_rng(11)
    sizes = (3, 4, 2)
    x = rng.uniform(-1.0, 2.0, size=(2500, 3))
    truth_rb = RuleBase.from_data(x, sizes, input_names=("a", "b", "c"))
    truth = TSFuzzyModel(truth_rb, rng.normal(size=(truth_rb.n_rules, 4)))
    model = TSFuzzyModel.fit(x, truth.predict(x), sizes, method="ls", lam=lam,
                             input_names=("a", "b", "c"))
    np.testing.assert_array_equal(model.rule_base.rules, truth_rb.rules)
    probe = rng.uniform(x.min(axis=0), x.max(axis=0), size=(300, 3))
    scale = np.abs(truth.predict(probe)).max()
    np.testing.assert_allclose(model.predict(probe), truth.predict(probe), rtol=0,
                               atol=RECOVERY * scale)
    # Intercepts (the outputs at the nodes) are identifiable ...
    np.testing.assert_allclose(model.consequents[:, 0], truth.consequents[:, 0], rtol=0,
                               atol=RECOVERY * scale)
    # ... slopes only up to a constant along each fibre (rules differing in input k only).
    nodes = truth_rb.rule_grid_indices()
    for k in range(3):
        others = np.delete(nodes, k, axis=1)
        _, fibre = np.unique(others, axis=0, return_inverse=True)
        diff = model.consequents[:, 1 + k] - truth.consequents[:, 1 + k]
        for f in np.unique(fibre):
            np.testing.assert_allclose(diff[fibre == f], diff[fibre == f][0], rtol=0,
                                       atol=RECOVERY * scale)


def test_intercept_is_model_output_at_rule_node():
    """With the product t-norm, a rule's intercept p_r0 is the model output at its node."""
    rng = np.random.default_rng(3)
    x = rng.uniform(size=(1500, 3))
    model = TSFuzzyModel.fit(x, smooth_target(x), (3, 4, 3))
    np.testing.assert_allclose(model.predict(model.rule_base.rule_centres()),
                               model.consequents[:, 0], rtol=0, atol=EXACT * 10)


def test_consequents_in_input_units_reproduce_local_form():
    """Each rule's paper-form linear model c0 + c.x equals its local-coordinate form."""
    rng = np.random.default_rng(4)
    x = rng.uniform([-0.05, 0.4], [0.05, 0.6], size=(800, 2))
    model = TSFuzzyModel.fit(x, np.sin(40 * x[:, 0]) * x[:, 1], (4, 3),
                             input_names=("x", "z"), input_units=("m", "m"))
    raw = model.consequents_in_input_units()
    rb = model.rule_base
    probe = rng.uniform([-0.05, 0.4], [0.05, 0.6], size=(10, 2))
    xi = (probe[:, None, :] - rb.rule_centres()[None]) / rb.grid_spacing()
    local = model.consequents[:, 0] + (model.consequents[:, 1:] * xi).sum(-1)
    paper = raw[:, 0] + probe @ raw[:, 1:].T
    np.testing.assert_allclose(paper, local, rtol=0, atol=1e-9 * np.abs(local).max())


# ---------------------------------------------------------------------- estimation
@pytest.mark.parametrize("prior", ["zero", "affine"])
def test_rls_equals_ridge_least_squares(prior):
    """Recursive RLS (Q0 = alpha I, P0 = prior) equals ridge LS with lambda = 1/alpha."""
    rng = np.random.default_rng(5)
    x = rng.uniform(size=(400, 2))
    y = smooth_target(x) + 0.01 * rng.normal(size=400)
    rls = TSFuzzyModel.fit(x, y, (4, 3), method="rls", alpha=1e4, rls_form="recursive",
                           prior=prior)
    ridge = TSFuzzyModel.fit(x, y, (4, 3), method="ls", lam=1e-4, prior=prior)
    scale = np.linalg.norm(ridge.consequents)
    assert np.linalg.norm(rls.consequents - ridge.consequents) <= RLS_VS_RIDGE * scale


def test_recursive_and_information_forms_agree_on_several_outputs():
    """The sample-by-sample and closed-form RLS give the same parameters for stacked outputs."""
    rng = np.random.default_rng(6)
    x = rng.uniform(size=(300, 3))
    rb = RuleBase.from_data(x, (3, 2, 3))
    a = rb.regression_matrix(x)
    y = np.column_stack([smooth_target(x), np.cos(x.sum(1)), x[:, 0] * x[:, 2]])
    rec, info = rls_recursive(a, y, 1e4), rls_information(a, y, 1e4)
    assert rec.shape == info.shape == (rb.n_parameters, 3)
    assert np.linalg.norm(rec - info) <= RLS_VS_RIDGE * np.linalg.norm(info)


@pytest.mark.parametrize("n_samples", [200, 2000])
def test_dual_and_primal_ridge_agree(n_samples):
    """Ridge via Woodbury (N < P) and via normal equations (N >= P) match the dense formula."""
    rng = np.random.default_rng(n_samples)
    x = rng.uniform(size=(n_samples, 3))
    y = smooth_target(x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnderdeterminedWarning)
        model = TSFuzzyModel.fit(x, y, 4, method="ls", lam=1e-3, prior="zero")
    a = model.rule_base.regression_matrix(x).toarray()
    dense = np.linalg.solve(a.T @ a + 1e-3 * np.eye(a.shape[1]), a.T @ y)
    np.testing.assert_allclose(model.consequents.ravel(), dense, rtol=0,
                               atol=RLS_VS_RIDGE * np.abs(dense).max())


def test_affine_prior_fills_unexcited_rules():
    """Affine data are reproduced exactly far from the data with the affine prior, not with zero."""
    rng = np.random.default_rng(17)
    # Samples along a curve, plus the box corners that set the ranges: most cells unvisited.
    s = rng.uniform(size=500)
    x = np.vstack([np.column_stack([s, 0.5 + 0.1 * np.sin(6 * s), 0.3 + 0.2 * s ** 2]),
                   np.zeros(3), np.ones(3)])

    def affine(p):
        return 700.0 + p @ np.array([120.0, -40.0, 15.0])

    probe = rng.uniform(size=(200, 3))
    affine_model = TSFuzzyModel.fit(x, affine(x), 4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UncoveredInputWarning)
        np.testing.assert_allclose(affine_model.predict(probe), affine(probe), rtol=EXACT * 10)
        zero_model = TSFuzzyModel.fit(x, affine(x), 4, prior="zero")
        assert np.abs(zero_model.predict(probe) - affine(probe)).max() > 10.0  # [N]


def test_branches_equal_separate_miso_fits():
    """Fitting six branches together equals six single-output fits."""
    poses = trajectory_poses()
    forces = branch_forces(poses)
    both = quiet_fit(BranchForceModels, poses, forces, DEFAULT_PARTITIONS)
    probe = 0.5 * (poses[:-3:7] + poses[3::7])  # inside the training range
    stacked = both.predict(probe)
    for j in range(6):
        single = quiet_fit(TSFuzzyModel, poses, forces[:, j], DEFAULT_PARTITIONS)
        np.testing.assert_allclose(stacked[:, j], single.predict(probe), rtol=1e-9)
        np.testing.assert_allclose(both[j].consequents, single.consequents, rtol=1e-9,
                                   atol=1e-9 * np.abs(single.consequents).max())
    assert both.input_names == POSE_INPUT_NAMES
    assert both.output_names == ("F1", "F2", "F3", "F4", "F5", "F6")
    assert len(both.train_metrics) == 6
    assert all(m.r2 > 0.99 for m in both.train_metrics)


def test_paper_preset_stores_only_fired_rules():
    """With c = 5 on five inputs only the fired rules are stored and training is fully covered."""
    poses = trajectory_poses()
    with pytest.warns(UnderdeterminedWarning, match=r"at least \d+ samples"):
        models = BranchForceModels.fit(poses, branch_forces(poses), PAPER_PARTITIONS)
    rb = models.rule_base
    assert PAPER_PARTITIONS == (5, 5, 5, 5, 5)
    assert rb.n_grid_rules == 3125
    assert 0 < rb.n_rules < 3125
    np.testing.assert_allclose(rb.coverage(poses), 1.0, atol=EXACT)
    assert rb.regression_matrix(poses).getnnz(axis=1).max() <= 2**5 * 6


# ---------------------------------------------------------------------- evaluation
@pytest.mark.parametrize("tnorm", ["product", "minimum"])
def test_prediction_equals_independent_eq40(tnorm):
    """Predictions equal the normalised weighted sum of Eqs. (39)-(40) computed rule by rule."""
    rng = np.random.default_rng(8)
    x = rng.uniform(size=(700, 3))
    model = TSFuzzyModel.fit(x, smooth_target(x), (3, 4, 2), tnorm=tnorm)
    probe = rng.uniform(size=(40, 3))
    ref = independent_prediction(model, probe)
    np.testing.assert_allclose(model.predict(probe), ref, rtol=0, atol=EXACT * 100)
    np.testing.assert_allclose([model.predict(p) for p in probe], ref, rtol=0,
                               atol=EXACT * 100)


def test_min_tnorm_differs_from_product():
    """The minimum t-norm gives a different model than the product (the option is honoured)."""
    rng = np.random.default_rng(9)
    x = rng.uniform(size=(700, 2))
    prod = TSFuzzyModel.fit(x, smooth_target(x), 3)
    mini = TSFuzzyModel.fit(x, smooth_target(x), 3, tnorm="minimum")
    assert mini.rule_base.tnorm == "minimum"
    assert np.abs(prod.predict(x) - mini.predict(x)).max() > 1e-6


def test_untrained_rules_are_left_out_and_strengths_renormalised():
    """A sample firing never-trained rules is the blend of its trained rules only, Eq. (39)."""
    rng = np.random.default_rng(10)
    # Data fill the left half of the box plus one far corner, leaving cells unvisited.
    x = np.vstack([rng.uniform([0, 0], [0.5, 1], size=(600, 2)), [[1.0, 1.0], [0.99, 0.98]]])
    model = TSFuzzyModel.fit(x, smooth_target(x), (5, 5))
    probe = np.array([[0.6, 0.3], [0.7, 0.55]])  # in cells next to the trained region
    cov = model.coverage(probe)
    assert np.all((cov > 0.0) & (cov < 1.0))
    np.testing.assert_allclose(model.predict(probe), independent_prediction(model, probe),
                               rtol=0, atol=EXACT * 100)


def test_uncovered_cell_uses_nearest_rule_with_warning():
    """A sample in a cell without any trained corner warns and extrapolates the nearest rule."""
    rng = np.random.default_rng(12)
    x = np.vstack([rng.uniform([0, 0], [0.3, 1], size=(400, 2)), [[1.0, 1.0]]])
    model = TSFuzzyModel.fit(x, smooth_target(x), (5, 5))
    probe = np.array([0.8, 0.1])
    assert model.coverage(probe[None])[0] == 0.0
    with pytest.warns(UncoveredInputWarning, match="nearest stored rule"):
        value = model.predict(probe)
    rb = model.rule_base
    s = (probe - rb.lower) / (rb.upper - rb.lower) * 4
    r = np.argmin(((rb.rule_grid_indices() - s) ** 2).sum(1))
    expected = model.consequents[r, 0] + model.consequents[r, 1:] @ (s - rb.rule_grid_indices()[r])
    assert value == pytest.approx(expected, rel=EXACT)
    with pytest.warns(UncoveredInputWarning, match="1 of 2 samples"):
        batch = model.predict(np.vstack([probe, [0.1, 0.5]]))
    assert batch[0] == pytest.approx(expected, rel=EXACT)


def test_single_pose_equals_batch_and_returns_float():
    """A single pose gives a float (or an (m,) array) equal to the batch prediction."""
    poses = trajectory_poses()
    forces = branch_forces(poses)
    models = quiet_fit(BranchForceModels, poses, forces, (3, 2, 3, 4, 3))
    probe = poses[::50]
    batch = models.predict(probe)
    one = np.array([models.predict(p) for p in probe])
    assert one.shape == batch.shape == (probe.shape[0], 6)
    np.testing.assert_allclose(one, batch, rtol=EXACT)
    value = models[2].predict(probe[0])
    assert isinstance(value, float)
    assert value == pytest.approx(batch[0, 2], rel=EXACT)


def test_models_are_immutable():
    """Fitted models are frozen and their arrays read-only."""
    rng = np.random.default_rng(13)
    x = rng.uniform(size=(200, 2))
    model = TSFuzzyModel.fit(x, smooth_target(x), 3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.output_name = "other"  # type: ignore[misc]
    for array in (model.consequents, model.rule_base.lower, model.rule_base.rules):
        with pytest.raises(ValueError):
            array[0] = 0


# ---------------------------------------------------------------------- range handling
def test_clamping_warning_names_input_and_excess():
    """An input beyond its training range is clamped, with a warning naming it and the excess."""
    poses = trajectory_poses()
    model = quiet_fit(TSFuzzyModel, poses, branch_forces(poses)[:, 0], DEFAULT_PARTITIONS)
    rb = model.rule_base
    inside = poses[300].copy()
    outside = inside.copy()
    outside[2] = rb.upper[2] + 0.0125  # z, 12.5 mm above the training maximum
    clamped = inside.copy()
    clamped[2] = rb.upper[2]
    with pytest.warns(ExtrapolationWarning) as record:
        value = model.predict(outside)
    message = str(record[0].message)
    assert "'z'" in message and "0.0125 m" in message and "above max" in message
    assert value == pytest.approx(model.predict(clamped), rel=EXACT)
    below = inside.copy()
    below[3] = rb.lower[3] - 0.02  # alpha, 0.02 rad below
    with pytest.warns(ExtrapolationWarning, match=r"'alpha' by up to 0\.02 rad \(below min"):
        batch = model.predict(np.vstack([inside, below, outside]))
    assert batch[2] == pytest.approx(value, rel=EXACT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model.predict(poses)  # training data is inside the range: no warning


def test_constant_input_is_dropped_and_ignored():
    """A constant training input is dropped with a warning naming it; predict ignores it."""
    rng = np.random.default_rng(14)
    x = rng.uniform(size=(600, 3))
    x[:, 1] = 0.25
    y = smooth_target(x[:, [0, 2]])
    with pytest.warns(ConstantInputWarning, match="input 'x1' is constant"):
        model = TSFuzzyModel.fit(x, y, (3, 4, 3))
    assert model.rule_base.active.tolist() == [True, False, True]
    reduced = TSFuzzyModel.fit(x[:, [0, 2]], y, (3, 3))
    probe = rng.uniform(size=(20, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        moved = model.predict(probe)
    np.testing.assert_allclose(moved, reduced.predict(probe[:, [0, 2]]), rtol=EXACT)
    assert model.predict(probe[0]) == pytest.approx(moved[0], rel=EXACT)


# ---------------------------------------------------------------------- storage
@pytest.mark.parametrize("tnorm", ["product", "minimum"])
def test_save_load_round_trip_is_bitwise(tmp_path, tnorm):
    """Saved and loaded models predict bit for bit the same and keep names and metrics."""
    poses = trajectory_poses()
    poses[:, 4] = 0.0  # a dropped input must survive the round trip too
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConstantInputWarning)
        models = quiet_fit(BranchForceModels, poses, branch_forces(poses), (3, 4, 3, 3, 2),
                           tnorm=tnorm, output_names=tuple("ABCDEF"))
    path = models.save(tmp_path / "branches")
    assert path.suffix == ".npz"
    loaded = BranchForceModels.load(path)
    probe = poses[::9] * 1.01
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        np.testing.assert_array_equal(loaded.predict(probe), models.predict(probe))
        np.testing.assert_array_equal(loaded.predict(probe[3]), models.predict(probe[3]))
    assert loaded.output_names == tuple("ABCDEF")
    assert loaded.train_metrics == models.train_metrics
    assert loaded.fit_time_s == models.fit_time_s
    assert loaded.rule_base.tnorm == tnorm
    np.testing.assert_array_equal(loaded.rule_base.active, models.rule_base.active)
    single = models["C"]
    single_path = single.save(tmp_path / "c.npz")
    again = TSFuzzyModel.load(single_path)
    assert again.predict(poses[10]) == single.predict(poses[10])
    assert again.train_metrics == single.train_metrics and again.output_name == "C"
    with pytest.raises(IdentificationError, match="BranchForceModels.load"):
        TSFuzzyModel.load(path)


def test_load_rejects_foreign_file(tmp_path):
    """Loading an npz file that is not a model file raises a clear error."""
    path = tmp_path / "other.npz"
    np.savez(path, a=np.zeros(3))
    with pytest.raises(IdentificationError, match="not a pusupu T-S fuzzy model file"):
        BranchForceModels.load(path)


# ---------------------------------------------------------------------- errors
def _data(n: int = 300, m: int = 6) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(15)
    x = rng.uniform(size=(n, 5))
    return x, np.column_stack([smooth_target(x) + j for j in range(m)])


@pytest.mark.parametrize(
    ("poses", "forces", "kwargs", "error", "pattern"),
    [
        (np.zeros(5), None, {}, InputError, re.escape("shape (N, n), got (5,)")),
        (None, np.zeros(300), {}, InputError, re.escape("shape (N, m), got (300,)")),
        ("short", None, {}, InputError, "300 samples but outputs has 299"),
        ("nan", None, {}, InputError, "nan at sample 17, column 'z'"),
        (None, "inf", {}, InputError, "inf at sample 4, column 'F2'"),
        (None, "constant", {}, IdentificationError, "output 'F4' is constant"),
        (None, None, {"partitions": 1}, IdentificationError, "at least K = 2"),
        (None, None, {"partitions": (3, 3, 1, 3, 3)}, IdentificationError,
         "partitions for input 'z' is 1"),
        (None, None, {"partitions": (3, 3)}, IdentificationError, "2 entries but there are 5"),
        (None, None, {"partitions": 2.5}, IdentificationError, "must be an int"),
        (None, None, {"method": "lsq"}, IdentificationError, "unknown method 'lsq'"),
        (None, None, {"tnorm": "max"}, IdentificationError, "unknown t-norm 'max'"),
        (None, None, {"rls_form": "fast"}, IdentificationError, "unknown rls_form"),
        (None, None, {"lam": 1e-3}, IdentificationError, "lam applies to method='ls'"),
        (None, None, {"method": "ls", "lam": -1.0}, IdentificationError, "lam must be"),
        (None, None, {"alpha": 0.0}, IdentificationError, "alpha must be"),
        (None, None, {"prior": "mean"}, IdentificationError, "unknown prior 'mean'"),
        (None, None, {"method": "ls", "lam": 0.0, "partitions": 4}, IdentificationError,
         r"300 samples for \d+ consequent parameters.*needs at least \d+ samples"),
    ],
)
def test_bad_input_raises_clear_error(poses, forces, kwargs, error, pattern):
    """Every bad argument raises a PusupuError whose message names what is wrong."""
    x, f = _data()
    if isinstance(poses, str):
        if poses == "short":
            f = f[:-1]
        else:
            x = x.copy()
            x[17, 2] = np.nan
    elif poses is not None:
        x = poses
    if isinstance(forces, str):
        f = f.copy()
        if forces == "inf":
            f[4, 1] = np.inf
        else:
            f[:, 3] = 12.0
    elif forces is not None:
        f = forces
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnderdeterminedWarning)
        with pytest.raises(error, match=pattern) as info:
            BranchForceModels.fit(x, f, **kwargs)
    assert isinstance(info.value, PusupuError)


def test_too_few_samples_with_ridge_warns_how_many_are_needed():
    """With regularisation, fewer samples than parameters warns and says how many are needed."""
    x, f = _data(100)
    with pytest.warns(UnderdeterminedWarning, match=r"100 samples for (\d+) .* at least \1 "):
        models = BranchForceModels.fit(x, f, 3, method="ls")
    assert all(np.isfinite(m.rmse) for m in models.train_metrics)


def test_all_inputs_constant_is_an_error():
    """Inputs that are all constant leave nothing to identify."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConstantInputWarning)
        with pytest.raises(IdentificationError, match="every input is constant"):
            TSFuzzyModel.fit(np.ones((50, 2)), np.arange(50.0), 3)


@pytest.mark.parametrize(
    ("value", "pattern"),
    [(np.zeros(4), re.escape("shape (5,), got (4,)")),
     (np.zeros((3, 4)), re.escape("shape (N, 5), got (3, 4)")),
     (np.array([0.0, 0.0, np.nan, 0.0, 0.0]), "input 'z' is nan"),
     (np.array([[0.0] * 5, [0.0, np.inf, 0.0, 0.0, 0.0]]), "inf at sample 1, column 'y'")],
)
def test_predict_rejects_bad_input(value, pattern):
    """predict() names the expected and actual shapes, or the non-finite input."""
    x, f = _data()
    model = quiet_fit(TSFuzzyModel, x, f[:, 0], DEFAULT_PARTITIONS)
    with pytest.raises(InputError, match=pattern):
        model.predict(value)


def test_default_names():
    """Five inputs are named as the pose; other counts get x0, x1, ...; outputs F1..Fm."""
    rng = np.random.default_rng(16)
    five = quiet_fit(BranchForceModels, rng.uniform(size=(300, 5)),
                     rng.uniform(size=(300, 2)), 2)
    assert five.input_names == ("x", "y", "z", "alpha", "beta")
    assert five.rule_base.input_units == ("m", "m", "m", "rad", "rad")
    assert five.output_names == ("F1", "F2") and five.output_units == ("N", "N")
    three = TSFuzzyModel.fit(rng.uniform(size=(300, 3)), rng.uniform(size=300), 2)
    assert three.input_names == ("x0", "x1", "x2")


def test_summary_lists_every_branch():
    """The text summary has one line per branch with its RMSE."""
    poses = trajectory_poses()
    models = quiet_fit(BranchForceModels, poses, branch_forces(poses), 3)
    lines = models.summary().splitlines()
    assert len(lines) == 2 + 6
    for name, line in zip(models.output_names, lines[2:], strict=True):
        assert line.split()[0] == name


def test_from_models_stacks_and_checks_rule_bases():
    """Single-output models on the same inputs stack into branch models; others are refused."""
    x, f = _data(400)
    a = TSFuzzyModel.fit(x, f[:, 0], 2, output_name="A")
    b = TSFuzzyModel.fit(x, f[:, 1], 2, output_name="B")
    stacked = BranchForceModels.from_models([a, b])
    np.testing.assert_allclose(stacked.predict(x)[:, 1], b.predict(x), rtol=EXACT)
    other = TSFuzzyModel.fit(x[:200], f[:200, 1], 2)
    with pytest.raises(IdentificationError, match="different rule base"):
        BranchForceModels.from_models([a, other])


@pytest.mark.parametrize("sizes", list(itertools.product([2, 3], repeat=2)))
def test_training_data_is_fully_covered(sizes):
    """Every rule a training sample fires is stored, so training coverage is exactly 1."""
    rng = np.random.default_rng(sum(sizes))
    x = rng.normal(size=(50, 2))
    rb = RuleBase.from_data(x, sizes)
    np.testing.assert_array_equal(rb.coverage(x), 1.0)
