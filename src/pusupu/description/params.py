"""Robot parameters (paper Tables 2, 3, 4) as typed frozen dataclasses, loaded from TOML."""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

from ..errors import ParameterError
from .assembly import AssemblyErrors

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


@dataclass(frozen=True)
class Geometry:
    """Mechanism geometry.

    Attributes:
        frame_radius: Radius of the fixed frame circle R in [m] (paper Table 3).
        rail_radius: Radius of the slider U-joint centres R_A in [m] (assumption).
        platform_radius: Radius of the moving-platform hinge circle r in [m].
        link_length: Length L of the six links in [m].
        middle_upper_length: Length of the middle branch's upper link l_u in [m].
        middle_lower_length: Length of the middle branch's lower link l_d in [m].
        rail_azimuths_deg: Azimuth of each rail in [deg], legs 1..6.
        hinge_azimuths_deg: Azimuth of each platform hinge in [deg], legs 1..6.
        home_pose: Home pose (x, y, z [m], alpha, beta [rad]).
        slider_min: Lowest admissible slider position (z of the U-joint centre) in [m].
        slider_max: Highest admissible slider position in [m].
        platform_thickness: Thickness of the platform disc in [m] (inertia only).
        min_reach_margin: Smallest admissible L minus horizontal reach in [m].
        max_condition: Largest admissible length-consistent cond(J_H) [-].
    """

    frame_radius: float
    rail_radius: float
    platform_radius: float
    link_length: float
    middle_upper_length: float
    middle_lower_length: float
    rail_azimuths_deg: tuple[float, ...]
    hinge_azimuths_deg: tuple[float, ...]
    home_pose: tuple[float, ...]
    slider_min: float
    slider_max: float
    platform_thickness: float
    min_reach_margin: float
    max_condition: float

    @property
    def middle_min_length(self) -> float:
        """Shortest middle-branch length |A7 B7| in [m]: half the longer of l_u, l_d (assumption).

        The telescopic branch's stroke as the URDF's prismatic joint ``m_slide`` writes it.
        """
        return 0.5 * max(self.middle_lower_length, self.middle_upper_length)

    @property
    def middle_max_length(self) -> float:
        """Longest middle-branch length |A7 B7| = l_u + l_d in [m] (the tubes just overlap)."""
        return self.middle_upper_length + self.middle_lower_length


@dataclass(frozen=True)
class InertiaParams:
    """Masses (paper Table 3) and shape assumptions for the inertias.

    Attributes:
        gravity: Gravitational acceleration in [m/s^2], acting along -z.
        platform_mass: Moving platform mass m_d in [kg].
        slider_mass: Slider mass m_H in [kg].
        link_mass: Link mass m_L in [kg].
        middle_upper_mass: Middle branch upper link mass m_zu in [kg].
        middle_lower_mass: Middle branch lower link mass m_zd in [kg].
        slider_size: Edge of the cubic slider block in [m] (inertia only).
        rod_axial_inertia: Inertia of every rod (the six links and the two middle-branch links)
            about its own axis in [kg m^2] (assumption; tiny, so that every URDF consumer loads
            the file; the Kane model carries the U-joint spin it weighs, see docs/dynamics.md).
        cross_mass: Mass of each of the eight U-joint crosses (six legs, two in the middle
            branch) in [kg], centred on its U-joint (assumption; tiny, as above).
        cross_inertia: Principal moment of inertia of each cross about its centre, the same
            about every axis, in [kg m^2] (assumption; tiny, as above).
    """

    gravity: float
    platform_mass: float
    slider_mass: float
    link_mass: float
    middle_upper_mass: float
    middle_lower_mass: float
    slider_size: float
    rod_axial_inertia: float
    cross_mass: float
    cross_inertia: float


@dataclass(frozen=True)
class MotorParams:
    """PMSM, inverter and ball-screw parameters (paper Table 2).

    Attributes:
        screw_lead: Ball-screw lead in [m/rev].
        inductance: q-axis inductance in [H].
        resistance: Winding resistance in [ohm].
        pole_pairs: Number of pole pairs [-].
        rotor_inertia: Rotor inertia in [kg m^2].
        torque_constant: Torque (and back-EMF) constant in [N m/A] = [V s/rad].
        inverter_time_constant: Inverter lag tau_v in [s].
        inverter_gain: Inverter gain K_n [-].
        rated_current: Continuous current bound in [A] (assumption; force QP bounds).
        peak_current: The drive's current limit in [A] (assumption: 3 x rated, a common peak
            rating of servo drives; acts with ``SimulationSettings.saturation``).
        bus_voltage: The drive's DC-bus voltage, the bound on the winding voltage, in [V]
            (assumption: 310 V, a rectified 230 V mains; acts with ``saturation``).
        screw_stiffness: Axial stiffness of the ball-screw transmission between motor and
            slider in [N/m] (assumption, docs/redundancy.md; acts with
            ``SimulationSettings.compliance``).
        screw_damping: Axial damping of the transmission in [N s/m] (assumption).
    """

    screw_lead: float
    inductance: float
    resistance: float
    pole_pairs: int
    rotor_inertia: float
    torque_constant: float
    inverter_time_constant: float
    inverter_gain: float
    rated_current: float
    peak_current: float
    bus_voltage: float
    screw_stiffness: float
    screw_damping: float

    @property
    def screw_ratio(self) -> float:
        """Motor angle per slider travel 2 pi / lead in [rad/m]."""
        return 2.0 * math.pi / self.screw_lead

    @property
    def ks(self) -> float:
        """Paper's K_S = lead / (2 pi), slider travel per motor angle in [m/rad]."""
        return self.screw_lead / (2.0 * math.pi)

    @property
    def force_per_amp(self) -> float:
        """Slider force per q-axis ampere, K_e 2 pi / lead, in [N/A]."""
        return self.torque_constant * self.screw_ratio

    @property
    def reflected_inertia(self) -> float:
        """Rotor inertia reflected to the slider, J (2 pi / lead)^2, in [kg]."""
        return self.rotor_inertia * self.screw_ratio**2

    @property
    def force_bound(self) -> float:
        """Continuous slider force bound, rated current x force per amp, in [N]."""
        return self.rated_current * self.force_per_amp


@dataclass(frozen=True)
class ControllerParams:
    """Controller gains (paper Table 4); servo loops work in motor angle [rad].

    Attributes:
        position_kp: Position-loop gain K_p in [1/s].
        speed_kv: Speed-loop proportional gain K_v in [A s/rad].
        speed_tv: Speed-loop integral time T_v in [s].
        current_ki: Current-loop proportional gain K_I in [V/A].
        current_ti: Current-loop integral time T_I in [s].
        force_kp: Branch-6 force PI proportional gain K_P [-].
        force_ki: Branch-6 force PI integral gain K_I in [1/s].
    """

    position_kp: float
    speed_kv: float
    speed_tv: float
    current_ki: float
    current_ti: float
    force_kp: float
    force_ki: float


@dataclass(frozen=True)
class RobotParams:
    """All parameters of one robot.

    Attributes:
        geometry: Mechanism geometry.
        inertia: Masses and inertia shape assumptions.
        motor: Actuator parameters.
        controller: Controller gains.
        source: File the parameters were read from (``None`` when built in memory).
        assembly_errors: How the built robot deviates from the nominal geometry
            (``[assembly_errors]``, :mod:`pusupu.description.assembly`); ``None``: built as
            designed.
    """

    geometry: Geometry
    inertia: InertiaParams
    motor: MotorParams
    controller: ControllerParams
    source: str | None = None
    assembly_errors: AssemblyErrors | None = None


_SECTIONS: dict[str, type] = {
    "geometry": Geometry,
    "inertia": InertiaParams,
    "motor": MotorParams,
    "controller": ControllerParams,
}

_TUPLE_LENGTHS = {"rail_azimuths_deg": 6, "hinge_azimuths_deg": 6, "home_pose": 5}
_MAY_BE_ZERO_OR_NEGATIVE = {"home_pose", "slider_min", "slider_max", "rail_azimuths_deg",
                            "hinge_azimuths_deg"}


def default_parameter_file() -> Path:
    """Path of the parameter file shipped with the package."""
    return Path(str(resources.files("pusupu") / "data" / "robot.toml"))


def _convert(section: str, name: str, value: Any, ftype: Any, path: object) -> Any:
    field = f"{section}.{name}"
    if name in _TUPLE_LENGTHS:
        if not isinstance(value, list) or len(value) != _TUPLE_LENGTHS[name]:
            raise ParameterError(
                f"expected a list of {_TUPLE_LENGTHS[name]} numbers, got {value!r}", path, field)
        items = []
        for v in value:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"expected finite numbers, got {value!r}", path, field)
            items.append(float(v))
        return tuple(items)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"expected a number, got {value!r}", path, field)
    if not math.isfinite(value):
        raise ParameterError(f"expected a finite number, got {value!r}", path, field)
    if name not in _MAY_BE_ZERO_OR_NEGATIVE and value <= 0:
        raise ParameterError(f"expected a positive number, got {value!r}", path, field)
    if ftype in ("int", int):
        if int(value) != value:
            raise ParameterError(f"expected an integer, got {value!r}", path, field)
        return int(value)
    return float(value)


def params_from_dict(data: dict[str, Any], path: object = None) -> RobotParams:
    """Build :class:`RobotParams` from a nested dict (as read from TOML).

    Args:
        data: Mapping with the sections ``geometry``, ``inertia``, ``motor``, ``controller``,
            and optionally ``assembly_errors`` (per-leg lists, SI units,
            :meth:`pusupu.description.assembly.AssemblyErrors.from_dict`).
        path: Where the data came from, quoted in errors.

    Returns:
        The validated parameters.

    Raises:
        ParameterError: A section or field is missing, unknown, or invalid; the message names it.
    """
    built = {}
    for section, cls in _SECTIONS.items():
        if section not in data or not isinstance(data[section], dict):
            raise ParameterError("missing section", path, section)
        raw = dict(data[section])
        kwargs = {}
        for f in fields(cls):
            if f.name not in raw:
                raise ParameterError("missing field", path, f"{section}.{f.name}")
            kwargs[f.name] = _convert(section, f.name, raw.pop(f.name), f.type, path)
        if raw:
            unknown = ", ".join(sorted(raw))
            raise ParameterError(f"unknown field(s): {unknown}", path, section)
        built[section] = cls(**kwargs)
    unknown_sections = set(data) - set(_SECTIONS) - {"assembly_errors"}
    if unknown_sections:
        raise ParameterError(f"unknown section(s): {', '.join(sorted(unknown_sections))}", path)
    g = built["geometry"]
    if not g.slider_min < g.slider_max:
        raise ParameterError("slider_min must be below slider_max", path, "geometry.slider_min")
    if g.home_pose[2] >= 0:
        raise ParameterError("the platform hangs below the fixed frame: home z must be < 0",
                             path, "geometry.home_pose")
    errors = (AssemblyErrors.from_dict(data["assembly_errors"], path)
              if "assembly_errors" in data else None)
    return RobotParams(**built, source=None if path is None else str(path),
                       assembly_errors=errors)


def load_params(path: str | Path | None = None) -> RobotParams:
    """Read robot parameters from a TOML file.

    Args:
        path: TOML file; ``None`` reads the default file shipped with the package.

    Returns:
        The validated parameters.

    Raises:
        ParameterError: The file is missing, is not valid TOML, or has a bad field.
    """
    p = default_parameter_file() if path is None else Path(path)
    text = read_text_file(p, ParameterError, "parameter file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"not valid TOML ({exc})", p) from exc
    return params_from_dict(data, p)


def read_text_file(path: Path, error: Callable[[str, Path], Exception], what: str) -> str:
    """The UTF-8 text of ``path``; any failure raises ``error(message, path)``.

    Args:
        path: The file.
        error: Builds the exception to raise from a message and the path.
        what: What the file is, e.g. ``"parameter file"`` (quoted in messages).

    Raises:
        Exception: ``error(...)``: a missing or unreadable file, a folder, bytes that are not
            UTF-8 text (the message gives the offset of the first bad byte) or a NUL byte.
    """
    try:
        raw = path.read_bytes()
    except IsADirectoryError as exc:
        raise error(f"cannot read the {what}: it is a folder", path) from exc
    except OSError as exc:
        raise error(f"cannot read the {what} ({exc.strerror or exc})", path) from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = raw[exc.start:exc.start + 1]
        raise error(f"the {what} is not UTF-8 text (byte {exc.start} is {bad!r}); save it as "
                    f"UTF-8", path) from None
    if "\x00" in text:
        raise error(f"the {what} holds a NUL byte at character {text.index(chr(0))}: a binary "
                    f"file, not text", path)
    return text
