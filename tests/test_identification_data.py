"""The robot's identification data and study: exciting training design, three roles, baselines."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from pusupu.description.trajectory import box_states, random_trajectory_specs, reference_spec
from pusupu.dynamics import KaneModel, PinocchioModel
from pusupu.errors import InputError
from pusupu.force_data import (
    ROLES,
    SEEDS,
    TRAIN_BOX_MARGIN,
    DataSet,
    design_conditioning,
    identification_sets,
    static_forces,
)
from pusupu.force_models import default_branch6_model, fit_default_models
from pusupu.identification import (
    DEFAULT_PARTITIONS,
    AffineModel,
    BranchForceModels,
    ExtrapolationWarning,
    IdentificationError,
    UncoveredInputWarning,
)
from pusupu.simulation import SimulationSettings, simulate
from pusupu.studies.identification import identification_study, partition_search

#: Largest condition number accepted for the standardised training poses [-] (measured 1.56;
#: a design that leaves one direction nearly unexcited has 1e2 and more).
TRAIN_CONDITION_MAX = 3.0
#: Relative agreement of two least-squares solutions of the same well-posed problem [-].
LSTSQ_RTOL = 1e-8
#: Relative agreement of the Kane and the Pinocchio closed-loop forces [-] (docs/dynamics.md).
KANE_VS_PINOCCHIO = 1e-6
#: The T–S test error may exceed the physics floor of pose-only inputs by at most this factor.
FLOOR_FACTOR = 1.05


@pytest.fixture(scope="module")
def sets(robot):
    return identification_sets(robot)


@pytest.fixture(scope="module")
def study(robot):
    return identification_study(robot)


def _rms(e: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(e * e, axis=0))


def test_reference_path_misses_one_pose_direction(robot):
    """On the reference, alpha/A_alpha = (x/A_x + z/A_z)/sqrt(2) exactly: its poses have rank 4."""
    ref = identification_sets(robot).train.part("reference")
    spec = reference_spec(robot)
    d = (ref.poses - np.asarray(spec.centre)) / np.asarray(spec.amplitudes)
    np.testing.assert_allclose(d[:, 3], (d[:, 0] + d[:, 2]) / np.sqrt(2.0), atol=1e-12)
    assert design_conditioning(ref.poses).rank == 4


def test_training_poses_have_full_rank_and_a_small_condition_number(sets):
    """The training design spans all five pose directions, condition number below 3."""
    x = sets.train.poses
    z = (x - x.mean(axis=0)) / x.std(axis=0)
    s = np.linalg.svd(z, compute_uv=False)
    assert np.linalg.matrix_rank(z) == 5
    assert s[0] / s[-1] < TRAIN_CONDITION_MAX
    cond = design_conditioning(x)
    assert cond.rank == 5 and cond.condition_number == pytest.approx(s[0] / s[-1], rel=1e-12)


def test_sets_are_independent_draws(sets):
    """No validation or test pose occurs in another set; each role has its own seed."""
    assert len(set(SEEDS.values())) == len(ROLES)
    seen = {}
    for role in ROLES:
        rows = {tuple(p) for p in sets.role(role).poses}
        for other, prev in seen.items():
            assert not rows & prev, (role, other)
        seen[role] = rows


def test_held_out_sets_stay_inside_the_training_ranges(sets):
    """Validation and test poses lie inside the training min/max (no clamping when scored)."""
    lo, hi = sets.train.poses.min(axis=0), sets.train.poses.max(axis=0)
    for role in ("validation", "test"):
        x = sets.role(role).poses
        assert np.all(x >= lo) and np.all(x <= hi), role


def test_forces_are_kane_at_the_sets_own_rates_and_accelerations(robot, sets):
    """Each set's forces are Kane's at its own poses, rates and accelerations (not at rest)."""
    kane = KaneModel(robot)
    for role in ROLES:
        d = sets.role(role)
        np.testing.assert_allclose(kane.inverse_dynamics(d.poses, d.vel, d.acc).forces,
                                   d.forces, rtol=0, atol=1e-9)
        assert np.abs(d.acc).max() > 0  # a moving robot, not the static force


def test_latin_hypercube_fills_every_stratum(robot):
    """A Latin hypercube puts exactly one pose in each of the n strata of every coordinate."""
    n, half = 50, np.asarray(reference_spec(robot).amplitudes)
    pose, _, _ = box_states(robot, n, 3, half, np.zeros(5), np.zeros(5), latin=True)
    u = (pose - robot.home_pose) / half  # in [-1, 1)
    strata = np.floor((u + 1.0) / 2.0 * n).astype(int)
    for k in range(5):
        assert sorted(strata[:, k]) == list(range(n))


def test_random_trajectories_stay_in_the_reference_family(robot):
    """Seeded random trajectories: same seed same specs, amplitudes within the reference's."""
    a = random_trajectory_specs(robot, 4, 11)
    assert a == random_trajectory_specs(robot, 4, 11) != random_trajectory_specs(robot, 4, 12)
    ref = np.asarray(reference_spec(robot).amplitudes)
    for spec in a:
        assert np.all(np.asarray(spec.amplitudes) <= ref) and set(spec.cycles) <= {1, 2}
    with pytest.raises(InputError, match="amplitude_range"):
        random_trajectory_specs(robot, 1, 0, amplitude_range=(1.0, 0.5))


def test_affine_baseline_equals_numpy_lstsq(sets):
    """The affine baseline predicts what numpy's lstsq on [1, pose] predicts."""
    x, f = sets.train.poses, sets.train.forces
    coef = np.linalg.lstsq(np.column_stack([np.ones(len(x)), x]), f, rcond=None)[0]
    xt = sets.test.poses
    expected = np.column_stack([np.ones(len(xt)), xt]) @ coef
    np.testing.assert_allclose(AffineModel.fit(x, f).predict(xt), expected, rtol=LSTSQ_RTOL)
    np.testing.assert_allclose(AffineModel.fit(x, f).predict(xt[0]), expected[0],
                               rtol=LSTSQ_RTOL)


def test_affine_baseline_refuses_too_few_samples_and_nan():
    """An affine fit needs n + 1 samples and finite data, and says which sample is bad."""
    with pytest.raises(IdentificationError, match="at least 6 samples"):
        AffineModel.fit(np.ones((5, 5)), np.ones((5, 2)))
    x = np.random.default_rng(0).normal(size=(20, 5))
    x[7, 2] = np.nan
    with pytest.raises(InputError, match="sample 7"):
        AffineModel.fit(x, np.ones((20, 1)))


def test_study_baselines_match_independent_computations(robot, sets, study):
    """The study's affine and static errors equal lstsq and Kane F(q, 0, 0) computed here."""
    x, f = sets.train.poses, sets.train.forces
    coef = np.linalg.lstsq(np.column_stack([np.ones(len(x)), x]), f, rcond=None)[0]
    kane = KaneModel(robot)
    for role in ROLES:
        d = sets.role(role)
        affine = np.column_stack([np.ones(len(d.poses)), d.poses]) @ coef
        np.testing.assert_allclose(study.errors["affine"][role].rmse, _rms(affine - d.forces),
                                   rtol=1e-6)
        zero = np.zeros_like(d.poses)
        rest = kane.inverse_dynamics(d.poses, zero, zero).forces
        np.testing.assert_allclose(study.errors["static"][role].rmse, _rms(rest - d.forces),
                                   rtol=1e-12)


def test_static_forces_agree_with_pinocchio_at_rest(robot, sets):
    """The static floor's forces at rest equal the Pinocchio closed-loop model's."""
    poses = sets.test.poses[::700]
    zero = np.zeros_like(poses)
    ref = PinocchioModel(robot).inverse_dynamics(poses, zero, zero).forces
    np.testing.assert_allclose(static_forces(robot, poses), ref,
                               rtol=KANE_VS_PINOCCHIO, atol=KANE_VS_PINOCCHIO * np.abs(ref).max())


class _Unreadable(DataSet):
    """A data set whose samples raise when read (to prove a function does not read them)."""

    @property
    def poses(self) -> np.ndarray:  # type: ignore[override]
        raise AssertionError("the test set was read")

    @property
    def forces(self) -> np.ndarray:  # type: ignore[override]
        raise AssertionError("the test set was read")


def test_partition_search_reads_no_test_data(robot, sets):
    """The partition/prior choice uses only the training and validation sets."""
    blind = dataclasses.replace(sets, test=_Unreadable("test", sets.test.parts))
    search = partition_search(robot, [(2,) * 5, (2, 2, 2, 3, 3)], sets=blind)
    assert {sc.prior for sc in search.scores} == {"affine", "zero"} and len(search.scores) == 4
    with pytest.raises(AssertionError, match="test set was read"):
        _ = blind.test.poses


def test_default_partition_beats_the_previous_default_on_validation(robot, sets):
    """On the validation set the default partition scores below (2,2,2,3,3) and uniform K = 3."""
    search = partition_search(robot, [DEFAULT_PARTITIONS, (2, 2, 2, 3, 3), (3,) * 5],
                              priors=("affine",), sets=sets)
    assert search.best.partitions == tuple(DEFAULT_PARTITIONS)


def test_ts_reaches_the_pose_only_floor_on_the_test_set(study):
    """T–S test error is within 5 % of the static floor; the goal of 1 N is below that floor."""
    ts, static = study.errors["ts"]["test"].mean_rmse, study.errors["static"]["test"].mean_rmse
    assert ts <= FLOOR_FACTOR * static
    # Measured 1.09 N against a floor of 1.10 N: the goal of <= 1 N mean is not reached.
    assert static > 1.0


def test_ts_beats_affine_on_the_reference_path(study):
    """On the path the controllers run the T–S models are well below the affine fit's error."""
    ts, affine = study.reference_errors["ts"], study.reference_errors["affine"]
    assert ts.mean_rmse < 0.5 * affine.mean_rmse


def test_reference_only_training_fails_off_the_path(study, sets):
    """A model trained on the reference alone has over twice the default's test error."""
    ref = sets.train.part("reference")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        old = BranchForceModels.fit(ref.poses, ref.forces, (2, 2, 2, 3, 3))
        old_rmse = _rms(old.predict(sets.test.poses) - sets.test.forces).mean()
    assert old_rmse > 2.0 * study.errors["ts"]["test"].mean_rmse


def test_study_uses_the_controllers_default_model(robot, study):
    """The reported model is the one whose branch 6 the fuzzy-PI controller uses."""
    assert study.models is fit_default_models(robot)
    np.testing.assert_allclose(default_branch6_model(robot).predict(study.reference.poses),
                               study.models.predict(study.reference.poses)[:, 5], rtol=1e-12)


def test_to_dict_has_every_model_and_role(study):
    """`identify --json`: RMSE per branch for T–S, affine and static on all three sets."""
    d = study.to_dict()
    for key in ("rmse_N", "max_error_N"):
        assert set(d[key]) == {"ts", "affine", "static"}
        for by in d[key].values():
            assert set(by) == set(ROLES) and all(len(v) == 6 for v in by.values())
    assert d["data"]["train_rank"] == 5
    assert d["mean_rmse_N"]["ts"]["test"] == pytest.approx(np.mean(d["rmse_N"]["ts"]["test"]))


@pytest.mark.slow
def test_fuzzy_pi_measured_pose_stays_inside_the_training_ranges(robot):
    """The fuzzy-PI run on the reference never clamps the T–S input (box margin 10 %)."""
    model = default_branch6_model(robot)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = simulate(robot, SimulationSettings(controller="fuzzy-pi"))
    bad = [w for w in caught if issubclass(w.category, (ExtrapolationWarning,
                                                         UncoveredInputWarning))]
    assert res.completed and not bad
    rb = model.rule_base
    assert np.all(res.pose_actual.min(axis=0) > rb.lower)
    assert np.all(res.pose_actual.max(axis=0) < rb.upper)
    # The margin comes from the widened training box, not from a lucky run.
    half = np.asarray(reference_spec(robot).amplitudes)
    np.testing.assert_allclose(rb.upper - robot.home_pose, TRAIN_BOX_MARGIN * half, rtol=0.01)
