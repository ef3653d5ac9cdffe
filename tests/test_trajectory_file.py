"""Users' own trajectories (issue 16): files round-trip, paths are right, bad files are named.

Properties: a file written and read back is the same trajectory (exact floats); waypoints are
reached at rest and joined by the quintic; timed poses are interpolated through their samples,
at rest at both ends; every way a file can be wrong (unsorted times, NaN, outside the
workspace, too fast, ...) is a TrajectoryFileError that names the sample (and the legs); the
file drives simulate, compare, the sweep (keyed by its content) and the identification.
"""

from __future__ import annotations

import numpy as np
import pytest

from pusupu import SimulationSettings, simulate
from pusupu.cli import main
from pusupu.description.trajectory_file import (
    CHECK_DT,
    FileTrajectory,
    file_trajectory_data,
    load_trajectory,
    max_slider_speed,
    read_trajectory,
    save_trajectory,
)
from pusupu.errors import SettingError, TrajectoryFileError
from pusupu.force_data import identification_sets, with_trajectories
from pusupu.schema import SETTINGS
from pusupu.sweep import expand_points, parse_spec

#: Agreement of an interpolated path with its own samples [m, rad] (spline round-off).
PATH_ATOL = 1e-12


def _waypoints(robot, t=(0.0, 0.6, 1.2), dx=(0.0, 0.01, 0.0)):
    home = robot.home_pose
    poses = np.tile(home, (len(t), 1))
    poses[:, 0] += dx
    poses[:, 3] = [0.0, 0.01, 0.0][:len(t)]
    return FileTrajectory(name="moves", kind="waypoints", t=np.array(t), poses=poses)


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def _toml(t, x, **over):
    cols = {"t": t, "x": x, "y": [0.0] * len(t), "z": [-0.6] * len(t),
            "alpha": [0.0] * len(t), "beta": [0.0] * len(t), **over}
    return "\n".join(f"{k} = [{', '.join(repr(v) for v in vs)}]" for k, vs in cols.items())


@pytest.mark.parametrize("suffix", [".toml", ".csv"])
@pytest.mark.parametrize("kind", ["waypoints", "poses"])
def test_a_trajectory_file_round_trips(robot, tmp_path, suffix, kind):
    """Saving and loading gives the same name, kind, times and poses, bit for bit."""
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.uniform(0.2, 0.4, 6)) - 0.2
    t[0] = 0.0
    poses = robot.home_pose + rng.uniform(-1, 1, (6, 5)) * [0.005, 0.005, 0.005, 0.01, 0.01]
    tr = FileTrajectory(name='a "quoted" name', kind=kind, t=t, poses=poses)
    back = load_trajectory(save_trajectory(tr, tmp_path / f"path{suffix}"), robot)
    assert (back.name, back.kind) == (tr.name, tr.kind)
    assert np.array_equal(back.t, tr.t) and np.array_equal(back.poses, tr.poses)
    assert len(back.sha256) == 64


def test_waypoints_are_reached_at_rest_on_quintics(robot):
    """At each waypoint: its pose, zero rate and acceleration; halfway: the mean pose."""
    tr = _waypoints(robot)
    pose, vel, acc = tr.evaluate(tr.t)
    assert np.array_equal(pose, tr.poses)
    assert np.all(vel == 0.0) and np.all(acc == 0.0)
    mid = 0.5 * (tr.t[:-1] + tr.t[1:])
    pose, vel, _ = tr.evaluate(mid)
    assert np.allclose(pose, 0.5 * (tr.poses[:-1] + tr.poses[1:]), rtol=0, atol=PATH_ATOL)
    # quintic peak rate 15/8 of the mean rate
    assert np.allclose(vel, 1.875 * np.diff(tr.poses, axis=0) / np.diff(tr.t)[:, None])


def test_timed_poses_pass_through_their_samples_at_rest_at_the_ends(robot):
    """The spline meets every sample; the rate is zero at both ends and held after the end."""
    t = np.linspace(0.0, 2.0, 9)
    poses = np.tile(robot.home_pose, (9, 1))
    poses[:, 0] += 0.01 * np.sin(np.pi * t / 2.0) ** 2
    tr = FileTrajectory(name="s", kind="poses", t=t, poses=poses)
    pose, vel, acc = tr.evaluate(np.concatenate([t, [2.5]]))
    assert np.allclose(pose[:-1], poses, rtol=0, atol=PATH_ATOL)
    assert np.allclose(vel[[0, -2, -1]], 0.0, atol=PATH_ATOL)
    assert np.array_equal(pose[-1], pose[-2]) and np.all(acc[-1] == 0.0)  # held at rest
    # the rate is the derivative of the pose (central differences, 1e-6 s)
    h, tm = 1e-6, np.array([0.3, 1.1, 1.7])
    num = (tr.evaluate(tm + h)[0] - tr.evaluate(tm - h)[0]) / (2 * h)
    assert np.allclose(tr.evaluate(tm)[1], num, rtol=0, atol=1e-7)


BAD = {
    "unsorted times": (_toml([0.0, 1.0, 0.5], [0.0, 0.0, 0.0]), r"sample 2: t = 0.5 s is not "
                       r"after sample 1", 2),
    "repeated time": (_toml([0.0, 1.0, 1.0], [0.0, 0.0, 0.0]), "sample 2", 2),
    "NaN": (_toml([0.0, 1.0, 2.0], [0.0, float("nan"), 0.0]), r"sample 1: x is nan", 1),
    "not from 0": (_toml([0.5, 1.0], [0.0, 0.0]), "sample 0: t = 0.5 s", 0),
    "one sample": (_toml([0.0], [0.0]), "at least 2 samples", None),
    "out of the workspace": (_toml([0.0, 1.0, 2.0], [0.0, 0.3, 0.0]),
                             r"sample 1: .*(leg|slider)\(s\) \[", 1),
    "too fast": (_toml([0.0, 0.02], [0.0, 0.02]), r"between samples 0 and 1, at t = .* "
                 r"slider\(s\) \[.*\] at .* m/s, faster than the limit", 0),
}


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_trajectory_file_is_a_named_error(robot, tmp_path, case):
    """Each defect is a TrajectoryFileError naming the file and the sample (and legs)."""
    text, pattern, sample = BAD[case]
    path = _write(tmp_path / "bad.toml", text)
    with pytest.raises(TrajectoryFileError, match=pattern) as info:
        load_trajectory(path, robot)
    assert str(path) in str(info.value) and info.value.sample == sample
    if case in ("out of the workspace", "too fast"):
        assert info.value.legs and all(1 <= leg <= 6 for leg in info.value.legs)


def test_bad_csv_and_columns_are_named(tmp_path):
    """A missing or unknown column, a ragged row, a non-number, a bad suffix: each named."""
    cases = {
        "t,x,y,z,alpha\n0,0,0,-0.6,0\n": r"missing \['beta'\]",
        "t,x,y,z,alpha,beta,gamma\n0,0,0,-0.6,0,0,0\n": r"unknown \['gamma'\]",
        "t,x,y,z,alpha,beta\n0,0,0,-0.6,0,0\n1,0,0,-0.6\n": "sample 1: 4 values",
        "t,x,y,z,alpha,beta\n0,0,0,-0.6,0,0\n1,zero,0,-0.6,0,0\n": "sample 1: x = 'zero'",
    }
    for text, pattern in cases.items():
        with pytest.raises(TrajectoryFileError, match=pattern):
            read_trajectory(_write(tmp_path / "bad.csv", text))
    with pytest.raises(TrajectoryFileError, match=r"\.toml or \.csv"):
        read_trajectory(_write(tmp_path / "bad.txt", "t = [0]"))
    with pytest.raises(TrajectoryFileError, match="cannot read"):
        read_trajectory(tmp_path / "missing.toml")


def test_the_path_between_samples_is_checked(robot, tmp_path):
    """A path whose samples are fine but whose motion between them is too fast is refused."""
    limit = max_slider_speed(robot)
    tr = _waypoints(robot, t=(0.0, 0.03, 0.06), dx=(0.0, 0.01, 0.0))
    with pytest.raises(TrajectoryFileError, match="between samples 0 and 1") as info:
        load_trajectory(save_trajectory(tr, tmp_path / "fast.toml"), robot)
    assert 0.0 < info.value.time < 0.03 and limit == pytest.approx(0.5)
    assert CHECK_DT <= 1e-3


def test_a_file_drives_simulate_and_the_scales(robot, tmp_path):
    """A simulation runs a file's path for its duration; speed_scale 2 halves it."""
    path = save_trajectory(_waypoints(robot), tmp_path / "moves.csv")
    res = simulate(robot, SimulationSettings(controller="force-pi", trajectory=str(path)))
    assert res.completed and res.t[-1] == pytest.approx(1.2)
    fast = simulate(robot, SimulationSettings(controller="force-pi", trajectory=str(path),
                                              speed_scale=2.0))
    assert fast.t[-1] == pytest.approx(0.6)
    assert np.allclose(fast.pose_desired[-1], res.pose_desired[-1], rtol=0, atol=1e-15)


def test_the_setting_takes_names_or_files_only():
    """The trajectory setting accepts a shipped name or a .toml/.csv file, nothing else."""
    option = SETTINGS["trajectory"]
    assert option.check("hold") == "hold" and option.check("a/b.CSV") == "a/b.CSV"
    with pytest.raises(SettingError, match="trajectory"):
        option.check("circle")


def test_a_sweep_keys_a_file_by_its_content(robot, tmp_path):
    """A SPEC's file is relative to the SPEC; editing the file changes the point's key."""
    save_trajectory(_waypoints(robot), tmp_path / "moves.toml")
    spec = {"fixed": {"trajectory": "moves.toml", "controller": "force-pi"}}
    first = expand_points(parse_spec(spec, base_dir=tmp_path))[0]
    assert first.settings.trajectory == str(tmp_path / "moves.toml")
    again = expand_points(parse_spec(spec, base_dir=tmp_path))[0]
    assert again.key == first.key
    save_trajectory(_waypoints(robot, dx=(0.0, 0.008, 0.0)), tmp_path / "moves.toml")
    edited = expand_points(parse_spec(spec, base_dir=tmp_path))[0]
    assert edited.key != first.key
    shipped = expand_points(parse_spec({"fixed": {"controller": "force-pi"}}))[0]
    assert "trajectory_sha256" not in shipped.canonical()


def test_a_file_is_identification_data(robot, tmp_path):
    """A user's path joins the training or the test set as a part with its Kane forces."""
    path = save_trajectory(_waypoints(robot), tmp_path / "moves.toml")
    data = file_trajectory_data(load_trajectory(path, robot), robot)
    assert data.t.size == 240 and data.pose.shape == (240, 5)
    sets = identification_sets(robot)
    more = with_trajectories(sets, robot, train=[data], test=[data])
    assert more.train.n_samples == sets.train.n_samples + 240
    assert more.test.part("moves").forces.shape == (240, 6)
    assert more.validation is sets.validation


def test_the_command_line_takes_a_file(robot, tmp_path):
    """`view --trajectory FILE --html` animates a file; a bad file is exit 2, named."""
    path = save_trajectory(_waypoints(robot), tmp_path / "moves.toml")
    html = tmp_path / "moves.html"
    assert main(["view", "--trajectory", str(path), "--html", str(html), "--fps", "5"]) == 0
    assert html.stat().st_size > 0
    bad = _write(tmp_path / "bad.csv", "t,x,y,z,alpha,beta\n0,0,0,-0.6,0,0\n0,0,0,-0.6,0,0\n")
    assert main(["simulate", "--trajectory", str(bad), "--json"]) == 2
    assert main(["simulate", "--trajectory", "circle", "--json"]) == 2
