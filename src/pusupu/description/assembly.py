r"""Assembly errors: how far a built robot's geometry is from the nominal one (SI units).

A redundantly actuated robot under position control fights itself when its real geometry
differs from the model's: six sliders driven to the nominal inverse kinematics cannot all be
reached by the real closures. :class:`AssemblyErrors` holds the deviations of one built robot,
per leg i = 1..6, and :meth:`pusupu.description.robot.Robot.with_assembly_errors` turns them
into the robot's actual geometry (``docs/assembly_errors.md``):

* rail i stands at azimuth :math:`\varphi_i + \delta\varphi_i` on radius
  :math:`R_A + \delta R_i`; its slider's U-joint centre sits at :math:`u_i` (x, y, z in frame A)
  from where the design puts it on the bracket; the encoder reads :math:`l_i` when that centre
  is at height :math:`l_i + \zeta_i + u_{iz}` (``slider_zero`` :math:`\zeta_i`: the zero offset
  of the calibration);
* the platform hinge i sits at :math:`r_i + \delta r_i` (platform frame);
* link i is :math:`L + \delta L_i` long;
* the middle UPU branch's upper U-joint centre A7 sits at ``middle_base`` from the fixed frame's
  origin. The pose the controller measures is the branch's (relative to A7), so this offset acts
  as the opposite shift of all six rails (x, y) and slider zeros (z); it is applied that way.
  The branch's tube lengths are not errors here: the prismatic joint takes up any length, so
  they only move mass, as an inertia error would; nor is the lower U-joint's position on the
  platform (the platform frame is defined at that joint's centre, so it is the hinges' error).

This module is at the parameter layer (the loader reads the ``[assembly_errors]`` section of a
parameter file); the robot description applies it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..errors import ParameterError, SettingError

LEGS = 6

#: Fields that hold one number per leg, in [rad] (azimuth) or [m].
_PER_LEG = ("rail_azimuth", "rail_radius", "slider_zero", "link_length")
#: Fields that hold one (x, y, z) vector [m] per leg.
_PER_LEG_VECTOR = ("u_joint", "hinge")


def _zeros() -> tuple[float, ...]:
    return (0.0,) * LEGS


def _zero_vectors() -> tuple[tuple[float, float, float], ...]:
    return ((0.0, 0.0, 0.0),) * LEGS


@dataclass(frozen=True)
class AssemblyErrors:
    """Deviations of one built robot from the nominal geometry, legs 1..6 (zeros by default).

    Attributes:
        rail_azimuth: Rail azimuth errors, 6 values [rad].
        rail_radius: Rail radius errors (U-joint centre circle), 6 values [m].
        slider_zero: Encoder zero offsets: the U-joint centre's height minus the slider
            coordinate's reading, 6 values [m].
        u_joint: U-joint centre position errors on the slider brackets, (x, y, z) in frame A,
            6 vectors [m].
        hinge: Platform hinge position errors, (x, y, z) in the platform frame, 6 vectors [m].
        link_length: Link length errors, 6 values [m].
        middle_base: Position of the middle branch's upper U-joint centre A7 in the fixed
            frame, (x, y, z) [m].
    """

    rail_azimuth: tuple[float, ...] = _zeros()
    rail_radius: tuple[float, ...] = _zeros()
    slider_zero: tuple[float, ...] = _zeros()
    u_joint: tuple[tuple[float, float, float], ...] = _zero_vectors()
    hinge: tuple[tuple[float, float, float], ...] = _zero_vectors()
    link_length: tuple[float, ...] = _zeros()
    middle_base: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in _PER_LEG:
            object.__setattr__(self, name, _numbers(getattr(self, name), name, None, LEGS))
        for name in _PER_LEG_VECTOR:
            value = getattr(self, name)
            _check_length(value, name, None, LEGS, "vectors (x, y, z)")
            object.__setattr__(self, name, tuple(
                _numbers(v, f"{name}[{i + 1}]", None, 3) for i, v in enumerate(value)))
        object.__setattr__(self, "middle_base", _numbers(self.middle_base, "middle_base", None,
                                                         3))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], path: object = None,
                  section: str = "assembly_errors") -> AssemblyErrors:
        """Errors from a table (the ``[assembly_errors]`` section of a parameter file).

        Every field is optional (an omitted one is zero); each per-leg list has exactly six
        entries (legs 1..6), each vector three (x, y, z); SI units ([rad] for the azimuths,
        [m] for everything else).

        Args:
            data: Field name -> list of numbers (or of 3-lists).
            path: Where the data came from, quoted in errors.
            section: The table's name, quoted in errors.

        Raises:
            ParameterError: An unknown field, a list of the wrong length, a value that is not a
                finite number; the message names the field and the leg.
        """
        if not isinstance(data, Mapping):
            raise ParameterError(f"expected a table, got {data!r:.60}", path, section)
        names = {f.name for f in fields(cls)}
        unknown = sorted(str(k) for k in data if k not in names)
        if unknown:
            raise ParameterError(f"unknown field(s): {', '.join(unknown)} (expected "
                                 f"{', '.join(f.name for f in fields(cls))})", path, section)
        kwargs: dict[str, Any] = {}
        for name, value in data.items():
            where = f"{section}.{name}"
            if name in _PER_LEG:
                kwargs[name] = _numbers(value, where, path, LEGS)
            elif name in _PER_LEG_VECTOR:
                _check_length(value, where, path, LEGS, "vectors (x, y, z)")
                kwargs[name] = tuple(_numbers(v, f"{where}[leg {i + 1}]", path, 3)
                                     for i, v in enumerate(value))
            else:
                kwargs[name] = _numbers(value, where, path, 3)
        return cls(**kwargs)

    @classmethod
    def random(cls, size: float, seed: int, rail_radius: float) -> AssemblyErrors:
        """A seeded random draw: every component uniform in [-size, size].

        Lengths and positions are drawn in [-size, size] [m]; the rail azimuths in
        [-size / rail_radius, size / rail_radius] [rad], so that a rail moves at most ``size``
        sideways as it does radially. A uniform band is a tolerance: no component exceeds it.

        Args:
            size: Half-width of the band [m], >= 0 (e.g. 3e-4 for +-0.3 mm).
            seed: Seed of the draw (``numpy.random.default_rng``), >= 0.
            rail_radius: The nominal rail radius R_A [m], > 0.

        Raises:
            SettingError: A negative or non-finite size, a negative seed or a rail radius <= 0.
        """
        size = _check_size(size)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise SettingError("assembly_error", f"seed: expected an integer >= 0, got {seed!r}")
        if not (isinstance(rail_radius, (int, float)) and math.isfinite(rail_radius)
                and rail_radius > 0):
            raise SettingError("assembly_error", f"rail_radius: expected a number > 0 m, got "
                               f"{rail_radius!r}")
        u = np.random.default_rng(int(seed)).uniform(-size, size, (LEGS * 10 + 3,))
        leg = u[:LEGS * 10].reshape(LEGS, 10)

        def vec(a: np.ndarray) -> tuple[tuple[float, float, float], ...]:
            return tuple((float(x), float(y), float(z)) for x, y, z in a)

        return cls(rail_azimuth=tuple(float(x) for x in leg[:, 0] / rail_radius),
                   rail_radius=tuple(float(x) for x in leg[:, 1]),
                   slider_zero=tuple(float(x) for x in leg[:, 2]),
                   u_joint=vec(leg[:, 3:6]), hinge=vec(leg[:, 6:9]),
                   link_length=tuple(float(x) for x in leg[:, 9]),
                   middle_base=(float(u[-3]), float(u[-2]), float(u[-1])))

    @property
    def is_zero(self) -> bool:
        """True when every component is zero (the nominal robot)."""
        return self == AssemblyErrors()

    def to_dict(self) -> dict[str, list]:
        """Plain dict of lists (the ``[assembly_errors]`` table's form)."""
        return {f.name: _as_lists(getattr(self, f.name)) for f in fields(self)}


def _as_lists(value: tuple) -> list:
    return [_as_lists(v) if isinstance(v, tuple) else v for v in value]


def _check_length(value: object, where: str, path: object, n: int, what: str) -> None:
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple, np.ndarray)) \
            or len(value) != n:
        got = len(value) if isinstance(value, (list, tuple, np.ndarray)) else repr(value)[:60]
        raise ParameterError(f"expected {n} {what} (one per leg 1..{n}), got {got}"
                             + (" entries" if isinstance(got, int) else ""), path, where)


def _numbers(value: object, where: str, path: object, n: int) -> tuple[float, ...]:
    """``value`` as a tuple of ``n`` finite floats, or a ParameterError naming the entry."""
    if n == LEGS:
        _check_length(value, where, path, n, "numbers")
    elif isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple, np.ndarray)) \
            or len(value) != n:
        raise ParameterError(f"expected {n} numbers (x, y, z) [m], got {value!r:.60}", path,
                             where)
    out = []
    items: list[Any] = list(value)  # type: ignore[call-overload]
    for i, v in enumerate(items):
        entry = f"leg {i + 1}" if n == LEGS else "xyz"[i]
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise ParameterError(f"{entry}: expected a number, got {v!r:.40}", path, where)
        if not math.isfinite(float(v)):
            raise ParameterError(f"{entry}: expected a finite number, got {v!r}", path, where)
        out.append(float(v))
    return tuple(out)


def _check_size(size: object) -> float:
    if isinstance(size, bool) or not isinstance(size, (int, float)) \
            or not math.isfinite(size) or size < 0:
        raise SettingError("assembly_error", f"size: expected a finite number >= 0 m, got "
                           f"{size!r}")
    return float(size)


def parse_assembly_error(text: str) -> tuple[float, int]:
    """Parse the command-line form ``SIZE_MM[,SEED]`` into (size [m], seed).

    ``"0.3"`` is +-0.3 mm with seed 0; ``"0.3,7"`` the same band drawn with seed 7.

    Args:
        text: The option's value: the band's half-width in [mm], then optionally a comma and
            an integer seed >= 0.

    Returns:
        (size [m], seed), the :class:`~pusupu.simulation.SimulationSettings`
        ``assembly_error`` value.

    Raises:
        SettingError: Not a number, a negative or non-finite size, a bad seed, extra parts.
    """
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) not in (1, 2) or not parts[0]:
        raise SettingError("assembly_error", f"expected SIZE_MM[,SEED], got {text!r}")
    try:
        size_mm = float(parts[0])
    except ValueError:
        size_mm = math.nan
    if not (math.isfinite(size_mm) and size_mm >= 0):
        raise SettingError("assembly_error", f"size: expected a finite number >= 0 of "
                           f"millimetres, got {parts[0]!r}")
    seed = 0
    if len(parts) == 2:
        try:
            seed = int(parts[1])
        except ValueError:
            raise SettingError("assembly_error", f"seed: expected an integer >= 0, got "
                               f"{parts[1]!r}") from None
        if seed < 0:
            raise SettingError("assembly_error", f"seed: expected an integer >= 0, got {seed}")
    return _check_size(size_mm * 1e-3), seed
