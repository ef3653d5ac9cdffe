"""Geometry variations of the 6PUS-UPU layout, and the paper's Table 3 layout read literally.

The shipped layout (``docs/assumptions.md``) puts the rails in pairs at 0/120/240 deg ± a rail
offset and the hinges in pairs at 60/180/300 deg ± a hinge offset; leg k joins the k-th rail and
the k-th hinge in azimuth order (10 ↔ 40, 110 ↔ 80, 130 ↔ 160, ... for offsets 10 and 20 deg).
A :class:`GeometryVariation` regenerates those azimuths from the offsets and replaces radii, so
that a design sweep moves along the same family; the literal paper layout is the member with the
U-joints on the frame circle R and each hinge on its rail's azimuth.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from ..description.params import RobotParams
from ..errors import ParameterError

#: Centres [deg] of the three rail pairs and of the three hinge pairs.
RAIL_PAIR_CENTRES_DEG = (0.0, 120.0, 240.0)
HINGE_PAIR_CENTRES_DEG = (60.0, 180.0, 300.0)
#: Largest pair half-spread [deg]: beyond it two pairs' members would swap order.
MAX_OFFSET_DEG = 60.0


def rail_azimuths(offset_deg: float) -> tuple[float, ...]:
    """Rail azimuths [deg] of legs 1..6, pairs at 0/120/240 ± ``offset_deg``, ascending in [0, 360).

    Raises:
        ParameterError: ``offset_deg`` not in (0, 60) deg (two sliders on one rail, or pairs
            crossing).
    """
    _check_offset(offset_deg, "rail_offset_deg")
    o = float(offset_deg)
    return (o, 120.0 - o, 120.0 + o, 240.0 - o, 240.0 + o, 360.0 - o)


def hinge_azimuths(offset_deg: float) -> tuple[float, ...]:
    """Hinge azimuths [deg] of legs 1..6, pairs at 60/180/300 ± ``offset_deg`` (legs in order).

    Raises:
        ParameterError: ``offset_deg`` not in (0, 60) deg.
    """
    _check_offset(offset_deg, "hinge_offset_deg")
    h = float(offset_deg)
    return (60.0 - h, 60.0 + h, 180.0 - h, 180.0 + h, 300.0 - h, 300.0 + h)


def _check_offset(value: float, name: str) -> None:
    if not (math.isfinite(value) and 0.0 < value < MAX_OFFSET_DEG):
        raise ParameterError(f"expected an offset in (0, {MAX_OFFSET_DEG:g}) deg, got {value!r}",
                             None, f"geometry.{name}")


@dataclass(frozen=True)
class GeometryVariation:
    """How a design differs from the nominal geometry; NaN keeps the nominal value.

    Attributes:
        rail_radius: Radius R_A of the slider U-joint centres [m].
        platform_radius: Radius r of the platform hinges [m] (the J_H length scale follows it).
        rail_offset_deg: Half-spread of each rail pair about 0/120/240 deg [deg].
        hinge_offset_deg: Half-spread of each hinge pair about 60/180/300 deg [deg].
        link_length: Link length L [m].
        min_reach_margin: Smallest admissible reach margin [m] (a workspace limit).
        max_condition: Bound on the length-consistent cond(J_H) [-] (a workspace limit).
    """

    rail_radius: float = math.nan
    platform_radius: float = math.nan
    rail_offset_deg: float = math.nan
    hinge_offset_deg: float = math.nan
    link_length: float = math.nan
    min_reach_margin: float = math.nan
    max_condition: float = math.nan

    def apply(self, params: RobotParams) -> RobotParams:
        """``params`` with this geometry (same inertias, motors, gains and limits).

        Raises:
            ParameterError: A radius or length that is not > 0, an offset outside (0, 60) deg,
                a negative reach margin or a conditioning bound not > 1.
        """
        g = params.geometry
        changes: dict[str, Any] = {}
        for name, low, strict, what in (("rail_radius", 0.0, True, "a length > 0 m"),
                                        ("platform_radius", 0.0, True, "a length > 0 m"),
                                        ("link_length", 0.0, True, "a length > 0 m"),
                                        ("min_reach_margin", 0.0, False, "a margin >= 0 m"),
                                        ("max_condition", 1.0, True, "a bound > 1")):
            v = getattr(self, name)
            if math.isnan(v):
                continue
            if not math.isfinite(v) or v < low or (strict and v == low):
                raise ParameterError(f"expected {what}, got {v!r}", params.source,
                                     f"geometry.{name}")
            changes[name] = float(v)
        if not math.isnan(self.rail_offset_deg):
            changes["rail_azimuths_deg"] = rail_azimuths(self.rail_offset_deg)
        if not math.isnan(self.hinge_offset_deg):
            changes["hinge_azimuths_deg"] = hinge_azimuths(self.hinge_offset_deg)
        if not changes:
            return params
        # A design built in memory: no file to quote in its errors.
        return dataclasses.replace(params, geometry=dataclasses.replace(g, **changes),
                                   source=None)


def literal_paper_params(params: RobotParams) -> RobotParams:
    """The paper's Table 3 read literally: U-joints on the circle R, hinges on the rails' azimuths.

    Rails stay where ``params`` puts them; R_A becomes the frame radius R (0.500 m) and each
    hinge moves to its rail's azimuth (the only pairing the printed table suggests). Every
    other parameter, the limits included, is unchanged.
    """
    g = params.geometry
    return dataclasses.replace(params, geometry=dataclasses.replace(
        g, rail_radius=g.frame_radius, hinge_azimuths_deg=g.rail_azimuths_deg), source=None)
