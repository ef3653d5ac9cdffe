r"""The calibration SPEC: which hypotheses to fit, within which bounds, with which budget.

A SPEC is a TOML file (``examples/calibration.toml``)::

    [calibration]
    name = "table1"
    hypotheses = ["H1", "H2", "H3", "H4", "H5", "H6", "S"]   # keys of HYPOTHESES
    combinations = [["H1", "H3"]]   # pairs (or more) fitted jointly
    seeds = [0, 1]                  # assembly-error draws averaged (H6)
    initial = 16                    # scrambled Sobol points per family
    rounds = 3                      # refinement rounds around the best point
    per_round = 8                   # points per round
    basins = 2                      # zooms: around the best, and a second basin's best
    profile_points = 7              # points of each parameter's residual profile
    seed = 0                        # seed of the Sobol designs
    slider_error_bound = 1.5e-3     # Fig. 12 [m]
    positive_control = true         # the paper's rationale (docs/calibration.md)

    [bounds]                        # narrower bounds, name = [low, high]
    sensor_bias = [0.0, 60.0]

    [fixed]                         # settings every run holds
    dt = 1e-3

Everything is checked before any run: an unknown hypothesis or setting, a bound outside the
setting's declared domain (:data:`pusupu.schema.SETTINGS`), ``low >= high``, a log bound <= 0,
a fixed setting a family also searches. A bad SPEC raises
:class:`~pusupu.sweep.SpecError` naming the file and the key.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import SettingError
from ..schema import SETTINGS
from ..simulation import SimulationSettings
from ..sweep.spec import SpecError, read_spec_toml
from .hypotheses import ASSEMBLY_SIZE, HYPOTHESES, Hypothesis, Parameter

_KEYS = {"name", "hypotheses", "combinations", "seeds", "initial", "rounds", "per_round",
         "basins", "profile_points", "seed", "slider_error_bound", "positive_control", "out",
         "params"}
_INTS = {"initial": (2, 4096), "rounds": (0, 50), "per_round": (1, 4096), "basins": (1, 2),
         "profile_points": (0, 101), "seed": (0, 2**32 - 1)}


@dataclass(frozen=True)
class Family:
    """One fit: a hypothesis, or a combination of several (their parameters joined).

    Attributes:
        name: ``"H1"`` or ``"H1+H3"``.
        hypotheses: The hypotheses it joins.
        parameters: The searched settings with the spec's bounds.
        fixed: Settings the family holds (its hypotheses' and the spec's ``[fixed]``).
    """

    name: str
    hypotheses: tuple[str, ...]
    parameters: tuple[Parameter, ...]
    fixed: Mapping[str, Any]

    @property
    def title(self) -> str:
        """Its hypotheses' titles joined."""
        return " + ".join(HYPOTHESES[h].title for h in self.hypotheses)


@dataclass(frozen=True)
class CalibrationSpec:
    """A validated calibration SPEC (module doc for the meaning of each field).

    Attributes:
        name: The calibration's name.
        families: The fits, single hypotheses first, then the combinations.
        seeds: Assembly-error seeds averaged where a family has assembly errors.
        initial: Sobol points per family.
        rounds: Refinement rounds.
        per_round: Points per refinement round.
        basins: Zooms per family: 1 (around the best point), or 2 (also around the best
            initial point a quarter of a range away; :func:`pusupu.calibration.search.search`).
        profile_points: Points per parameter profile (0: none).
        seed: Seed of the designs.
        slider_error_bound: Fig. 12's bound on the slider error [m].
        positive_control: Run the positive control.
        fixed: The spec's ``[fixed]`` settings.
        source: The SPEC file (or a label).
        out: Output folder (``None``: ``<SPEC stem>-calibration`` beside it).
        params_file: Robot parameter TOML (``None``: the shipped one).
    """

    name: str
    families: tuple[Family, ...]
    seeds: tuple[int, ...] = (0,)
    initial: int = 16
    rounds: int = 3
    per_round: int = 8
    basins: int = 2
    profile_points: int = 7
    seed: int = 0
    slider_error_bound: float = 1.5e-3
    positive_control: bool = True
    fixed: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    source: str = "SPEC.toml"
    out: str | None = None
    params_file: str | None = None


def _bounds(source: str, family: str, hyp: Hypothesis, bounds: Mapping[str, Any]
            ) -> tuple[Parameter, ...]:
    out = []
    for p in hyp.parameters:
        if p.name in bounds:
            raw = bounds[p.name]
            if not (isinstance(raw, list) and len(raw) == 2
                    and all(isinstance(x, int | float) and not isinstance(x, bool)
                            for x in raw)):
                raise SpecError(source, f"[bounds] {p.name}", f"expected [low, high], got {raw!r}")
            p = dataclasses.replace(p, low=float(raw[0]), high=float(raw[1]))
        option = SETTINGS[p.name]
        for which, x in (("low", p.low), ("high", p.high)):
            try:
                if p.name == ASSEMBLY_SIZE:
                    option.check((x, 0))
                else:
                    option.check(x)
            except SettingError as exc:
                raise SpecError(source, f"[bounds] {p.name}", f"{which} bound {x:g} is outside "
                                f"the setting's domain ({exc.reason})") from None
        if not p.low < p.high:
            raise SpecError(source, f"[bounds] {p.name}", f"expected low < high, got "
                            f"[{p.low:g}, {p.high:g}]")
        if p.log and p.low <= 0:
            raise SpecError(source, f"[bounds] {p.name}", f"is searched on a log scale: low "
                            f"must be > 0, got {p.low:g}")
        out.append(p)
    return tuple(out)


def parse_calibration_spec(data: Mapping[str, Any], source: str = "SPEC.toml",
                           base_dir: str | Path | None = None,
                           default_name: str = "calibration") -> CalibrationSpec:
    """Validate a calibration SPEC's data (module doc).

    Raises:
        SpecError: The first bad key, named with the file.
    """
    unknown_tables = sorted(set(data) - {"calibration", "bounds", "fixed"})
    if unknown_tables:
        raise SpecError(source, f"[{unknown_tables[0]}]", "unknown table (expected "
                        "[calibration], [bounds], [fixed])")
    cal = data.get("calibration", {})
    bad = sorted(set(cal) - _KEYS)
    if bad:
        raise SpecError(source, f"[calibration] {bad[0]}", f"unknown key (expected one of "
                        f"{sorted(_KEYS)})")
    bounds = data.get("bounds", {})
    known = {p.name for h in HYPOTHESES.values() for p in h.parameters}
    for name in bounds:
        if name not in known:
            raise SpecError(source, f"[bounds] {name}", f"no hypothesis searches it (they "
                            f"search {sorted(known)})")
    fixed: dict[str, Any] = {}
    for name, value in data.get("fixed", {}).items():
        if name not in SETTINGS or name == "controller":
            raise SpecError(source, f"[fixed] {name}", "expected a SimulationSettings field "
                            "(not controller: both Table 1 controllers run)")
        try:
            fixed[name] = SETTINGS[name].check(value)
        except SettingError as exc:
            raise SpecError(source, f"[fixed] {name}", exc.reason) from None
    try:
        SimulationSettings(**fixed)
    except SettingError as exc:
        raise SpecError(source, "[fixed]", str(exc)) from None

    def keys(raw: Any, where: str) -> tuple[str, ...]:
        if not (isinstance(raw, list) and raw and all(isinstance(k, str) for k in raw)):
            raise SpecError(source, where, f"expected a list of hypothesis keys, got {raw!r}")
        for k in raw:
            if k not in HYPOTHESES:
                raise SpecError(source, where, f"unknown hypothesis {k!r} (known: "
                                f"{sorted(HYPOTHESES)})")
        if len(set(raw)) != len(raw):
            raise SpecError(source, where, f"a hypothesis is listed twice: {raw!r}")
        return tuple(raw)

    singles = keys(cal.get("hypotheses", list(HYPOTHESES)), "[calibration] hypotheses")
    combos_raw = cal.get("combinations", [])
    if not isinstance(combos_raw, list):
        raise SpecError(source, "[calibration] combinations", "expected a list of lists")
    combos = [keys(c, f"[calibration] combinations[{i}]") for i, c in enumerate(combos_raw)]
    families = []
    for hyps in [(h,) for h in singles] + combos:
        params: list[Parameter] = []
        held: dict[str, Any] = {}
        name = "+".join(hyps)
        for h in hyps:
            params += _bounds(source, name, HYPOTHESES[h], bounds)
            held.update(HYPOTHESES[h].fixed)
        clash = sorted({p.name for p in params} & set(fixed))
        if clash:
            raise SpecError(source, f"[fixed] {clash[0]}", f"family {name} searches it")
        families.append(Family(name, hyps, tuple(params), {**fixed, **held}))
    names = [f.name for f in families]
    if len(set(names)) != len(names):
        raise SpecError(source, "[calibration] combinations", "a family is listed twice")

    ints = {}
    for key, (lo, hi) in _INTS.items():
        if key in cal:
            v = cal[key]
            if not (isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi):
                raise SpecError(source, f"[calibration] {key}", f"expected an integer in "
                                f"[{lo}, {hi}], got {v!r}")
            ints[key] = v
    seeds = cal.get("seeds", [0])
    if not (isinstance(seeds, list) and seeds and all(
            isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)):
        raise SpecError(source, "[calibration] seeds", f"expected a list of integers >= 0, got "
                        f"{seeds!r}")
    bound = cal.get("slider_error_bound", 1.5e-3)
    if not (isinstance(bound, int | float) and not isinstance(bound, bool) and bound > 0):
        raise SpecError(source, "[calibration] slider_error_bound", f"expected a length > 0 "
                        f"[m], got {bound!r}")
    control = cal.get("positive_control", True)
    if not isinstance(control, bool):
        raise SpecError(source, "[calibration] positive_control", "expected true or false")
    name = cal.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise SpecError(source, "[calibration] name", "expected a non-empty string")
    base = Path(base_dir) if base_dir is not None else Path(".")
    out = cal.get("out")
    params = cal.get("params")
    for key, val in (("out", out), ("params", params)):
        if val is not None and not isinstance(val, str):
            raise SpecError(source, f"[calibration] {key}", "expected a path")
    return CalibrationSpec(
        name=name, families=tuple(families), seeds=tuple(seeds), **ints,
        slider_error_bound=float(bound), positive_control=control, fixed=fixed, source=source,
        out=None if out is None else str(base / out),
        params_file=None if params is None else str(base / params))


def load_calibration_spec(path: str | Path) -> CalibrationSpec:
    """Read and validate a calibration SPEC file.

    Raises:
        SpecError: Unreadable file, invalid TOML, or a bad key (named).
    """
    p = Path(path)
    data, _ = read_spec_toml(p)
    return parse_calibration_spec(data, str(p), p.parent, p.stem)
