"""Identification from measured data: log schema, sensor log, models that see the dynamics.

The physics regressor, the LPV T–S model and the study that scores them (issue 29).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from pusupu.cli import main
from pusupu.description.trajectory import reference_trajectory
from pusupu.dynamics import KaneModel
from pusupu.errors import InputError
from pusupu.force_data import identification_sets
from pusupu.identification.exceptions import IdentificationError
from pusupu.identification.lpv import LPVFuzzyModel
from pusupu.measured_data import MeasuredDataError, load_measured_data
from pusupu.physics_regressor import (
    PARAMETER_NAMES,
    PhysicsModel,
    kane_regressor,
    nominal_parameters,
    parameter_forces,
)
from pusupu.sensor_log import SensorModels, measure, write_log
from pusupu.simulation import SimulationSettings, simulate
from pusupu.studies.identification import identify_from_data

#: The issue's goal for models that see the dynamics, noise-free, held out [N].
GOAL_RMSE_N = 0.05
#: The issue's goal for the platform mass from a 10 s log at the default noise [-].
GOAL_MASS_RTOL = 0.01
#: Tracking tolerance of RLS with a 2.5 s memory at the default noise [-] (measured 0.6 %).
RLS_MASS_RTOL = 0.015
#: Acceleration error of the default Savitzky–Golay filter on the reference path, relative to
#: the largest acceleration [-] (measured 0.8 %: the smoother's gain at beta's frequency).
SG_ACC_RTOL = 1.5e-2
#: The branch-6 error of a physics model fitted on a noise-free Kane log against Kane's own
#: model in the loop [N]: the filter's ~1 % acceleration bias moves the fitted masses
#: (measured 8e-4 N).
FILTER_BIAS_N = 5e-3
#: Relative agreement of the in-loop study's scores between the minimal and the Pinocchio
#: plant with the same models [-] (measured 1.2e-5 on the physics and Kane rows, 2.3e-3 on
#: the data-only feedback runs).
PLANT_AGREEMENT = 1e-3
#: Round-off of a linear identity over Kane's forces of ~1e3 N [N].
ROUNDOFF_N = 1e-9
#: Round-off between the compiled and the numpy Kane, relative to a column's largest value [-]
#: (measured 2.4e-15).
COLUMN_RTOL = 1e-12


def _log(robot, path, traj=None, columns=None):
    """A CSV log of a Kane trajectory: its poses, the Kane forces, optional extra columns."""
    tr = traj or reference_trajectory(robot)
    F = KaneModel(robot).inverse_dynamics(tr.pose, tr.vel, tr.acc).forces
    header = ["t[s]", "x[mm]", "y[mm]", "z[mm]", "alpha[deg]", "beta[deg]",
              *(f"F{k}[N]" for k in range(1, 7))]
    data = np.column_stack([tr.t, 1e3 * tr.pose[:, :3], np.degrees(tr.pose[:, 3:]), F])
    lines = [",".join(header)] + [",".join(repr(float(v)) for v in row) for row in data]
    for (r, c), text in (columns or {}).items():
        cells = lines[r].split(",")
        cells[c] = text
        lines[r] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    return tr, F


def test_regressor_columns_sum_to_the_kane_model(robot):
    """Y theta_nominal equals the Kane model's own generalised force F' (linear in theta)."""
    sets = identification_sets(robot)
    ds = sets.test.parts[0]
    Y, G = kane_regressor(robot, ds.poses[::7], ds.vel[::7], ds.acc[::7])
    _, rhs, _ = KaneModel(robot, engine="numpy").generalized_forces(ds.poses[::7],
                                                                    ds.vel[::7], ds.acc[::7])
    assert Y.shape[2] == len(PARAMETER_NAMES)
    np.testing.assert_allclose(Y @ nominal_parameters(robot), rhs, atol=ROUNDOFF_N)


def test_regressor_compiled_columns_equal_the_numpy_ones(robot):
    """Every column and G from the compiled Kane equal the numpy model's to round-off."""
    ds = identification_sets(robot).test.parts[0]
    states = (ds.poses[::7], ds.vel[::7], ds.acc[::7])
    Y, G = kane_regressor(robot, *states)
    Y_np, G_np = kane_regressor(robot, *states, engine="numpy")
    scale = np.abs(Y_np).max(axis=(0, 1))  # each column's own size (units differ)
    np.testing.assert_allclose(Y / scale, Y_np / scale, atol=COLUMN_RTOL)
    np.testing.assert_allclose(G, G_np, atol=COLUMN_RTOL)
    with pytest.raises(InputError, match="numpy"):
        kane_regressor(robot, *states, engine="fortran")


def test_parameter_forces_equal_the_regressor_columns_times_theta(robot):
    """One Kane evaluation with constants theta gives G^T (G G^T)^-1 Y theta (any theta)."""
    ds = identification_sets(robot).test.parts[0]
    states = (ds.poses[::7], ds.vel[::7], ds.acc[::7])
    rng = np.random.default_rng(3)
    theta = nominal_parameters(robot) * rng.uniform(0.5, 1.5, len(PARAMETER_NAMES))
    theta[-3:] = (0.3, 200.0, 5.0)  # reflected mass [kg], viscous [N s/m], Coulomb [N]
    Y, G = kane_regressor(robot, *states, engine="numpy")
    lam = np.linalg.solve(G @ np.swapaxes(G, 1, 2), (Y @ theta)[..., None])[..., 0]
    np.testing.assert_allclose(parameter_forces(robot, theta, *states),
                               np.einsum("nji,nj->ni", G, lam), atol=ROUNDOFF_N)
    with pytest.raises(InputError, match="theta"):
        parameter_forces(robot, theta[:-1], *states)


def test_physics_fit_is_blind_to_the_internal_force_and_recovers_the_parameters(robot):
    """Forces plus any internal component along n fit to the nominal parameters exactly."""
    tr = identification_sets(robot).train
    res = KaneModel(robot).inverse_dynamics(tr.poses, tr.vel, tr.acc)
    lam = 50.0 * np.sin(np.arange(tr.n_samples) * 0.01)
    m = PhysicsModel.fit(robot, tr.poses, tr.vel, tr.acc, res.with_internal(lam))
    est = m.estimates()
    assert est["platform_mass"].identified
    assert est["platform_mass"].value == pytest.approx(robot.params.inertia.platform_mass,
                                                       rel=1e-9)
    assert est["friction_viscous"].value == pytest.approx(0.0, abs=1e-9)
    assert not est["link_mass"].identified  # not in the default set: held at its nominal
    assert np.isfinite(est["platform_mass"].std_error)


def test_physics_fit_names_unknown_parameters(robot):
    """An unknown parameter name is an IdentificationError listing the known ones."""
    tr = identification_sets(robot).train
    with pytest.raises(IdentificationError, match="platform_mass"):
        PhysicsModel.fit(robot, tr.poses, tr.vel, tr.acc, tr.forces, fit=("plattform_mass",))


def test_dynamic_models_reach_the_goal_noise_free(robot):
    """Noise-free, held out: the LPV T–S and the physics model are below 0.05 N per branch."""
    sets = identification_sets(robot)
    tr, te = sets.train, sets.test
    lpv = LPVFuzzyModel.fit(tr.poses, tr.vel, tr.acc, tr.forces)
    phys = PhysicsModel.fit(robot, tr.poses, tr.vel, tr.acc, tr.forces)
    for pred in (lpv.predict(te.poses, te.vel, te.acc),
                 phys.predict(te.poses, te.vel, te.acc)):
        rmse = np.sqrt(np.mean((pred - te.forces) ** 2, axis=0))
        assert rmse.max() < GOAL_RMSE_N


def test_loader_converts_header_units_and_derives_rates(robot, tmp_path):
    """Mm and deg in the header read as m and rad; SG rates match the trajectory's inside."""
    tr, F = _log(robot, tmp_path / "a.csv")
    m = load_measured_data(tmp_path / "a.csv", robot)
    k = m.filter["trimmed_each_end"]
    inner = slice(k, tr.t.size - k)
    np.testing.assert_allclose(m.poses, tr.pose[inner], atol=1e-6)
    np.testing.assert_allclose(m.vel, tr.vel[inner], atol=1e-4 * np.abs(tr.vel).max())
    # The 6.9 Hz smoother attenuates the fastest coordinate's acceleration by ~1 %.
    np.testing.assert_allclose(m.acc, tr.acc[inner], atol=SG_ACC_RTOL * np.abs(tr.acc).max())
    assert m.source == "forces" and not m.resampled and m.filter["delay_s"] == 0.0


@pytest.mark.parametrize(("cell", "text", "row", "column"), [
    ((5, 2), "nan", 5, "y[mm]"),
    ((7, 6), "abc", 7, "F1[N]"),
    ((9, 0), "0.0", 9, "t[s]"),
    ((0, 4), "alpha[m]", None, "alpha[m]"),
])
def test_loader_names_row_and_column(robot, tmp_path, cell, text, row, column):
    """NaN, text, non-monotone time and a wrong unit are errors with their row and column."""
    _log(robot, tmp_path / "b.csv", columns={cell: text})
    with pytest.raises(MeasuredDataError) as err:
        load_measured_data(tmp_path / "b.csv", robot)
    assert err.value.row == row and err.value.column == column


def test_loader_names_a_missing_column(robot, tmp_path):
    """A log without F6 (and no currents) names the first missing force column."""
    _log(robot, tmp_path / "c.csv", columns={(0, 11): "G6[N]"})
    with pytest.raises(MeasuredDataError, match="F1..F6 or the currents") as err:
        load_measured_data(tmp_path / "c.csv", robot)
    assert err.value.column == "i1"


def test_sensor_log_round_trip_recovers_the_pose_from_encoders(robot, tmp_path):
    """Encoders quantised at lead/2^17 give the pose back to well under a micrometre."""
    tr = reference_trajectory(robot)
    kane = KaneModel(robot)
    s, _, _ = kane.slider_motion(tr.pose, tr.vel, tr.acc)
    F = kane.inverse_dynamics(tr.pose, tr.vel, tr.acc).forces
    i = F / robot.params.motor.force_per_amp
    sig = measure(robot, tr.t, s, i, F, SensorModels(current_noise=0, load_cell_bias=0,
                                                     load_cell_noise=0))
    q = robot.params.motor.screw_lead / 2 ** 17
    np.testing.assert_allclose(sig["s"] / q, np.round(sig["s"] / q), atol=1e-6)
    write_log(tmp_path / "log.csv", sig)
    m = load_measured_data(tmp_path / "log.csv", robot)
    k = m.filter["trimmed_each_end"]
    assert m.position_source == "sliders"
    np.testing.assert_allclose(m.poses, tr.pose[k:-k], atol=1e-6)


def test_platform_mass_from_a_10s_log_at_default_noise(robot, tmp_path):
    """A 10 s closed-loop log on a 10 % heavier platform with friction gives its mass to 1 %."""
    tool = 0.1 * robot.params.inertia.platform_mass
    res = simulate(robot, SimulationSettings(duration=10.0, tool_mass=tool,
                                             friction_viscous=200.0, friction_coulomb=5.0))
    write_log(tmp_path / "run.csv", measure(robot, res.t, res.sliders, res.currents,
                                            res.forces_actual, SensorModels()))
    study = identify_from_data(robot, [tmp_path / "run.csv"])
    est = study.physics.estimates()
    assert est["platform_mass"].value == pytest.approx(
        robot.params.inertia.platform_mass + tool, rel=GOAL_MASS_RTOL)
    assert est["friction_viscous"].value == pytest.approx(200.0, rel=0.05)


def test_identify_data_cli_writes_nothing_on_a_bad_log(robot, tmp_path, capsys):
    """A schema error exits 2 and leaves no output folder behind."""
    _log(robot, tmp_path / "bad.csv", columns={(3, 1): "nan"})
    out = tmp_path / "out"
    assert main(["identify", "--data", str(tmp_path / "bad.csv"), "--out", str(out)]) == 2
    assert "row 3" in capsys.readouterr().err
    assert not out.exists()


def test_identify_data_cli_json_keys(robot, tmp_path, capsys):
    """Identify --data --test-data --json reports every model per set and the parameters."""
    from pusupu.description.trajectory import validation_trajectory

    _log(robot, tmp_path / "tr.csv")
    _log(robot, tmp_path / "te.csv", validation_trajectory(robot))
    assert main(["identify", "--data", str(tmp_path / "tr.csv"), "--test-data",
                 str(tmp_path / "te.csv"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d["rmse_N"]) == {"physics", "lpv", "ts", "affine", "static", "kane"}
    assert set(d["rmse_N"]["physics"]) == {"train", "test"}
    assert d["physics"]["parameters"]["platform_mass"]["std_error"] >= 0
    assert d["mean_rmse_N"]["physics"]["test"] < GOAL_RMSE_N


def test_excitation_phases_are_the_search_winner_and_beat_the_reference(robot):
    """The stored phases are the seeded search's winner; its cond beats the reference's."""
    from pusupu.description.trajectory import EXCITATION_PHASES, excitation_spec, reference_spec
    from pusupu.excitation import optimise_excitation, regressor_condition

    found = optimise_excitation(robot)
    np.testing.assert_allclose(found.spec.phases, EXCITATION_PHASES, rtol=0, atol=1e-12)
    assert regressor_condition(robot, excitation_spec(robot)) == pytest.approx(
        found.condition_number)
    assert found.condition_number < 0.8 * regressor_condition(robot, reference_spec(robot, 10.0))


def test_excitation_is_a_builtin_trajectory_inside_the_reference_box(robot):
    """'excitation' samples at rest at both ends and inside the reference's sweep."""
    from pusupu.description.trajectory import desired_trajectory, reference_spec

    tr = desired_trajectory(robot, "excitation")
    box = np.asarray(reference_spec(robot).amplitudes)
    assert np.all(np.abs(tr.pose - np.asarray(robot.home_pose)) <= box * (1 + 1e-12))
    np.testing.assert_allclose(tr.vel[0], 0.0, atol=1e-12)
    assert tr.t[-1] < 10.0


def test_rls_with_forgetting_tracks_a_plant_whose_platform_gets_heavier(robot, tmp_path):
    """Two 10 s logs, then a 10 % heavier platform: RLS (mu 0.998) ends each within 1.5 %."""
    from pusupu.physics_regressor import track_parameters

    m0 = robot.params.inertia.platform_mass
    parts = []
    for tool, seed in ((0.0, 0), (0.1 * m0, 1)):
        res = simulate(robot, SimulationSettings(duration=10.0, tool_mass=tool,
                                                 friction_viscous=200.0, friction_coulomb=5.0))
        write_log(tmp_path / f"d{seed}.csv", measure(robot, res.t, res.sliders, res.currents,
                                                     res.forces_actual,
                                                     SensorModels(seed=seed)))
        parts.append(load_measured_data(tmp_path / f"d{seed}.csv", robot))
    track = track_parameters(robot, *(np.concatenate([getattr(p, k) for p in parts])
                                      for k in ("poses", "vel", "acc", "forces")),
                             forgetting=0.998)
    i = track.names.index("platform_mass")
    n = parts[0].t.size
    assert track.theta[n - 1, i] == pytest.approx(m0, rel=RLS_MASS_RTOL)
    assert track.theta[-1, i] == pytest.approx(1.1 * m0, rel=RLS_MASS_RTOL)


# --------------------------------------------------------------------------- in the loop
def test_parameter_forces_of_the_nominal_parameters_are_kanes(robot):
    """The regressor's min-norm forces with the nominal parameters are Kane's u*."""
    from pusupu.physics_regressor import parameter_forces

    tr = reference_trajectory(robot)
    k = slice(0, None, 37)
    F = parameter_forces(robot, nominal_parameters(robot), tr.pose[k], tr.vel[k], tr.acc[k])
    ref = KaneModel(robot).inverse_dynamics(tr.pose[k], tr.vel[k], tr.acc[k]).forces
    np.testing.assert_allclose(F, ref, atol=ROUNDOFF_N)


def test_noise_floor_is_zero_for_ideal_sensors_and_the_filtered_noise_for_load_cells(robot):
    """Ideal sensors: floor 0; white load-cell noise: sigma x the smoother's gain x sqrt(5/6).

    The projection off n leaves 5 of 6 dimensions (pooled over the branches, to sampling error).
    """
    from scipy.signal import savgol_coeffs

    from pusupu.sensor_log import IDEAL_SENSORS, noise_floor

    tr = reference_trajectory(robot)
    kane = KaneModel(robot)
    s, _, _ = kane.slider_motion(tr.pose, tr.vel, tr.acc)
    F = kane.inverse_dynamics(tr.pose, tr.vel, tr.acc).forces
    i = F / robot.params.motor.force_per_amp

    def predict(p, v, a):
        return kane.inverse_dynamics(p, v, a).forces

    ideal = noise_floor(robot, tr.t, s, i, F, IDEAL_SENSORS, predict, 31, 3)
    np.testing.assert_allclose(ideal.floor, 0.0, atol=1e-12)
    sigma = 0.5
    white = noise_floor(robot, tr.t, s, i, F, SensorModels(encoder_counts=2 ** 52,
                                                           current_noise=0.0,
                                                           load_cell_bias=0.0,
                                                           load_cell_noise=sigma), predict, 31, 3)
    gain = float(np.sqrt(np.sum(savgol_coeffs(31, 3) ** 2)))  # the stated filter's
    expected = sigma * gain * np.sqrt(5.0 / 6.0)
    assert float(np.sqrt(np.mean(white.floor ** 2))) == pytest.approx(expected, rel=0.15)
    assert white.ratio == pytest.approx(float(white.rmse.mean() / white.floor.mean()))


def test_path_feedback_is_called_once_per_control_period(robot):
    """Both engines call the fuzzy-PI's feedback once per step, which PathFeedback counts on."""
    from pusupu.simulation.scenario import build_scenario
    from pusupu.studies.identification_loop import PathFeedback

    s = SimulationSettings(duration=0.2)
    sc = build_scenario(robot, s)
    kane = KaneModel(robot)
    t = np.arange(sc.n_steps + 1) * sc.dt
    from pusupu.description.trajectory_file import desired_path

    p, v, a = desired_path(robot, "reference").evaluate(t)
    for engine in ("python", "core"):
        fb = PathFeedback(lambda q, qd, qdd: kane.inverse_dynamics(q, qd, qdd).forces[:, 5],
                          p, v, a)
        simulate(robot, s, fb, engine=engine)
        assert fb.calls == sc.n_steps, engine


def test_in_loop_with_the_nominal_plant_and_kane_logs_is_the_nominal_loop(robot, tmp_path,
                                                                          capsys):
    """`identify --data (Kane log) --in-loop`, unchanged plant: physics feed-forward = nominal.

    The physics model of a Kane log is the nominal one, so its feed-forward run is the nominal
    run, which is force-PI's own run; the static model's run follows its own setpoint.
    """
    from pusupu.simulation import run_metrics

    _log(robot, tmp_path / "tr.csv")
    assert main(["identify", "--data", str(tmp_path / "tr.csv"), "--in-loop", "--tool-mass",
                 "0", "--friction-viscous", "0", "--friction-coulomb", "0", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    runs = d["in_loop"]["runs"]
    assert set(runs) == {"-", "data"}
    assert set(runs["data"]) == {"physics", "lpv", "ts", "affine"}
    assert set(runs["-"]["kane"]) == {"feedforward", "feedback"}
    nominal = runs["-"]["kane"]["feedforward"]
    own = run_metrics(simulate(robot, SimulationSettings(
        controller="force-pi", plant=d["in_loop"]["plants"]["loop"])))  # the loop's plant
    np.testing.assert_allclose(nominal["E_nominal_N"], own.E, rtol=1e-12)
    # On the unchanged plant the plant's forces are the nominal ones.
    np.testing.assert_allclose(nominal["E_plant_N"], nominal["E_nominal_N"], rtol=1e-9)
    phys = runs["data"]["physics"]["feedforward"]
    np.testing.assert_allclose(phys["E_plant_N"], nominal["E_plant_N"], atol=FILTER_BIAS_N)
    # The setpoint is the model's: the static model's run follows F(q, 0, 0), not Kane's.
    static = runs["-"]["static"]["feedforward"]
    assert static["E6_setpoint_N"] < static["E6_nominal_N"]
    assert d["rmse_N"]["physics"]["train"]  # the data study's own keys are kept


def test_identify_plant_options_need_in_loop(robot, tmp_path, capsys):
    """--tool-mass without --in-loop is a setting error naming both."""
    assert main(["identify", "--tool-mass", "3"]) == 2
    assert "--in-loop" in capsys.readouterr().err


def test_heavier_plant_identified_feedforward_lowers_branch6_E_and_noise_floor_goal(robot):
    """The issue's goals on a 10 % heavier plant with friction, from its 10 s reference log.

    The physics feed-forward lowers branch 6's E (against the plant's own forces) below the
    nominal Kane feed-forward's, and its held-out RMSE is within 1.2x the log's noise floor.
    """
    from pusupu.studies.identification_loop import (
        FLOOR_GOAL,
        TRAINING_RUNS,
        PlantMismatch,
        in_loop_study,
    )

    st = in_loop_study(robot, training=TRAINING_RUNS[:1], models=("kane", "physics"))
    ref = st.runs["reference"]["physics"]["feedforward"]
    assert ref.E_plant[5] < st.baseline().E_plant[5]
    assert st.goal() == {"reference": True}
    assert st.floors["reference"].ratio <= FLOOR_GOAL
    mass = st.identified["reference"].physics.estimates()["platform_mass"].value
    assert mass == pytest.approx(robot.params.inertia.platform_mass
                                 + PlantMismatch().tool(robot), rel=GOAL_MASS_RTOL)


def test_in_loop_runs_on_the_minimal_plant_conclude_as_on_the_pinocchio_plant(robot):
    """Same models, loop on each plant: the same goal, every score within PLANT_AGREEMENT."""
    from pusupu.studies.identification_loop import LOOP_PLANT, TRAINING_RUNS, in_loop_study

    fast = in_loop_study(robot, training=TRAINING_RUNS[:1], models=("kane", "physics"))
    assert (fast.loop_plant, fast.log_plant) == (LOOP_PLANT, "pinocchio") == ("minimal",
                                                                             "pinocchio")
    ref = in_loop_study(robot, identified=fast.identified, models=("kane", "physics"),
                        loop_plant="pinocchio")
    assert ref.log_plant is None and fast.to_dict()["plants"]["loop"] == "minimal"
    assert fast.goal() == ref.goal() == {"reference": True}
    for s, by_m in ref.runs.items():
        for m, by_r in by_m.items():
            for r, run in by_r.items():
                np.testing.assert_allclose(fast.runs[s][m][r].E_plant, run.E_plant,
                                           rtol=PLANT_AGREEMENT, err_msg=f"{s} {m} {r}")

