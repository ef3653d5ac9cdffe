"""Declared options: each setting's type, unit, domain and help, stated once.

:class:`Option` is the declaration; :data:`SETTINGS` declares every field of
:class:`~pusupu.simulation.SimulationSettings`. The settings object checks its fields with
these declarations, the command line builds its options from them (and parses its numbers with
:meth:`Option.parse`), and the sweep SPEC reads their units, domains and help. A leaf module (no
heavy imports), so that ``pusupu --help`` can read it.

A check either returns the value in its canonical Python type (``float`` for a real, ``int``,
``bool``, ``str``, ``tuple``) or raises :class:`~pusupu.errors.SettingError` naming the field;
it never lets NaN, inf, a string for a number, or a bool for a number through.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import SettingError
from .options import (
    CONTROLLERS,
    DELAY_CHANNELS,
    DELAY_INITIAL,
    FORCE_ENTRIES,
    PLANTS,
    READINGS,
    TRAJECTORIES,
    TRAJECTORY_FILE_PATTERN,
)

#: Largest integer an integer option accepts (int64: table columns, the compiled core).
MAX_INT = 2**63 - 1
_KINDS = (float, int, bool, str, tuple)
_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")


def _got(value: object) -> str:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({type(value).__name__})"


@dataclass(frozen=True)
class Option:
    """One declared setting: its type, default, unit, domain and a line of help.

    Attributes:
        name: The setting's name (a field name, or a command-line option's).
        kind: Value type: ``float`` (any real number), ``int``, ``bool``, ``str`` or ``tuple``.
        default: Default value.
        unit: Unit of the value, e.g. ``"s"`` (``"-"`` when dimensionless or not a number).
        help: One line for users (the command-line help and the SPEC documentation).
        minimum: Smallest admissible number, or ``None``.
        strict: Whether ``minimum`` itself is excluded.
        maximum: Largest admissible number, or ``None``.
        maximum_strict: Whether ``maximum`` itself is excluded.
        choices: The admissible strings (``str`` only), or ``()`` for any. With a ``pattern``
            too, a string is admissible when it is one of the choices *or* matches the pattern
            (e.g. a trajectory: a name, or a file).
        optional: Whether ``None`` is admissible.
        elements: For ``tuple``: one declaration per element (the tuple's length).
        flag: Command-line flag, e.g. ``"--speed-ff"`` ("" derives ``--name-with-dashes``).
        pattern: For ``str``: a regular expression the whole value must match ("" for any; an
            alternative to ``choices`` when both are given).
        example: For ``pattern``: an admissible value, quoted in errors.
    """

    name: str
    kind: type
    default: Any = None
    unit: str = "-"
    help: str = ""
    minimum: float | None = None
    strict: bool = False
    maximum: float | None = None
    maximum_strict: bool = False
    choices: tuple[str, ...] = ()
    optional: bool = False
    elements: tuple[Option, ...] = ()
    flag: str = ""
    pattern: str = ""
    example: str = ""

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise TypeError(f"Option {self.name}: kind must be one of {_KINDS}")

    @property
    def cli_flag(self) -> str:
        """The command-line flag of this option."""
        return self.flag or "--" + self.name.replace("_", "-")

    def domain(self) -> str:
        """The admissible values in words, e.g. ``"a number > 0 s"``."""
        if self.kind is bool:
            text = "true or false"
        elif self.kind is str and self.pattern and self.choices:
            text = f"one of {list(self.choices)} or {self.example}"
        elif self.kind is str and self.pattern:
            text = f"{self.help} such as {self.example!r}"
        elif self.kind is str:
            text = f"one of {list(self.choices)}" if self.choices else "a string"
        elif self.kind is tuple:
            parts = ", ".join(e.domain() for e in self.elements)
            text = f"a list of {len(self.elements)} ({parts})"
        else:
            text = "an integer" if self.kind is int else "a number"
            bounds = []
            if self.minimum is not None:
                bounds.append(f"{'>' if self.strict else '>='} {self.minimum:g}")
            if self.maximum is not None:
                bounds.append(f"{'<' if self.maximum_strict else '<='} {self.maximum:g}")
            if bounds:
                text += " " + " and ".join(bounds)
            if self.unit != "-":
                text += f" [{self.unit}]"
        return text + (" or none" if self.optional else "")

    def _fail(self, value: object, why: str = "") -> SettingError:
        return SettingError(self.name, f"expected {why or self.domain()}, got {_got(value)}")

    def check(self, value: Any) -> Any:
        """``value`` in this option's canonical type, checked against its domain.

        Raises:
            SettingError: Wrong type or outside the domain; the message names the option and
                says what is expected.
        """
        if value is None:
            if self.optional:
                return None
            raise self._fail(value)
        if self.kind is bool:
            if not isinstance(value, (bool, np.bool_)):
                raise self._fail(value)
            return bool(value)
        if self.kind is str:
            if not isinstance(value, str):
                raise self._fail(value)
            if self.choices and value in self.choices:
                return value
            if self.choices and not self.pattern:
                raise self._fail(value)
            if self.pattern and re.fullmatch(self.pattern, value) is None:
                raise self._fail(value)
            return value
        if self.kind is tuple:
            return self._check_tuple(value)
        return self._check_number(value)

    def _check_tuple(self, value: Any) -> tuple:
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
            raise self._fail(value)
        items = list(value)
        if len(items) != len(self.elements):
            raise self._fail(value)
        out = []
        for i, (element, item) in enumerate(zip(self.elements, items, strict=True)):
            try:
                out.append(element.check(item))
            except SettingError as exc:
                raise SettingError(f"{self.name}[{i}] ({element.name})", exc.reason) from None
        return tuple(out)

    def _check_number(self, value: Any) -> float | int:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            raise self._fail(value, "an integer" if self.kind is int else "a number")
        try:
            x = float(value)
        except (OverflowError, ValueError):
            raise self._fail(value, "a finite number") from None
        if not math.isfinite(x):
            raise self._fail(value, "a finite number")
        if self.kind is int:
            if x != int(x) or not isinstance(value, numbers.Integral) and abs(x) > 2**53:
                raise self._fail(value, "an integer")
            number: float | int = int(value)  # type: ignore[call-overload]
        else:
            number = x
        if self.minimum is not None and (number < self.minimum or (self.strict and
                                                                   number == self.minimum)):
            raise self._fail(value)
        if self.maximum is not None and (number > self.maximum or (self.maximum_strict and
                                                                   number == self.maximum)):
            raise self._fail(value)
        if self.kind is int and abs(number) > MAX_INT:
            raise self._fail(value, f"an integer of at most {MAX_INT}")
        return number

    def parse(self, text: str) -> Any:
        """A command-line string as this option's value (then :meth:`check`).

        Numbers are read as Python reads them; ``bool`` accepts true/false, yes/no, on/off,
        1/0; ``tuple`` takes its elements separated by commas.

        Raises:
            SettingError: Not of this kind, or outside the domain.
        """
        if self.optional and text.strip().lower() in ("none", ""):
            return None
        if self.kind is tuple:
            parts = [p.strip() for p in text.split(",")]
            if len(parts) != len(self.elements):
                raise SettingError(self.name, f"expected {self.domain()} separated by commas, "
                                   f"got {text!r}")
            values = []
            for i, (element, part) in enumerate(zip(self.elements, parts, strict=True)):
                try:
                    values.append(element.parse(part))
                except SettingError as exc:
                    raise SettingError(f"{self.name}[{i}] ({element.name})",
                                       exc.reason) from None
            return self.check(values)
        if self.kind is str:
            return self.check(text)
        if self.kind is bool:
            word = text.strip().lower()
            if word not in _TRUE + _FALSE:
                raise SettingError(self.name, f"expected true or false, got {text!r}")
            return word in _TRUE
        try:
            value: float | int = int(text) if self.kind is int else float(text)
        except ValueError:
            what = "an integer" if self.kind is int else "a number"
            raise SettingError(self.name, f"expected {what}, got {text!r}") from None
        try:
            return self.check(value)
        except SettingError as exc:  # quote what was typed, not its conversion
            raise SettingError(self.name, exc.reason.rsplit(", got ", 1)[0] +
                               f", got {text!r}") from None

    def parse_list(self, text: str) -> tuple[Any, ...]:
        """A comma-separated command-line list, each item parsed by :meth:`parse`.

        Raises:
            SettingError: An empty list or a bad item (the message gives its position).
        """
        parts = [p.strip() for p in text.split(",")]
        if not text.strip() or any(not p for p in parts):
            raise SettingError(self.name, f"expected a comma-separated list of "
                               f"{self.domain()}, got {text!r}")
        out = []
        for i, part in enumerate(parts):
            try:
                out.append(self.parse(part))
            except SettingError as exc:
                raise SettingError(self.name, f"item {i + 1} of {text!r}: {exc.reason}") from None
        return tuple(out)


def options_table(*options: Option) -> dict[str, Option]:
    """Options keyed by name, in declaration order (names must be distinct)."""
    table = {o.name: o for o in options}
    if len(table) != len(options):
        raise ValueError("duplicate option names")
    return table


#: Every field of :class:`~pusupu.simulation.SimulationSettings`, in field order.
SETTINGS: dict[str, Option] = options_table(
    Option("controller", str, "fuzzy-pi", help="controller: branch-6 force law with T-S model "
           "of F6 in the feedback, measured F6 in the feedback, or feed-forward only; or all "
           "six sliders position-servoed, alone or with a PI on the internal force along n",
           choices=CONTROLLERS),
    Option("dt", float, 1e-3, "s", "control period and integration step", minimum=0.0,
           strict=True),
    Option("trajectory", str, "reference", help="desired trajectory (hold: rest at home), or a "
           "TOML/CSV file of timed poses or waypoints", choices=TRAJECTORIES,
           pattern=TRAJECTORY_FILE_PATTERN, example="a .toml or .csv trajectory file"),
    Option("duration", float, None, "s", "simulated time (default: the trajectory's 7 s)",
           minimum=0.0, strict=True, optional=True),
    Option("force_entry", str, "feedforward", help="where the branch-6 force PI enters "
           "(default: corrects the F6* feed-forward)", choices=FORCE_ENTRIES),
    Option("delay", float, 0.0, "s", "transport delay tau in the branch-6 command",
           minimum=0.0),
    Option("delay_initial", str, "hold", help="what the delay line outputs before its first "
           "command arrives", choices=DELAY_INITIAL),
    Option("delay_channel", str, "command", help="where the branch-6 delay sits: the command "
           "to the actuator or the measurement fed back to the PI", choices=DELAY_CHANNELS),
    Option("smith", bool, False, help="Smith predictor around the force PI (needs a delay)"),
    Option("smith_delay_ratio", float, 1.0, "-", "Smith model delay / true delay",
           minimum=0.0, strict=True),
    Option("smith_gain_ratio", float, 1.0, "-", "Smith model gain / true gain", minimum=0.0,
           strict=True),
    Option("smith_filter", float, 0.0, "s", "time constant of the filtered Smith predictor's "
           "low-pass on the model error (0: the plain predictor)", minimum=0.0),
    Option("delay_preview", bool, False, help="send the planned branch-6 feed-forward early "
           "by the delay (beyond the paper)", flag="--preview"),
    Option("force_noise", float, 0.0, "N", "standard deviation of white noise on the measured "
           "branch-6 force", minimum=0.0),
    Option("seed", int, 0, "-", "seed of the sensor noise", minimum=0, maximum=MAX_INT),
    Option("excitation6", tuple, None, help="step (time [s], amplitude [N]) added to the "
           "branch-6 command", optional=True,
           elements=(Option("time", float, unit="s", minimum=0.0),
                     Option("amplitude", float, unit="N"))),
    Option("record_dt", float, 0.005, "s", "sampling period of the recorded signals (a "
           "multiple of dt)", minimum=0.0, strict=True),
    Option("speed_feedforward", bool, False, help="feed the reference slider speed forward in "
           "branches 1-5", flag="--speed-ff"),
    Option("inertia_feedforward", bool, False, help="add branch 6's rotor inertia times its "
           "reference acceleration to its command", flag="--inertia-ff"),
    Option("max_closure_m", float, 1e-3, "m", "divergence bound on the loop-closure gap",
           minimum=0.0, strict=True),
    Option("max_force_n", float, 2.0e4, "N", "divergence bound on any slider force",
           minimum=0.0, strict=True),
    Option("max_current_a", float, 60.0, "A", "divergence bound on any q-axis current",
           minimum=0.0, strict=True),
    # Issue 16: the readings of Fig. 4, plant and sensor realism, trajectory scale. Every one
    # is off by default, and then the run is today's bit for bit.
    Option("reading", str, "model-feedback", help="fuzzy-PI reading of Fig. 4: the T-S model "
           "of F6 as the PI's feedback against F6*, or as its reference with the measured force "
           "fed back", choices=READINGS),
    Option("sensor_bandwidth", float, 0.0, "Hz", "first-order low-pass bandwidth of the "
           "branch-6 force sensor (0: no filter)", minimum=0.0),
    Option("sensor_bias", float, 0.0, "N", "constant offset of the branch-6 force sensor"),
    Option("sensor_gain", float, 1.0, "-", "gain of the branch-6 force sensor (reading = gain "
           "x force + noise + bias; 1: calibrated)", minimum=0.0, strict=True),
    Option("sensor_quantum", float, 0.0, "N", "quantisation step of the branch-6 force sensor "
           "(0: none)", minimum=0.0),
    Option("friction_viscous", float, 0.0, "N s/m", "viscous friction on each slider (plant "
           "only)", minimum=0.0),
    Option("friction_coulomb", float, 0.0, "N", "Coulomb friction on each slider (plant only; "
           "smoothed by tanh)", minimum=0.0),
    Option("friction_speed", float, 1e-3, "m/s", "velocity scale of the Coulomb friction's "
           "tanh", minimum=0.0, strict=True),
    Option("speed_scale", float, 1.0, "-", "trajectory speed factor (2: twice as fast, half "
           "as long)", minimum=0.0, strict=True, maximum=100.0),
    Option("amplitude_scale", float, 1.0, "-", "trajectory amplitude factor about the home "
           "pose", minimum=0.0, strict=True, maximum=100.0),
    Option("assembly_error", tuple, None, help="random assembly errors of the plant (size [m], "
           "seed): every component uniform in +-size (pusupu.description.assembly)", optional=True,
           elements=(Option("size", float, unit="m", minimum=0.0),
                     Option("seed", int, minimum=0, maximum=MAX_INT))),
    Option("internal_kp", float, 0.5, "-", "internal-force PI proportional gain (controller "
           "internal-force)", minimum=0.0),
    Option("internal_ki", float, 20.0, "1/s", "internal-force PI integral gain (controller "
           "internal-force)", minimum=0.0),
    Option("saturation", bool, False, help="bound the drives' current references by their "
           "current limit and bus voltage, with anti-windup (motor.peak_current, bus_voltage)"),
    Option("compliance", bool, False, help="compliant ball-screw transmissions (motor "
           "angle a state of its own; motor.screw_stiffness, screw_damping)"),
    Option("wrench", tuple, None, help="constant external wrench on the platform, frame A: "
           "force at O_B [N], moment about O_B [N m] (plant only)", optional=True,
           elements=tuple(Option(c, float, unit="N" if c[0] == "f" else "N m")
                          for c in ("fx", "fy", "fz", "mx", "my", "mz"))),
    Option("wrench_file", str, None, help="a TOML/CSV time profile of the platform wrench "
           "(columns t, fx, fy, fz, mx, my, mz; added to --wrench)", optional=True,
           pattern=r".+\.(toml|csv|TOML|CSV)", example="a .toml or .csv wrench file"),
    Option("tool_mass", float, 0.0, "kg", "point mass carried at the platform origin O_B "
           "(plant only: its weight and inertia)", minimum=0.0),
    # Issue 30: the calibration study's hypotheses that are no other setting (plant masses,
    # force-gain units). Neutral by default, and then the run is today's bit for bit.
    Option("plant_link_mass_scale", float, 1.0, "-", "factor on the six links' mass in the "
           "plant only (the controllers keep the model's)", minimum=0.0, strict=True),
    Option("plant_platform_mass_scale", float, 1.0, "-", "factor on the platform's mass in the "
           "plant only (the controllers keep the model's)", minimum=0.0, strict=True),
    Option("force_gain_scale", float, 1.0, "-", "factor on both branch-6 force-PI gains K_P, "
           "K_I (e.g. 388: gains in A/N read as N/N)", minimum=0.0, strict=True),
    Option("theory_rotor_share", float, 0.0, "-", "share of the motors' reflected rotor "
           "inertia booked in the theory forces F* (F* + share J (2 pi/lead)^2 s''_ref; the "
           "branch-6 reference and Table 1's E use F*)", minimum=0.0, maximum=1.0),
    Option("theory_slider_weight_share", float, 0.0, "-", "share of the sliders' weight left "
           "out of the theory forces F* (F* - share m_H g on every rail; the branch-6 "
           "reference and Table 1's E use F*)", minimum=-1.0, maximum=1.0),
    Option("theory_internal_force", float, 0.0, "N", "internal force added to the theory "
           "forces F* along n (F* + c n: every other distribution of the same wrench; the "
           "branch-6 reference and Table 1's E use F*)"),
    Option("plant", str, "pinocchio", help="the simulated mechanism: Pinocchio's constrained "
           "dynamics, the pose in minimal coordinates with Kane's terms or "
           "MuJoCo's soft closures (MuJoCo: Python engine; mujoco extra)", choices=PLANTS),
)

#: A Dask scheduler address (``pusupu sweep --scheduler``): scheme://host:port, port 1-65535.
SCHEDULER = Option(
    "scheduler", str, None,
    help="a Dask scheduler address (scheme tcp, tls, ws, wss or ucx; port 1-65535)",
    pattern=r"(tcp|tls|wss?|ucx)://(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9_.-]+):"
            r"([1-9]\d{0,3}|[1-5]\d{4}|6[0-4]\d{3}|65[0-4]\d{2}|655[0-2]\d|6553[0-5])",
    example="tcp://10.0.0.5:8786")
