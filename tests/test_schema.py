"""One validation layer: each setting declared once; the settings, the CLI and the SPEC agree."""

from __future__ import annotations

import argparse
import dataclasses
import math
import re

import numpy as np
import pytest

from pusupu.cli import build_parser, main
from pusupu.errors import PusupuError, SettingError
from pusupu.options import CONTROLLERS, DELAY_INITIAL, FORCE_ENTRIES, TRAJECTORIES
from pusupu.schema import SETTINGS, Option
from pusupu.simulation import SimulationSettings, build_scenario, simulate
from pusupu.studies.comparison import compare_controllers
from pusupu.studies.smith import smith_study
from pusupu.sweep import SpecError, expand_points, parse_spec
from pusupu.sweep.spec import parameter_info

#: Python annotation of each Option kind, as `SimulationSettings` spells it.
ANNOTATIONS = {float: "float", int: "int", bool: "bool", str: "str", tuple: "tuple"}


def _subparser(name: str) -> argparse.ArgumentParser:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def _actions(name: str) -> dict[str, argparse.Action]:
    return {a.dest: a for a in _subparser(name)._actions}


def test_settings_fields_are_the_declarations():
    """SimulationSettings has exactly the declared fields, in order, with their defaults."""
    fields = dataclasses.fields(SimulationSettings)
    assert [f.name for f in fields] == list(SETTINGS)
    defaults = SimulationSettings()
    for f in fields:
        option = SETTINGS[f.name]
        assert f.metadata["option"] is option
        assert getattr(defaults, f.name) == option.default
        assert str(f.type).startswith(ANNOTATIONS[option.kind]), (f.name, f.type)
        assert ("None" in str(f.type)) == option.optional, f.name


def test_choice_domains_come_from_the_options_module():
    """The choice fields use the domains of pusupu.options (one list each)."""
    assert SETTINGS["controller"].choices == CONTROLLERS
    assert SETTINGS["trajectory"].choices == TRAJECTORIES
    assert SETTINGS["force_entry"].choices == FORCE_ENTRIES
    assert SETTINGS["delay_initial"].choices == DELAY_INITIAL


@pytest.mark.parametrize("command", ["simulate", "compare", "smith"])
def test_cli_options_are_the_declarations(command):
    """Each simulation option of a command has the declared default, choices and parser."""
    actions = _actions(command)
    # assembly_error is declared in metres; its command-line form is SIZE_MM[,SEED]
    # (pusupu.description.assembly.parse_assembly_error, tested with the option in
    # test_all_position_controllers.py).
    exposed = [n for n in SETTINGS if n in actions and n != "assembly_error"]
    assert {"dt", "duration", "trajectory", "force_entry", "speed_feedforward"} <= set(exposed)
    for name in exposed:
        option, action = SETTINGS[name], actions[name]
        assert action.option_strings == [option.cli_flag], name
        if option.kind is bool:
            assert action.default is False
            continue
        if not (command == "smith" and name == "delay"):  # the smith study's 0.2 s
            assert action.default == option.default, name
        # A pattern admits values beyond the choices (a trajectory file): the type checks them.
        assert tuple(action.choices or ()) == (() if option.pattern else option.choices), name
        assert action.type.__name__ == name
    parse = actions["trajectory"].type
    assert [parse(t) for t in TRAJECTORIES] == list(TRAJECTORIES)  # hold included
    assert parse("my path.csv") == "my path.csv"


def test_spec_parameters_are_the_declarations():
    """Every SPEC name of a setting reads its unit, help, bound and choices from SETTINGS."""
    infos = parameter_info()
    for name, option in SETTINGS.items():
        info = infos[name]
        assert (info.kind, info.unit, info.doc, info.minimum, info.strict, info.choices) == (
            option.kind, option.unit, option.help, option.minimum, option.strict,
            option.choices)
        assert info.target == "settings" and info.declaration() is option


#: (field, a value outside its domain, a word the message must contain).
BAD_VALUES = [
    ("dt", -1e-3, "> 0"), ("dt", 0.0, "> 0"), ("delay", -0.1, ">= 0"), ("seed", -1, ">= 0"),
    ("record_dt", 0.0, "> 0"), ("force_noise", -1.0, ">= 0"), ("max_force_n", 0.0, "> 0"),
    ("smith_gain_ratio", -1.0, "> 0"), ("controller", "lqr", "fuzzy-pi"),
    ("trajectory", "circle", "hold"), ("delay_initial", "ramp", "zero"),
    ("duration", -1.0, "> 0"), ("seed", 1.5, "integer"),
]


@pytest.mark.parametrize(("name", "value", "word"), BAD_VALUES)
def test_one_rule_in_the_settings_the_cli_and_the_spec(name, value, word):
    """A value outside a field's domain is refused alike by the settings, CLI and SPEC."""
    with pytest.raises(SettingError) as info:
        SimulationSettings(**{name: value})
    assert info.value.field == name and word in str(info.value)
    with pytest.raises(SpecError, match=rf"\[fixed\] {name}: .*{word}"):
        expand_points(parse_spec({"fixed": {name: value}}))
    flag = SETTINGS[name].cli_flag
    if flag in _subparser("simulate")._option_string_actions:
        with pytest.raises(SystemExit) as exit_info:
            build_parser().parse_args(["simulate", flag, str(value)])
        assert exit_info.value.code == 2


#: Values of the wrong type for a number, a bool, a string and a tuple field.
WRONG_TYPES = [("dt", "0.001"), ("dt", None), ("dt", True), ("dt", [1e-3]), ("dt", math.nan),
               ("dt", math.inf), ("seed", "1"), ("seed", 2.5), ("seed", np.float64(0.5)),
               ("smith", "yes"), ("smith", 1), ("smith", None), ("controller", None),
               ("controller", 3), ("excitation6", 1.0), ("excitation6", (0.1,)),
               ("excitation6", ("a", 1.0)), ("excitation6", (math.nan, 1.0)),
               ("duration", "7"), ("max_current_a", 10**400)]


@pytest.mark.parametrize(("name", "value"), WRONG_TYPES)
def test_wrong_type_is_a_named_setting_error(name, value):
    """A field of the wrong type raises SettingError naming the field, not TypeError."""
    with pytest.raises(SettingError) as info:
        SimulationSettings(**{name: value})
    assert info.value.field.startswith(name) and str(info.value).startswith(name)


def test_values_take_their_canonical_type():
    """Admissible values of NumPy or int types become float/int/tuple (JSON-ready)."""
    s = SimulationSettings(dt=np.float64(1e-3), record_dt=1e-2, seed=np.int64(3),
                           excitation6=[np.float32(0.5), 2], smith=np.bool_(False))
    assert type(s.dt) is float and type(s.seed) is int and s.excitation6 == (0.5, 2.0)
    assert type(s.smith) is bool and all(type(x) is float for x in s.excitation6)


@pytest.mark.parametrize("bad", ["x", {"dt": 1e-3}, 3, SimulationSettings])
def test_settings_object_of_the_wrong_type_is_named(robot, bad):
    """simulate(), build_scenario() and the studies name a non-SimulationSettings argument."""
    with pytest.raises(SettingError, match="settings: expected a SimulationSettings"):
        simulate(robot, settings=bad)
    with pytest.raises(SettingError, match="settings: expected a SimulationSettings"):
        build_scenario(robot, bad)
    with pytest.raises(SettingError, match="base: expected a SimulationSettings"):
        compare_controllers(robot, bad)
    with pytest.raises(SettingError, match="base: expected a SimulationSettings"):
        smith_study(robot, base=bad)


def test_robot_of_the_wrong_type_is_named():
    """A robot argument that is not a Robot is named before any work."""
    with pytest.raises(PusupuError, match="robot: expected a pusupu Robot"):
        build_scenario("robot.toml", SimulationSettings(duration=0.1))


def test_from_dict_names_missing_and_unknown_keys():
    """Settings from a dict must have every field and no other, all named."""
    data = SimulationSettings().to_dict()
    assert SimulationSettings.from_dict(data) == SimulationSettings()
    data.pop("dt")
    data["gain"] = 1.0
    with pytest.raises(SettingError, match=r"missing \['dt'\]; unknown \['gain'\]"):
        SimulationSettings.from_dict(data)


#: (argv, the option the message must name): one CLI number per row, each out of its domain.
BAD_ARGUMENTS = [
    (["simulate", "--dt", "-1"], "--dt"), (["simulate", "--duration", "nan"], "--duration"),
    (["simulate", "--delay", "x"], "--delay"), (["check", "--samples", "0"], "--samples"),
    (["check", "--seed", "-3"], "--seed"), (["check", "--samples", "2.5"], "--samples"),
    (["identify", "--partitions", "a,b"], "--partitions"),
    (["identify", "--partitions", "1"], "--partitions"),
    (["identify", "--partitions", "3,,3"], "--partitions"), (["view", "--fps", "0"], "--fps"),
    (["view", "--time-scale", "-2"], "--time-scale"),
    (["sweep", "s.toml", "--workers", "0"], "--workers"),
    (["sweep", "s.toml", "--scheduler", "localhost"], "--scheduler"),
    (["sweep", "s.toml", "--scheduler", "tcp://h:99999"], "--scheduler"),
    (["bench", "--only", "dynamics,nope"], "--only"),
    (["workspace", "--cells", "1000"], "--cells"), (["workspace", "--accel", "inf"], "--accel"),
    (["workspace", "--max-joint-angle", "200"], "--max-joint-angle"),
]


@pytest.mark.parametrize(("argv", "flag"), BAD_ARGUMENTS)
def test_cli_numbers_are_parsed_into_named_errors(capsys, argv, flag):
    """A bad number or list on the command line exits 2 with one line naming the option."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert re.search(rf"argument {flag}: (item \d+ of '.*': )?expected", err), err
    assert "Traceback" not in err


def test_partitions_need_one_or_five_counts(capsys):
    """`--partitions 3,3` (neither one count nor five) is a named error, not a traceback."""
    assert main(["identify", "--partitions", "3,3"]) == 2
    assert "--partitions: expected one count or five" in capsys.readouterr().err


def test_option_parse_quotes_what_was_typed():
    """A parsed number that fails its domain quotes the text typed, and the domain."""
    opt = Option("gain", float, unit="N/A", minimum=0.0, strict=True)
    with pytest.raises(SettingError, match=r"gain: expected a number > 0 \[N/A\], got '-0'"):
        opt.parse("-0")
    assert opt.parse("2.5") == 2.5
    assert Option("k", int, minimum=2).parse_list("2, 3,4") == (2, 3, 4)
