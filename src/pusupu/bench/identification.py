"""Benchmarks of the T-S fuzzy identification layer (paper Sect. 3).

Synthetic data with the shape of the real problem: 1400 training poses (7 s at 200 Hz) along
a smooth multi-sine trajectory of the platform (x, y, z [m], alpha, beta [rad]) and six
smooth nonlinear driving forces [N]; the held-out set is the same trajectory at the
midpoints between training samples ("near"), and the next 7 s of the trajectory ("far": a
different path through the same box, partly outside the trained cells). Each measurement
first checks its result (train RMSE, single-pose == batch) and only then counts its time.

Run ``pusupu bench --only identification [--quick]``; :func:`run` returns the numbers.
pyFUME (optional, ``pip install pyfume``) is timed as a peer when importable.
"""

from __future__ import annotations

import contextlib
import io
import math
import sys
import time
import warnings
from collections.abc import Callable
from typing import TypeVar

import numpy as np

from pusupu.identification import (
    DEFAULT_PARTITIONS,
    PAPER_PARTITIONS,
    BranchForceModels,
    IdentificationWarning,
    UnderdeterminedWarning,
)

RATE = 200.0  # [Hz] sampling rate of the training data
DURATION = 7.0  # [s] length of the training trajectory
#: Train NRMSE bound (RMSE / std of the force) every branch must meet before its time counts.
TRAIN_NRMSE_MAX = {DEFAULT_PARTITIONS: 0.02, PAPER_PARTITIONS: 0.02}
SINGLE_VS_BATCH = 1e-9  # [-] relative agreement of the single-pose and batch paths


T = TypeVar("T")


def poses_at(t: np.ndarray) -> np.ndarray:
    """Platform poses along the benchmark trajectory.

    Args:
        t: Times in [s], of shape (N,).

    Returns:
        Poses of shape (N, 5): x, y, z [m], alpha, beta [rad].
    """
    w = 2.0 * np.pi
    return np.column_stack([
        0.03 * np.sin(w * 0.31 * t) + 0.01 * np.sin(w * 1.13 * t),
        0.03 * np.sin(w * 0.47 * t + 1.0),
        0.50 + 0.02 * np.sin(w * 0.23 * t + 0.4) * np.cos(w * 0.61 * t),
        0.12 * np.sin(w * 0.37 * t + 2.0),
        0.10 * np.sin(w * 0.53 * t + 0.5) + 0.02 * np.sin(w * 1.7 * t),
    ])


def forces_at(poses: np.ndarray) -> np.ndarray:
    """Six smooth nonlinear driving forces of the poses (a stand-in for Kane's model).

    Args:
        poses: Poses of shape (N, 5).

    Returns:
        Forces of shape (N, 6) in [N].
    """
    x, y, z, a, b = poses.T
    phase = 2.0 * np.pi * np.arange(6) / 6.0
    cols = []
    for i, ph in enumerate(phase):
        cols.append(900.0 + 4e3 * (np.cos(ph) * x + np.sin(ph) * y)
                    + 2e4 * (z - 0.5) ** 2 * (1 + i % 2)
                    + 300.0 * np.sin(12.0 * a + ph) * np.cos(8.0 * b)
                    + 150.0 * np.tanh(20.0 * (x * np.sin(ph) - y * np.cos(ph)))
                    + 80.0 * np.cos(15.0 * b - ph))
    return np.column_stack(cols)


def synthetic_problem(far: bool = False
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Training and held-out poses and forces.

    Args:
        far: Held-out set from the next 7 s of the trajectory instead of the midpoints.

    Returns:
        ``(poses_train (1400, 5), forces_train (1400, 6), poses_held (1400, 5),
        forces_held (1400, 6))``.
    """
    t = np.arange(int(round(DURATION * RATE))) / RATE
    p_train = poses_at(t)
    p_held = poses_at(t + DURATION) if far else poses_at(t + 0.5 / RATE)
    return p_train, forces_at(p_train), p_held, forces_at(p_held)


def _best_of(fn: Callable[[], T], repeats: int) -> tuple[float, T]:
    best = math.inf
    out = fn()
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


def worst_rmse(models: BranchForceModels, poses: np.ndarray, forces: np.ndarray) -> float:
    """RMSE of the worst branch on a data set.

    Args:
        models: Fitted models.
        poses: Poses of shape (N, 5).
        forces: Forces of shape (N, 6) in [N].

    Returns:
        The largest per-branch RMSE in [N].
    """
    with warnings.catch_warnings():  # held-out poses may leave the range or trained cells
        warnings.simplefilter("ignore", IdentificationWarning)
        return float(np.sqrt(np.mean((models.predict(poses) - forces) ** 2, axis=0)).max())


def prior_comparison() -> dict[str, float]:
    """Train / held-out near / far worst-branch RMSE with the paper's P0 = 0 prior.

    Returns:
        Keys ``*_zero_prior_N`` for the default and the paper partitions, in [N].
    """
    p_train, f_train, p_near, f_near = synthetic_problem()
    _, _, p_far, f_far = synthetic_problem(far=True)
    out = {}
    for tag, parts in (("", DEFAULT_PARTITIONS), ("_paper", PAPER_PARTITIONS)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UnderdeterminedWarning)
            models = BranchForceModels.fit(p_train, f_train, parts, prior="zero")
        out[f"train_rmse{tag}_zero_prior_N"] = worst_rmse(models, p_train, f_train)
        out[f"heldout_rmse{tag}_zero_prior_N"] = worst_rmse(models, p_near, f_near)
        out[f"heldout_far_rmse{tag}_zero_prior_N"] = worst_rmse(models, p_far, f_far)
    return out


def _coverage(models: BranchForceModels, poses: np.ndarray) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        return models.rule_base.coverage(poses)


def bench_fit(partitions: tuple[int, ...], quick: bool) -> tuple[float, BranchForceModels]:
    """Time the fit of six branches (RLS, information form) on the training data.

    Args:
        partitions: Fuzzy sets per input.
        quick: Fewer repeats.

    Returns:
        ``(best wall time [s], fitted models)``.
    """
    poses, forces, _, _ = synthetic_problem()

    def fit() -> BranchForceModels:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UnderdeterminedWarning)  # the paper preset is
            return BranchForceModels.fit(poses, forces, partitions, method="rls")

    models = fit()
    worst = max(m.nrmse for m in models.train_metrics)
    assert worst < TRAIN_NRMSE_MAX[partitions], f"{partitions}: train NRMSE {worst:.3g}"
    return _best_of(fit, 2 if quick else 5)


def bench_predict(models: BranchForceModels, quick: bool) -> float:
    """Time one single-pose prediction of the six forces.

    Args:
        models: Fitted models.
        quick: Fewer calls.

    Returns:
        Best mean time per call in [us].
    """
    poses, _, _, _ = synthetic_problem()
    probe = poses[::97]
    batch = models.predict(probe)
    for p, ref in zip(probe, batch, strict=True):
        single = models.predict(p)
        assert np.allclose(single, ref, rtol=SINGLE_VS_BATCH, atol=0.0)
    x = probe[3].copy()
    calls = 2_000 if quick else 20_000
    best = math.inf
    for _ in range(3 if quick else 7):
        start = time.perf_counter()
        for _ in range(calls):
            models.predict(x)
        best = min(best, (time.perf_counter() - start) / calls)
    return best * 1e6


def floor_numpy_call_us() -> float:
    """Time of one trivial numpy call on a (5,) array, the floor of any numpy-based path.

    Returns:
        Best mean time per call in [us].
    """
    x = np.ones(5)
    best = math.inf
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(20_000):
            np.add(x, x)
        best = min(best, (time.perf_counter() - start) / 20_000)
    return best * 1e6


def pyfume_scores(p_train: np.ndarray, f_train: np.ndarray,
                  held: dict[str, tuple[np.ndarray, np.ndarray]],
                  clusters: tuple[int, ...] = (5,)) -> dict[str, float]:
    """Fit six branches with pyFUME (FCM clustering, first-order Sugeno) and score them.

    pyFUME gets the inputs normalised by the training ranges (as our models) and clusters
    on z-scored forces (raw forces would dominate the distances); its consequents are fitted
    to the raw forces. ``nr_clus = 5`` is the paper's "c = 5 rules" read literally. Needs
    only numpy and pyFUME, so it also runs in a venv of its own (pyFUME pins an old numpy).

    Args:
        p_train: Training poses (N, 5).
        f_train: Training forces (N, m) [N].
        held: Held-out sets by key suffix (``""``, ``"_far"``, ...): poses (M, 5), forces
            (M, m) [N]; the poses are clipped to the training ranges like ours are.
        clusters: Cluster counts to fit.

    Returns:
        Per cluster count (keys end in ``_c<k>`` except for 5 clusters): ``pyfume_fit_s``
        (six branches), ``pyfume_heldout<suffix>_rmse_N`` (worst branch) and
        ``pyfume_heldout<suffix>_mean_rmse_N`` (mean over the branches) [N],
        ``pyfume_predict_us`` (one force, one pose, through simpful).

    Raises:
        ImportError: If pyFUME cannot be imported.
    """
    with contextlib.redirect_stdout(io.StringIO()):
        import pyfume
    lo, hi = p_train.min(0), p_train.max(0)
    x_train = (p_train - lo) / (hi - lo)
    scaled = {k: (np.clip((p - lo) / (hi - lo), 0, 1), f) for k, (p, f) in held.items()}
    names = [f"x{i}" for i in range(p_train.shape[1])]
    out: dict[str, float] = {}
    for n_clusters in clusters:
        start = time.perf_counter()
        fitted = []
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for j in range(f_train.shape[1]):
                y = f_train[:, j]
                _, partition, _ = pyfume.Clusterer(
                    x_train=x_train, y_train=(y - y.mean()) / y.std(),
                    nr_clus=n_clusters).cluster(method="fcm")
                antecedents = pyfume.AntecedentEstimator(
                    x_train=x_train, partition_matrix=partition).determineMF()
                strengths = pyfume.FireStrengthCalculator(
                    antecedent_parameters=antecedents, nr_clus=n_clusters,
                    variable_names=names).calculate_fire_strength(data=x_train)
                consequents = pyfume.ConsequentEstimator(
                    x_train=x_train, y_train=y, firing_strengths=strengths).suglms()
                fitted.append(pyfume.SugenoFISBuilder(
                    antecedent_sets=antecedents, consequent_parameters=consequents,
                    variable_names=names, save_simpful_code=False).get_model())
        suffix = "" if n_clusters == 5 else f"_c{n_clusters}"
        out[f"pyfume_fit_s{suffix}"] = time.perf_counter() - start
        predict_s = math.inf
        for which, (x_held, f_held) in scaled.items():
            rmse = []
            with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                for j, model in enumerate(fitted):
                    tester = pyfume.SugenoFISTester(model=model, test_data=x_held,
                                                    variable_names=names)
                    start = time.perf_counter()
                    pred, _ = tester.predict()
                    predict_s = min(predict_s,
                                    (time.perf_counter() - start) / x_held.shape[0])
                    rmse.append(float(np.sqrt(np.mean((pred - f_held[:, j]) ** 2))))
            out[f"pyfume_heldout{which}_rmse_N{suffix}"] = max(rmse)
            out[f"pyfume_heldout{which}_mean_rmse_N{suffix}"] = float(np.mean(rmse))
        out[f"pyfume_predict_us{suffix}"] = predict_s * 1e6
    return out


def bench_pyfume(quick: bool) -> dict[str, float]:
    """The pyFUME peer on the synthetic problem (:func:`pyfume_scores`); NaNs without pyFUME.

    Args:
        quick: Only ``nr_clus = 5`` and fewer held-out samples for its slow predictor.

    Returns:
        ``pyfume_available`` and the keys of :func:`pyfume_scores` for 5 clusters (and 20
        unless ``quick``); NaNs with ``pyfume_available = 0`` when pyFUME cannot be imported.
    """
    keys = ("pyfume_fit_s", "pyfume_heldout_rmse_N", "pyfume_heldout_far_rmse_N",
            "pyfume_predict_us")
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            import pyfume  # noqa: F401
    except Exception as exc:  # any import failure (missing, broken pins) means: skip
        print(f"pyFUME skipped: cannot import it ({exc!r}); install it in a venv of its own "
              "(it pins old numpy/scipy) and call pyfume_scores there, see "
              "docs/identification.md", file=sys.stderr)
        return {"pyfume_available": 0.0, **{k: math.nan for k in keys}}
    p_train, f_train, p_near, f_near = synthetic_problem()
    _, _, p_far, f_far = synthetic_problem(far=True)
    step = 10 if quick else 2  # simpful infers one sample at a time (about 1 ms each)
    held = {"": (p_near[::step], f_near[::step]), "_far": (p_far[::step], f_far[::step])}
    return {"pyfume_available": 1.0,
            **pyfume_scores(p_train, f_train, held, (5,) if quick else (5, 20))}


def bench_dynamic_fits(quick: bool) -> dict[str, float]:
    """Fit times of ``identify --data``'s models on the noise-free study's training set.

    The physics regressor (Kane's columns, QR, weighted LS), the LPV T–S model and the
    pose-only T–S models, each on the same 4200 Kane states
    (:func:`pusupu.force_data.identification_sets`), against a floor of the same run: one
    Kane inverse dynamics of those states (the physics regressor evaluates 17 such columns).
    Each fit is checked (held-out RMSE) before its time counts.

    Args:
        quick: Fewer repeats.

    Returns:
        ``fit_physics_ms``, ``fit_lpv_ms``, ``fit_ts_ms``, ``kane_id_floor_ms`` [ms], the
        ``*_over_kane`` ratios [-] and ``dynamic_fit_samples``.
    """
    from pusupu.description.robot import load_robot
    from pusupu.dynamics import KaneModel
    from pusupu.force_data import identification_sets
    from pusupu.identification.lpv import LPVFuzzyModel
    from pusupu.physics_regressor import PhysicsModel

    robot = load_robot()
    sets = identification_sets(robot)
    tr, te = sets.train, sets.test
    kane = KaneModel(robot)
    repeats = 1 if quick else 3
    floor_s, _ = _best_of(lambda: kane.inverse_dynamics(tr.poses, tr.vel, tr.acc), repeats)
    phys_s, phys = _best_of(lambda: PhysicsModel.fit(robot, tr.poses, tr.vel, tr.acc,
                                                     tr.forces), repeats)
    lpv_s, lpv = _best_of(lambda: LPVFuzzyModel.fit(tr.poses, tr.vel, tr.acc, tr.forces),
                          repeats)

    def ts_fit() -> BranchForceModels:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentificationWarning)
            return BranchForceModels.fit(tr.poses, tr.forces)

    ts_s, ts = _best_of(ts_fit, repeats)
    for name, pred, bound in (("physics", phys.predict(te.poses, te.vel, te.acc), 1e-6),
                              ("lpv", lpv.predict(te.poses, te.vel, te.acc), 0.05),
                              ("ts", ts.predict(te.poses), 5.0)):
        rmse = float(np.sqrt(np.mean((pred - te.forces) ** 2, axis=0)).max())
        assert rmse < bound, f"{name}: held-out RMSE {rmse:.3g} N"
    return {"fit_physics_ms": 1e3 * phys_s, "fit_lpv_ms": 1e3 * lpv_s, "fit_ts_ms": 1e3 * ts_s,
            "kane_id_floor_ms": 1e3 * floor_s, "fit_physics_over_kane": phys_s / floor_s,
            "fit_lpv_over_kane": lpv_s / floor_s, "fit_ts_over_kane": ts_s / floor_s,
            "dynamic_fit_samples": float(tr.n_samples)}


def run(quick: bool = False) -> dict[str, float]:
    """Run every benchmark of this file.

    Args:
        quick: Fewer repeats and a reduced pyFUME comparison (for CI smoke runs).

    Returns:
        Numbers with stable keys: ``identify_fit_s`` and ``predict_us`` (default partition),
        ``identify_fit_paper_s`` and ``predict_paper_us`` (paper preset, K = 5), train and
        held-out RMSE [N] (worst branch), the same with the paper's P0 = 0 prior, the numpy
        floor and the ratio to it, the fit times of the measured-data models
        (:func:`bench_dynamic_fits`), and the pyFUME peer numbers (NaN when pyFUME is not
        installed).
    """
    p_train, f_train, p_held, f_held = synthetic_problem()
    _, _, p_far, f_far = synthetic_problem(far=True)
    floor_us = floor_numpy_call_us()
    fit_s, models = bench_fit(DEFAULT_PARTITIONS, quick)
    fit_paper_s, paper = bench_fit(PAPER_PARTITIONS, quick)
    predict_us = bench_predict(models, quick)
    predict_paper_us = bench_predict(paper, quick)
    result = {
        "identify_fit_s": fit_s,
        "predict_us": predict_us,
        "identify_fit_paper_s": fit_paper_s,
        "predict_paper_us": predict_paper_us,
        "numpy_call_floor_us": floor_us,
        "predict_over_floor": predict_us / floor_us,
        "train_rmse_N": max(m.rmse for m in models.train_metrics),
        "train_rmse_paper_N": max(m.rmse for m in paper.train_metrics),
        "heldout_rmse_N": worst_rmse(models, p_held, f_held),
        "heldout_rmse_paper_N": worst_rmse(paper, p_held, f_held),
        "heldout_far_rmse_N": worst_rmse(models, p_far, f_far),
        "heldout_far_rmse_paper_N": worst_rmse(paper, p_far, f_far),
        "far_coverage": float(_coverage(models, p_far).mean()),
        "far_coverage_paper": float(_coverage(paper, p_far).mean()),
        "force_std_N": float(f_train.std(axis=0).max()),
        "n_rules": float(models.rule_base.n_rules),
        "n_rules_paper": float(paper.rule_base.n_rules),
    }
    result.update(prior_comparison())
    result.update(bench_dynamic_fits(quick))
    result.update(bench_pyfume(quick))
    return result
