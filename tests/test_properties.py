"""Property-based tests (hypothesis): every input either works or raises a named PusupuError.

Parameters (robot TOML files and their dicts), settings, trajectories and input files (result
.npz, sweep point files, SPEC files) are drawn at random, around the valid ones and far from
them. The property is the same each time: the call returns something without NaN, or raises a
:class:`~pusupu.errors.PusupuError` subclass whose message names the field at fault; never
another exception. Derandomized (the same examples on every run), no example database, bounded
example counts and short runs, so that the file takes well under a minute.
"""

from __future__ import annotations

import copy
import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pusupu.description.params import default_parameter_file, load_params, params_from_dict
from pusupu.description.robot import Robot
from pusupu.description.trajectory import TrajectorySpec, desired_trajectory
from pusupu.errors import DivergenceError, ParameterError, PusupuError, SettingError
from pusupu.io import dumps, loads
from pusupu.options import ALL_POSITION_CONTROLLERS
from pusupu.schema import SETTINGS
from pusupu.simulation import SimulationResult, SimulationSettings, run_metrics, simulate
from pusupu.sweep import PointResult, PointStore, expand_points, load_spec, parse_spec
from pusupu.sweep.spec import SpecError
from pusupu.sweep.store import CorruptPointError
from pusupu.visualization import load_result

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Examples per property: enough to hit each field several times, few enough to stay fast.
#: PUSUPU_PROPERTY_EXAMPLES=2000 searches deeper (and PUSUPU_PROPERTY_SEED=n elsewhere).
EXAMPLES = int(os.environ.get("PUSUPU_PROPERTY_EXAMPLES", "60"))
FEW = max(12, EXAMPLES // 5)  # properties that run a simulation
_SEED = os.environ.get("PUSUPU_PROPERTY_SEED")

PROPERTY = settings(max_examples=EXAMPLES, deadline=None, derandomize=_SEED is None,
                    database=None, suppress_health_check=[HealthCheck.too_slow])
SIMULATION = settings(PROPERTY, max_examples=FEW)

SHIPPED = tomllib.loads(default_parameter_file().read_text(encoding="utf-8"))
_SHIPPED_BYTES = default_parameter_file().read_bytes()
FIELDS = [(sec, name) for sec, table in SHIPPED.items() for name in table]

#: Scalars of every TOML type (and numbers far outside any domain).
scalars = st.one_of(
    st.booleans(), st.integers(min_value=-2**63, max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6),
    st.sampled_from([0, -1, 1e-300, 1e300, 0.5, 2, "nan", ""]))
#: Any TOML value: scalars, lists and small tables of them.
toml_values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=7), st.dictionaries(st.text(min_size=1, max_size=5), inner,
                                                 max_size=3)), max_leaves=8)


def _toml_value(v: Any) -> str:
    if v is None:  # TOML has no null
        return '"null"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string is a JSON string
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"


def to_toml(data: dict[str, Any]) -> str:
    """TOML text of a two-level dict (tables of key = value), enough for these documents."""
    lines = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in data.items()
             if not isinstance(v, dict)]
    for name, table in data.items():
        if isinstance(table, dict):
            lines.append(f"[{json.dumps(name)}]")
            lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _tmp(data: bytes, suffix: str) -> Path:
    f = tempfile.NamedTemporaryFile(suffix=suffix, delete=False)
    f.write(data)
    f.close()
    return Path(f.name)


def _numbers(obj: Any):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _numbers(v)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            yield from _numbers(v)
    elif isinstance(obj, float):
        yield obj


def _finite_params(params) -> None:
    import dataclasses

    for section in (params.geometry, params.inertia, params.motor, params.controller):
        for x in _numbers(dataclasses.asdict(section)):
            assert math.isfinite(x)


# --------------------------------------------------------------------------- parameters
@st.composite
def mutated_params(draw) -> tuple[dict, str]:
    """The shipped parameters with one field deleted, replaced, or one unknown field added."""
    data = copy.deepcopy(SHIPPED)
    section, name = draw(st.sampled_from(FIELDS))
    op = draw(st.sampled_from(["replace", "replace", "delete", "extra", "section"]))
    if op == "replace":
        data[section][name] = draw(toml_values)
    elif op == "delete":
        del data[section][name]
    elif op == "extra":
        data[section][draw(st.text(min_size=1, max_size=8))] = draw(toml_values)
        return data, section
    else:
        data[section] = draw(toml_values.filter(lambda v: not isinstance(v, dict)))
        return data, section
    return data, f"{section}.{name}"


@PROPERTY
@given(mutated_params())
def test_parameter_fields_work_or_name_the_field(case):
    """A parameter table with one bad, missing or extra field is refused naming it, or works."""
    data, where = case
    try:
        params = params_from_dict(data, "robot.toml")
    except ParameterError as exc:
        section = where.split(".")[0]
        assert section in str(exc), (where, str(exc))
        assert exc.field is None or exc.field.split(".")[0] == section, (where, str(exc))
        return
    _finite_params(params)
    try:
        Robot.from_params(params)
    except PusupuError:
        pass


@PROPERTY
@given(mutated_params())
def test_parameter_files_work_or_name_the_field(case):
    """The same tables written as TOML files: loaded, or a ParameterError naming the field."""
    data, where = case
    path = _tmp(to_toml(data).encode("utf-8"), ".toml")
    try:
        params = load_params(path)
    except ParameterError as exc:
        assert str(path) in str(exc)
        return
    finally:
        path.unlink()
    _finite_params(params)


@PROPERTY
@given(st.one_of(st.binary(max_size=200),
                 st.tuples(st.integers(0, 3000), st.binary(min_size=1, max_size=8)).map(
                     lambda c: _SHIPPED_BYTES[:c[0]] + c[1] + _SHIPPED_BYTES[c[0]:])))
def test_parameter_file_bytes_never_raise_another_exception(raw):
    """Any bytes (binary, non-UTF-8, the shipped file with bytes spliced in): named or loaded."""
    path = _tmp(raw, ".toml")
    try:
        _finite_params(load_params(path))
    except ParameterError as exc:
        assert str(path) in str(exc)
    finally:
        path.unlink()



# --------------------------------------------------------------------------- settings
anything = st.one_of(st.none(), scalars, st.lists(scalars, max_size=3),
                     st.tuples(st.floats(), st.floats()),
                     st.sampled_from(["fuzzy-pi", "force-pi", "hold", "zero", "current"]),
                     st.sampled_from([np.float64(1e-3), np.int64(2), np.bool_(True)]))


@PROPERTY
@given(st.dictionaries(st.sampled_from(list(SETTINGS)), anything, max_size=4))
def test_settings_work_or_name_the_field(kwargs):
    """Any values for any fields: valid settings (each field in its domain), or a named error."""
    try:
        s = SimulationSettings(**kwargs)
    except SettingError as exc:
        field = exc.field.split("[")[0]
        assert field in SETTINGS and str(exc).startswith(exc.field)
        return
    for name, option in SETTINGS.items():
        assert option.check(getattr(s, name)) == getattr(s, name)
    assert all(math.isfinite(x) for x in _numbers(s.to_dict()))
    assert loads(dumps(s.to_dict())) == json.loads(json.dumps(s.to_dict()))


@st.composite
def short_settings(draw) -> SimulationSettings:
    """Valid settings of a short run (10-50 ms), every option drawn inside its domain.

    The all-position controllers have no branch-6 force command: its options stay off there.
    """
    dt = draw(st.sampled_from([5e-4, 1e-3, 2e-3]))
    controller = draw(st.sampled_from(SETTINGS["controller"].choices))
    hybrid = controller not in ALL_POSITION_CONTROLLERS
    delay = draw(st.sampled_from([0.0, 0.0, 0.004, 0.02])) if hybrid else 0.0
    preview = hybrid and draw(st.booleans())
    smith = delay > 0 and draw(st.booleans())
    return SimulationSettings(
        controller=controller, dt=dt,
        trajectory=draw(st.sampled_from(SETTINGS["trajectory"].choices)),
        duration=draw(st.floats(0.01, 0.05)), record_dt=dt * draw(st.integers(1, 5)),
        force_entry=draw(st.sampled_from(SETTINGS["force_entry"].choices)), delay=delay,
        delay_initial=draw(st.sampled_from(SETTINGS["delay_initial"].choices)),
        smith=smith, delay_preview=preview,
        delay_channel=draw(st.sampled_from(SETTINGS["delay_channel"].choices))
        if delay > 0 and not preview else "command",  # a preview needs a delayed command
        smith_filter=draw(st.sampled_from([0.0, 0.01])) if smith else 0.0,
        smith_delay_ratio=draw(st.floats(0.5, 1.5)), smith_gain_ratio=draw(st.floats(0.5, 1.5)),
        force_noise=draw(st.sampled_from([0.0, 2.0])), seed=draw(st.integers(0, 2**32)),
        excitation6=draw(st.none() | st.tuples(st.floats(0, 0.05), st.floats(-50, 50)))
        if hybrid else None,
        speed_feedforward=draw(st.booleans()),
        inertia_feedforward=hybrid and draw(st.booleans()),
        max_force_n=draw(st.sampled_from([2e4, 150.0])), saturation=draw(st.booleans()),
        compliance=draw(st.booleans()),
        assembly_error=draw(st.none() | st.tuples(st.sampled_from([1e-5, 1e-4]),
                                                  st.integers(0, 3))))


@SIMULATION
@given(short_settings())
def test_short_runs_finish_with_finite_metrics_or_diverge_by_name(robot, s):
    """A short run of any valid settings gives finite metrics, or a DivergenceError."""
    try:
        res = simulate(robot, s)
    except DivergenceError as exc:
        assert exc.quantity and math.isfinite(exc.time)
        return
    m = run_metrics(res).to_dict()
    m.pop("realtime_factor")  # inf if the wall time rounds to 0
    assert all(math.isfinite(x) for x in _numbers(m))


# --------------------------------------------------------------------------- trajectories
five = st.one_of(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0,
                          max_size=7),
                 st.lists(st.floats(-1, 1), min_size=5, max_size=5), st.text(max_size=5),
                 st.none(), st.lists(st.text(max_size=2), min_size=5, max_size=5))


@PROPERTY
@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=3),
                 st.none(), st.booleans()), five, five, five, five)
def test_trajectory_specs_work_or_name_the_field(duration, centre, amplitudes, cycles, phases):
    """A trajectory spec of any field values: a spec of finite numbers, or a named error."""
    try:
        spec = TrajectorySpec("t", duration, centre, amplitudes, cycles, phases)
    except SettingError as exc:
        assert exc.field.startswith("TrajectorySpec.")
        return
    pose, vel, acc = spec.evaluate(np.linspace(0.0, spec.duration, 5))
    assert np.isfinite(pose).all() and np.isfinite(vel).all() and np.isfinite(acc).all()


@PROPERTY
@given(st.one_of(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=6),
                 st.floats(allow_nan=True), st.text(max_size=3),
                 st.lists(st.lists(st.floats(0, 7), min_size=2, max_size=2), max_size=3)))
def test_trajectory_times_work_or_are_named(robot, t):
    """evaluate() at any times: finite (len(t), 5) arrays, or an InputError naming t."""
    spec = desired_trajectory(robot, "reference", n_samples=2).spec
    try:
        pose, vel, acc = spec.evaluate(t)
    except PusupuError as exc:
        assert str(exc).startswith("t:")
        return
    assert pose.shape == vel.shape == acc.shape == (np.atleast_1d(t).shape[0], 5)
    assert np.isfinite(pose).all() and np.isfinite(vel).all() and np.isfinite(acc).all()


@PROPERTY
@given(st.sampled_from(["reference", "validation", "hold", "circle"]),
       st.one_of(st.integers(-3, 3000), st.floats(allow_nan=True), st.text(max_size=2)),
       st.one_of(st.floats(-1, 20), st.just(math.nan), st.integers(-1, 10)))
def test_desired_trajectories_work_or_name_the_argument(robot, name, n_samples, duration):
    """A desired trajectory of any name, count and length: sampled, or a named error."""
    try:
        tr = desired_trajectory(robot, name, n_samples, duration)
    except PusupuError as exc:
        assert any(w in str(exc) for w in ("trajectory", "n_samples", "duration",
                                           "TrajectorySpec")), str(exc)
        return
    assert tr.pose.shape == (n_samples, 5)
    assert np.isfinite(tr.pose).all() and np.isfinite(tr.vel).all() and np.isfinite(tr.acc).all()


# --------------------------------------------------------------------------- result files
@pytest.fixture(scope="module")
def saved_result(robot, tmp_path_factory):
    res = simulate(robot, SimulationSettings(controller="force-pi", duration=0.05))
    path = res.save(tmp_path_factory.mktemp("props") / "r.npz")
    with np.load(path, allow_pickle=False) as z:
        return {k: np.array(z[k]) for k in z.files}


@st.composite
def mutated_result(draw, base: dict) -> tuple[dict, str]:
    """A result file's entries with one settings key, meta entry or array changed."""
    arrays = dict(base)
    meta = json.loads(str(arrays["meta"]))
    where = draw(st.sampled_from(["settings", "settings", "meta", "array"]))
    if where == "settings":
        key = draw(st.sampled_from([*SETTINGS, "unknown_gain"]))
        op = draw(st.sampled_from(["delete", "replace", "add"]))
        if op == "delete":
            meta["settings"].pop(key, None)
        else:
            meta["settings"][key] = draw(st.one_of(st.none(), scalars,
                                                   st.lists(scalars, max_size=3)))
        label = key
    elif where == "meta":
        label = draw(st.sampled_from(["robot_fingerprint", "wall_s", "completed", "error",
                                      "feedback_clamped_steps", "settings"]))
        if draw(st.booleans()):
            meta.pop(label)
        else:
            meta[label] = draw(st.one_of(st.none(), scalars, st.lists(scalars, max_size=2)))
    else:
        label = draw(st.sampled_from(["t", "pose_actual", "forces_actual", "sliders",
                                      "closure_residual", "currents"]))
        a = arrays[label]
        arrays[label] = draw(st.sampled_from([a[:-1], a.reshape(-1), a.astype(str),
                                              a[..., None], np.zeros((0,) + a.shape[1:])]))
        if draw(st.booleans()):
            del arrays[label]
    arrays["meta"] = np.array(json.dumps(meta))
    return arrays, label


def _save_npz(arrays: dict) -> Path:
    f = tempfile.NamedTemporaryFile(suffix=".npz", delete=False)
    f.close()
    np.savez(f.name, **arrays)
    return Path(f.name)


@PROPERTY
@given(st.data())
def test_result_files_load_or_name_the_field(robot, saved_result, data):
    """A result .npz with extra, missing or wrong settings keys or arrays: named, or loaded."""
    arrays, label = data.draw(mutated_result(saved_result))
    path = _save_npz(arrays)
    try:
        try:
            res = SimulationResult.load(path)
        except PusupuError as exc:
            assert str(path) in str(exc) and label in str(exc), (label, str(exc))
        else:
            assert np.isfinite(res.t).all() and res.settings == SimulationSettings.from_dict(
                res.settings.to_dict())
        try:
            series = load_result(path, robot, check_manifest=False)
        except PusupuError:
            pass
        else:
            assert np.isfinite(series.pose).all()
    finally:
        path.unlink()


@PROPERTY
@given(st.integers(0, 6000), st.binary(max_size=16))
def test_damaged_result_bytes_are_named(saved_result, cut, junk):
    """A result file truncated or with bytes spliced in: an InputError naming the file."""
    good = _save_npz(saved_result)
    raw = good.read_bytes()
    good.unlink()
    path = _tmp(raw[:cut] + junk + raw[cut + len(junk):] if junk else raw[:cut], ".npz")
    try:
        SimulationResult.load(path)
    except PusupuError as exc:
        assert str(path) in str(exc)
    finally:
        path.unlink()


# --------------------------------------------------------------------------- sweep files
GOOD_POINT = PointResult(key="k" * 64, metrics={"E6": 1.5, "peak_internal_force": 0.2},
                         wall_s=0.1, sim_wall_s=0.05, pid=7).to_json()
json_values = st.recursive(st.one_of(st.none(), scalars.filter(
    lambda x: not (isinstance(x, float) and not math.isfinite(x)))),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner,
                                                                 max_size=3), max_leaves=6)


@PROPERTY
@given(st.one_of(
    st.tuples(st.sampled_from(sorted(GOOD_POINT)), json_values).map(
        lambda kv: json.dumps({**GOOD_POINT, kv[0]: kv[1]}).encode()),
    st.sampled_from(sorted(GOOD_POINT)).map(
        lambda k: json.dumps({x: v for x, v in GOOD_POINT.items() if x != k}).encode()),
    st.binary(max_size=64), json_values.map(lambda v: json.dumps(v).encode())))
def test_point_files_load_or_are_named_corrupt(raw):
    """A point file with a field missing, of the wrong type, or not JSON: CorruptPointError."""
    with tempfile.TemporaryDirectory() as d:
        store = PointStore(Path(d))
        store.path("k" * 64).write_bytes(raw)
        try:
            res = store.get("k" * 64)
        except CorruptPointError as exc:
            assert str(exc).startswith(str(store.path("k" * 64)))
            return
        assert res is not None and res.key == "k" * 64
        assert all(isinstance(v, float) for v in res.metrics.values())


spec_tables = st.fixed_dictionaries({}, optional={
    "sweep": st.one_of(
        st.dictionaries(st.sampled_from(["name", "controller", "metrics", "samples", "seed",
                                         "format", "out", "evaluate", "bogus"]), json_values,
                        max_size=3),
        st.fixed_dictionaries({"evaluate": st.just("workspace")})),
    "fixed": st.dictionaries(st.sampled_from([*SETTINGS, "link_mass_scale", "ts_partition",
                                              "nope", "link_length", "cells", "accel"]),
                             json_values, max_size=3),
    "parameters": st.dictionaries(
        st.sampled_from(["delay", "dt", "controller", "force_kp", "ts_partition", "nope",
                         "rail_radius", "rail_offset_deg", "cells"]),
        st.one_of(json_values, st.fixed_dictionaries({}, optional={
            "values": st.lists(json_values, max_size=3), "start": json_values,
            "stop": json_values, "num": st.integers(-2, 4), "distribution": st.sampled_from(
                ["uniform", "normal", "cauchy"]), "low": json_values, "high": json_values,
            "mean": json_values, "std": json_values})), max_size=2),
    "plot": st.one_of(json_values, st.fixed_dictionaries({}, optional={
        "metric": st.sampled_from(["E6", "E", "nope"]), "x": st.sampled_from(["delay", "dt"]),
        "y": json_values})),
    "extra": json_values,
})


@PROPERTY
@given(spec_tables)
def test_spec_documents_work_or_name_the_key(doc):
    """A SPEC of any tables and values: its points, or a SpecError (an InputError) naming a key."""
    try:
        points = expand_points(parse_spec(doc, source="S.toml"))
    except SpecError as exc:
        assert str(exc).startswith("S.toml: ") and exc.key
        return
    assert points and all(p.key for p in points)


@PROPERTY
@given(st.one_of(st.binary(max_size=120), spec_tables.map(
    lambda d: to_toml(d).encode("utf-8")).filter(lambda b: len(b) < 4000)))
def test_spec_files_work_or_name_the_file(raw):
    """A SPEC file of any bytes (binary, non-UTF-8, random TOML): loaded, or a named SpecError."""
    path = _tmp(raw, ".toml")
    try:
        spec = load_spec(path)
        expand_points(spec)
    except SpecError as exc:
        assert str(exc).startswith(str(path))
    finally:
        path.unlink()
