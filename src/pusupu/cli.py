"""The ``pusupu`` command line: each command runs one study and presents its result.

The parser is built from light modules only (:mod:`pusupu.options`, :mod:`pusupu.schema`), so
that ``pusupu --help`` starts in well under 0.5 s; each command imports its study when it runs
(the one function-local import of each handler, for that reason). A command that runs a study
hands its result (a :class:`~pusupu.studies.study.Study`) to ``_present``, which writes its
files and figures into the ``--out`` folder, publishes it, and prints ``--json`` or its text.

The simulation options are built from their declarations in :data:`pusupu.schema.SETTINGS`
(the same that :class:`~pusupu.simulation.SimulationSettings` checks), and every number is
parsed by an argparse type that names the option and what it expects. Exit codes: 0 done, 1 a
check failed (``check``, failed sweep points), 2 a bad argument or a named error, 130
interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import __version__
from .bench.run import MODULES as BENCH_MODULES
from .errors import DivergenceError, PusupuError, SettingError
from .io import OutputFolder, atomic_write_text, check_output_file, dumps
from .options import ARROW_MODES, DEFAULT_ENGINE, ENGINES, TABLE_FORMATS, TRAJECTORIES
from .schema import MAX_INT, SCHEDULER, SETTINGS, Option

if TYPE_CHECKING:  # the studies are imported by the commands that run them
    from .studies.identification import IdentificationStudy
    from .studies.study import Study
    from .studies.workspace import WorkspaceStudy

Handler = Callable[[argparse.Namespace], int]
Builder = Callable[[argparse.ArgumentParser], None]
_COMMANDS: dict[str, tuple[Handler, Builder, str]] = {}


def command(name: str, help_text: str, arguments: Builder) -> Callable[[Handler], Handler]:
    """Register a sub-command with its argument builder."""

    def wrap(handler: Handler) -> Handler:
        _COMMANDS[name] = (handler, arguments, help_text)
        return handler

    return wrap


def _print_json(data: dict) -> None:
    """Strict JSON on stdout (non-finite numbers, which JSON cannot spell, as null)."""
    print(dumps(data))


def argtype(option: Option, as_list: bool = False) -> Callable[[str], Any]:
    """An argparse ``type=`` that parses with ``option`` and reports what it expects."""

    def parse(text: str) -> Any:
        try:
            return option.parse_list(text) if as_list else option.parse(text)
        except SettingError as exc:
            raise argparse.ArgumentTypeError(exc.reason) from None

    parse.__name__ = option.name
    return parse


#: Where the parsed namespace keeps the destinations of the options given on the command line.
GIVEN = "given_options"


def _mark_given(namespace: argparse.Namespace, dest: str) -> None:
    given = getattr(namespace, GIVEN, None)
    if given is None:
        given = set()
        setattr(namespace, GIVEN, given)
    given.add(dest)


class _Store(argparse.Action):
    """``store``, also noting that the option was given (a ``--settings`` file yields to it)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        setattr(namespace, self.dest, values)
        _mark_given(namespace, self.dest)


class _StoreTrue(argparse.Action):
    """``store_true``, also noting that the flag was given."""

    def __init__(self, option_strings: Sequence[str], dest: str, default: bool = False,
                 help: str | None = None):
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        setattr(namespace, self.dest, True)
        _mark_given(namespace, self.dest)


def _option(p: argparse.ArgumentParser, option: Option, default: Any = None,
            **kwargs: Any) -> None:
    """Add ``option`` (declared in :mod:`pusupu.schema` or here) to a parser."""
    dest = kwargs.pop("dest", option.name)
    value = option.default if default is None else default
    unit = f" [{option.unit}]" if option.unit != "-" else ""
    if option.kind is bool:
        p.add_argument(option.cli_flag, dest=dest, action=_StoreTrue,
                       help=kwargs.pop("help", option.help), **kwargs)
        return
    spelled = f"{value:g} {option.unit}" if isinstance(value, float) and option.unit != "-" \
        else f"{value:g}" if isinstance(value, float) else str(value)
    shown = "" if value is None else f" (default {spelled})"
    # A pattern admits values beyond the choices (a trajectory file): the type checks both.
    if option.pattern and option.choices:
        kwargs.setdefault("metavar", "{" + ",".join(option.choices) + "}|FILE")
    p.add_argument(option.cli_flag, dest=dest, action=_Store, type=argtype(option),
                   default=value,
                   choices=None if option.pattern else option.choices or None,
                   help=kwargs.pop("help", option.help + unit) + shown, **kwargs)


def _setting(p: argparse.ArgumentParser, name: str, default: Any = None, **kw: Any) -> None:
    """Add the simulation setting ``name`` of :data:`pusupu.schema.SETTINGS`."""
    _option(p, SETTINGS[name], default, **kw)


#: Command-line numbers that are not simulation settings.
SAMPLES = Option("samples", int, 200, help="random states", minimum=1, maximum=10**6)
SEED = Option("seed", int, 0, help="seed of the random states", minimum=0, maximum=MAX_INT)
FPS = Option("fps", float, 30.0, "1/s", "animation frames per second", minimum=0.0,
             strict=True, maximum=1000.0)
TIME_SCALE = Option("time_scale", float, 1.0, "-", "playback speed factor", minimum=0.0,
                    strict=True)
ARROWS = Option("arrows", str, "deviation", help="force arrows shown first (the page toggles): "
                "each force's deviation from theory (actual - theory, own scale) or the total "
                "forces", choices=ARROW_MODES)
MAGNIFY = Option("magnify", float, 1.0, "-", "draw the motion magnified about its first pose "
                 "(stated in the legend; 1 = true motion)", minimum=1.0, maximum=100.0)
LOOP = Option("loop", bool, False, help="repeat the playback")
#: meshcat's first port (pusupu.visualization.meshcat_server.DEFAULT_PORT).
PORT = Option("port", int, 7000, help="first port the live viewer's web page tries (a busy "
              "port is skipped for the next free one; the URL printed names it)", minimum=1,
              maximum=65535)
WORKERS = Option("workers", int, None, help="worker processes of a local Dask cluster "
                 "(default: CPU count)", minimum=1, maximum=4096)
#: Fuzzy sets per input: at least 2 for a grid; past 50 no cell of 1400 training samples
#: would hold more than one sample per input.
PARTITION = Option("partitions", int, help="fuzzy sets per input", minimum=2, maximum=50)
FILTER_WINDOW = Option("filter_window", int, 15, help="Savitzky-Golay window", minimum=5,
                       maximum=100_001)
FILTER_ORDER = Option("filter_order", int, 3, help="Savitzky-Golay order", minimum=2,
                      maximum=10)
BENCH = Option("only", str, help="benchmark module", choices=BENCH_MODULES)


def _params(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", default=None, help="parameter TOML file (default: shipped)")


def _force(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true",
                   help="overwrite output files that pusupu did not write")


def _json_flag(p: argparse.ArgumentParser, what: str = "print JSON") -> None:
    p.add_argument("--json", action="store_true", help=what)


def _robot(args: argparse.Namespace):
    from .description.robot import load_robot

    return load_robot(args.params)


# --------------------------------------------------------------------------- info
def _info_args(p: argparse.ArgumentParser) -> None:
    _params(p)
    _json_flag(p)


@command("info", "robot parameters, home pose, workspace margins, reference trajectory ranges",
         _info_args)
def _info(args: argparse.Namespace) -> int:
    from .simulation.engines import engine_info
    from .studies.robot_info import robot_info

    return _present(args, robot_info(_robot(args), engine_info()))


# --------------------------------------------------------------------------- check
def _check_args(p: argparse.ArgumentParser) -> None:
    _params(p)
    _option(p, SAMPLES)
    _option(p, SEED)
    p.add_argument("--engine", default="pinocchio", choices=["pinocchio", "mujoco"],
                   help="the engine Kane is checked against (mujoco needs the mujoco extra)")
    _json_flag(p)


@command("check", "Kane vs Pinocchio (or MuJoCo) discrepancies and closure residuals; exit 1 "
         "past tolerance", _check_args)
def _check(args: argparse.Namespace) -> int:
    from .studies.dynamics_check import check_dynamics

    if args.engine == "mujoco":
        return _check_mujoco(args)
    study = check_dynamics(_robot(args), random_samples=args.samples, seed=args.seed)
    if args.json:
        _print_json(study.to_dict())
    else:
        for c in study.cases:
            print(f"{c.name:>10}: {c.samples:5d} states, max |u*| {c.max_abs_force_N:.1f} N, "
                  f"Kane vs Pinocchio {c.max_rel_force_error:.2e} (rel), closure "
                  f"{c.max_closure_residual_m:.1e} m")
        print("OK" if study.ok else "FAILED: a discrepancy exceeds its tolerance")
    return 0 if study.ok else 1


def _check_mujoco(args: argparse.Namespace) -> int:
    from .studies.cross_engine import cross_engine_check

    res = cross_engine_check(_robot(args), samples=args.samples, seed=args.seed)
    if args.json:
        _print_json(res.to_dict())
        return 0 if res.ok else 1
    b, s = res.bodies, res.settings
    print(f"MuJoCo {res.mujoco_version}: closures solref {s.solref} (acting "
          f"{s.effective_timeconst:g} s), solimp {s.solimp}, dt {s.timestep:g} s")
    print(f"  bodies ({b.bodies}) vs Pinocchio: mass {b.mass:.1e} (rel), CoM {b.com:.1e} m, "
          f"inertia {b.inertia:.1e} (rel)")
    print(f"  tree ({res.tree_states} states) vs Pinocchio: M {res.mass_matrix_error:.1e}, bias "
          f"{res.bias_error:.1e}, closure Jacobian {res.closure_jacobian_error:.1e}")
    print(f"  rigid closed-loop ID ({res.id_samples} states, max |u*| {res.max_force:.1f} N): "
          f"u* vs Kane {res.id_force_error:.1e} N ({res.id_rel_force_error:.1e} rel), closure "
          f"forces vs Pinocchio {res.id_closure_force_error:.1e} N")
    print(f"  servo loop, {res.loop_duration:g} s force-PI, MuJoCo vs project plant: sliders "
          f"{res.loop_slider_error:.1e} m, position {res.loop_position_error:.1e} m, angles "
          f"{res.loop_angle_error:.1e} rad, internal force {res.loop_internal_error:.3f} N "
          f"({res.loop_internal_settled_error:.1e} N after 0.1 s); "
          f"closure gap {res.loop_closure_mujoco:.1e} m (MuJoCo) vs "
          f"{res.loop_closure_pinocchio:.1e} m (Pinocchio)")
    print("OK" if res.ok else "FAILED: a discrepancy exceeds its tolerance")
    return 0 if res.ok else 1


# --------------------------------------------------------------------------- simulate
def _out(p: argparse.ArgumentParser, what: str = "folder for the results and figures") -> None:
    p.add_argument("--out", default=None, metavar="DIR", help=f"{what} (written with "
                   "results.json and its run manifest; replaced as a whole)")
    _force(p)


def _staged(args: argparse.Namespace, command: str, planned: Sequence[str]) -> OutputFolder | None:
    """The command's output folder, checked before it computes (``None`` without ``--out``)."""
    if not args.out:
        return None
    return OutputFolder(args.out, command, force=args.force,
                        inputs=(getattr(args, "params", None),), planned=planned)


@dataclass(frozen=True)
class _File:
    """A file a command writes beside its figures: its name, its writer, its results key."""

    name: str
    write: Callable[[Path], object]
    key: str | None = None  # results key of its final path (None: not recorded)


def _present(args: argparse.Namespace, study: Study, folder: OutputFolder | None = None, *,
             figures: Callable[[Any, Path], list[Path]] | None = None,
             files: Sequence[_File] = (), json_file: str | None = None,
             fingerprint: str = "", text: Callable[[Any, dict], str] | None = None,
             wrote: bool = False, code: int = 0) -> int:
    """Present a computed study: publish it into its output folder, then print it.

    With a folder (``--out``): each of ``files`` is written, then the figures, then
    ``json_file`` (the results without their manifest), and the folder is published with the
    run manifest. Then ``--json`` prints the results, else the text: ``text(study, results)``
    or ``study.table()``, and with ``wrote`` one line per file recorded in the results.

    Returns:
        ``code``, the command's exit code.
    """
    data = study.to_dict()
    if folder is not None:
        for f in files:
            f.write(folder.path / f.name)
            if f.key is not None:
                data[f.key] = str(folder.final / f.name)
        if figures is not None:
            data["figures"] = [str(folder.final / p.name) for p in figures(study, folder.path)]
        if json_file is not None:
            atomic_write_text(folder.path / json_file, dumps(data))
        folder.publish(data, fingerprint)
    if args.json:
        _print_json(data)
        return code
    print(study.table() if text is None else text(study, data))
    if wrote:
        for f in [*(data[f.key] for f in files if f.key in data), *data.get("figures", [])]:
            print(f"wrote {f}")
    return code


def _assembly_error(text: str) -> tuple[float, int]:
    """Argparse type of ``--assembly-error SIZE_MM[,SEED]`` (:func:`parse_assembly_error`)."""
    from .description.assembly import parse_assembly_error

    try:
        return parse_assembly_error(text)
    except SettingError as exc:
        raise argparse.ArgumentTypeError(exc.reason) from None


def _assembly_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--assembly-error", dest="assembly_error", action=_Store,
                   type=_assembly_error, default=None, metavar="SIZE_MM[,SEED]",
                   help="random assembly errors of the plant: every per-leg component uniform "
                   "in +-SIZE_MM millimetres, drawn with SEED (default 0); the controllers "
                   "keep the nominal model (default: none)")


def _sim_options(p: argparse.ArgumentParser, controller: bool = True) -> None:
    _params(p)
    if controller:
        _setting(p, "controller")
    _assembly_option(p)
    for name in ("dt", "duration", "trajectory", "force_entry", "speed_feedforward",
                 "inertia_feedforward", "reading", "speed_scale", "amplitude_scale",
                 "sensor_bandwidth", "sensor_bias", "sensor_gain", "sensor_quantum", "force_noise",
                 "seed",
                 "friction_viscous", "friction_coulomb", "friction_speed", "internal_kp",
                 "internal_ki", "saturation", "compliance", "wrench", "wrench_file",
                 "tool_mass", "plant_link_mass_scale", "plant_platform_mass_scale",
                 "force_gain_scale", "theory_rotor_share", "theory_slider_weight_share",
                 "theory_internal_force", "plant", "plant_integrator"):
        _setting(p, name)
    p.add_argument("--engine", default=None, choices=ENGINES,
                   help=f"closed-loop engine (default {DEFAULT_ENGINE} for the pinocchio plant, "
                   f"python for the others; core has no mujoco plant)")
    _out(p)
    _json_flag(p, "print JSON metrics")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _delay_options(p: argparse.ArgumentParser, default: float) -> None:
    _setting(p, "delay", default)
    _setting(p, "delay_initial")
    _setting(p, "delay_channel")


def _settings_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--settings", default=None, metavar="FILE.toml",
                   help="a TOML table of simulation settings (the names of the flags, e.g. "
                   "sensor_bias = 5.0; pusupu calibrate writes them); the flags given override "
                   "it (docs/calibration.md)")


def _settings(args: argparse.Namespace, **over: Any):
    """The :class:`SimulationSettings` of the options a command has (others: defaults).

    With ``--settings FILE``: the file's values replace the defaults of the flags not given;
    ``over`` (what the command sets itself) may not be in the file.
    """
    from .simulation.settings_file import merge_settings, read_settings_file

    kw = {name: getattr(args, name) for name in SETTINGS if hasattr(args, name)}
    path = getattr(args, "settings", None)
    values = read_settings_file(path) if path is not None else {}
    return merge_settings(values, kw, getattr(args, GIVEN, ()), over, args.command)


def _simulate_args(p: argparse.ArgumentParser) -> None:
    _sim_options(p)
    _settings_option(p)
    _delay_options(p, 0.0)
    _setting(p, "smith")
    _setting(p, "smith_filter")
    _setting(p, "delay_preview")
    _setting(p, "record_dt")
    p.add_argument("--log", default=None, metavar="FILE.csv",
                   help="also write a measured log of the run (quantised encoders, noisy "
                        "currents, load cells with bias and noise; seeded by --seed) for "
                        "'pusupu identify --data' (docs/identification.md)")
    p.add_argument("--log-ideal", action="store_true",
                   help="the log's sensors are ideal (no quantisation, bias or noise)")


@command("simulate", "one closed-loop run (hybrid force/position control; Pinocchio or MuJoCo "
         "plant)",
         _simulate_args)
def _simulate(args: argparse.Namespace) -> int:
    from .report.figures import RUN_FIGURES, run_figures
    from .sensor_log import LOG_MARKER, SensorModels, measure, write_log
    from .simulation import SimulationResult, run_metrics, simulate
    from .simulation.engines import resolve_engine

    robot = _robot(args)
    settings = _settings(args)
    name = settings.controller
    if args.log is not None:
        if not args.log.lower().endswith(".csv"):
            raise SettingError("--log", f"the log is written as CSV: name it *.csv, got "
                               f"{args.log!r}")
        check_output_file(args.log, (args.params,), args.force, LOG_MARKER.encode())
    folder = _staged(args, "simulate", [f"{name}.npz", f"{name}_partial.npz", *RUN_FIGURES])
    with folder or contextlib.nullcontext():
        try:
            res = simulate(robot, settings, progress=not args.no_progress, engine=args.engine)
        except DivergenceError as exc:
            if folder is not None and isinstance(exc.partial, SimulationResult):
                exc.partial.save(folder.path / f"{name}_partial.npz")
                partial = folder.final / f"{name}_partial.npz"
                folder.publish({"settings": settings.to_dict(), "error": str(exc),
                                "result_file": str(partial)}, exc.partial.robot_fingerprint)
                print(f"partial result saved to {partial}", file=sys.stderr)
            raise
        m = run_metrics(res)
        data = m.to_dict()
        data["settings"] = settings.to_dict()
        if args.log is not None:
            sensors = (SensorModels(encoder_counts=2 ** 52, current_noise=0.0,
                                    load_cell_bias=0.0, load_cell_noise=0.0, seed=settings.seed)
                       if args.log_ideal else SensorModels(seed=settings.seed))
            write_log(args.log, measure(robot, res.t, res.sliders, res.currents,
                                        res.forces_actual, sensors))
            data["log_file"] = str(Path(args.log).resolve())
            data["log_sensors"] = sensors.to_dict()
        if folder is not None:
            res.save(folder.path / f"{name}.npz")
            data["result_file"] = str(folder.final / f"{name}.npz")
            data["figures"] = [str(folder.final / f.name) for f in run_figures(res, folder.path)]
            folder.publish(data, res.robot_fingerprint)
    if args.json:
        _print_json(data)
        return 0
    print(f"{settings.controller}: {res.t[-1]:.2f} s simulated in {res.wall_s:.2f} s "
          f"(real-time factor {res.realtime_factor:.1f}, "
          f"{resolve_engine(args.engine, settings)} engine, {settings.plant} plant)")
    print("  E per branch [N]: " + ", ".join(f"{e:.3f}" for e in m.E))
    print(f"  peak internal force {m.peak_internal_force:.2f} N, peak |F| {m.peak_force:.1f} N")
    print(f"  max slider error (branches 1-5) {1e3 * m.max_position_error:.3f} mm, max closure "
          f"residual {m.max_closure_residual:.2e} m")
    for f in data.get("figures", []):
        print(f"  figure {f}")
    if "result_file" in data:
        print(f"  result {data['result_file']}")
    if "log_file" in data:
        print(f"  log {data['log_file']}")
    return 0


# --------------------------------------------------------------------------- compare
def _compare_args(p: argparse.ArgumentParser) -> None:
    _sim_options(p, controller=False)
    _settings_option(p)


@command("compare", "fuzzy-PI vs force-feedback PI: our Table 1 beside the paper's, Figs. 10-12",
         _compare_args)
def _compare(args: argparse.Namespace) -> int:
    from .report.figures import COMPARISON_FIGURES, comparison_figures
    from .studies.comparison import CONTROLLERS, compare_controllers

    robot = _robot(args)
    settings = _settings(args, controller=CONTROLLERS[1])  # both run; the file may not say
    folder = _staged(args, "compare", [*(f"{c}.npz" for c in CONTROLLERS), *COMPARISON_FIGURES])
    with folder or contextlib.nullcontext():
        study = compare_controllers(robot, settings, engine=args.engine,
                                    progress=not args.no_progress)
        return _present(args, study, folder, figures=comparison_figures,
                        files=[_File(f"{c}.npz", r.save) for c, r in study.runs.items()],
                        fingerprint=study.runs[CONTROLLERS[0]].robot_fingerprint)


# --------------------------------------------------------------------------- smith
def _smith_args(p: argparse.ArgumentParser) -> None:
    _sim_options(p)
    _delay_options(p, 0.2)
    p.add_argument("--no-limit", action="store_true",
                   help="skip force-PI's K_I stability limit at the delay (predicted from the "
                   "linear branch-6 loop and simulated; about 1-3 s)")
    p.add_argument("--no-compensators", action="store_true",
                   help="skip the compensators compared on force-PI above that limit (none, "
                   "preview, Smith, mismatched and filtered Smith; about 2-7 s)")
    p.add_argument("--no-paper-literal", action="store_true",
                   help="skip the paper-literal Fig. 14: the delay + Smith run again with "
                   "the PI's predictor-augmented feedback recorded")


@command("smith", "delay in branch 6 without / with the Smith predictor, and robustness table",
         _smith_args)
def _smith(args: argparse.Namespace) -> int:
    from .description.urdf import robot_fingerprint
    from .options import DELAY_INITIAL
    from .report.figures import SMITH_FIGURES, smith_figures
    from .studies.delay_compensators import COMPENSATORS
    from .studies.smith import smith_study

    robot = _robot(args)
    base = _settings(args)
    folder = _staged(args, "smith", SMITH_FIGURES)
    with folder or contextlib.nullcontext():
        # Both delay-line modes: Figs. 13-14 draw the held line and the zero line's start-up.
        modes = (args.delay_initial, *(m for m in DELAY_INITIAL if m != args.delay_initial))
        study = smith_study(robot, args.controller, args.delay, modes, base,
                            engine=args.engine, stability_limit=not args.no_limit,
                            compensators=() if args.no_compensators else COMPENSATORS,
                            paper_literal=not args.no_paper_literal)
        return _present(args, study, folder, figures=smith_figures,
                        fingerprint=robot_fingerprint(robot))


# --------------------------------------------------------------------------- redundancy
def _nonnegative_list(text: str, kind: type, what: str) -> tuple:
    """Comma-separated numbers of ``kind``, each finite and >= 0; else an error naming ``what``."""
    try:
        values = tuple(kind(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated {what}, got "
                                         f"{text!r}") from None
    if not values or any(not (0 <= v < float("inf")) for v in values):
        raise argparse.ArgumentTypeError(f"{what} must be finite and >= 0, got {text!r}")
    return values


def _mm_list(text: str) -> tuple[float, ...]:
    """Argparse type: comma-separated sizes [mm] -> sizes [m], each finite and >= 0."""
    return tuple(1e-3 * v for v in _nonnegative_list(text, float, "sizes [mm]"))


def _int_list(text: str) -> tuple[int, ...]:
    """Argparse type: comma-separated seeds, integers >= 0."""
    return _nonnegative_list(text, int, "seeds")


def _redundancy_args(p: argparse.ArgumentParser) -> None:
    from .studies.redundancy import CONTROLLERS as RED_CONTROLLERS

    _params(p)
    for name in ("dt", "duration", "trajectory"):
        _setting(p, name)
    p.add_argument("--sizes", type=_mm_list, default=None, metavar="MM[,MM...]",
                   help="assembly-error sizes [mm] (default 0,0.05,0.1,0.3,1)")
    p.add_argument("--seeds", type=_int_list, default=None, metavar="N[,N...]",
                   help="seeds of each size > 0 (default 0,1,2)")
    p.add_argument("--controllers", default=",".join(RED_CONTROLLERS),
                   help=f"comma-separated controllers (default {','.join(RED_CONTROLLERS)})")
    p.add_argument("--transmission", choices=["rigid", "compliant", "both"], default="both",
                   help="transmission cases (default both)")
    p.add_argument("--workers", type=int, default=1, metavar="N",
                   help="simulation processes (default 1)")
    p.add_argument("--quick", action="store_true",
                   help="short smoke version: 1 s runs, sizes 0,0.1,1 mm, seed 0, rigid only")
    p.add_argument("--engine", default=None, choices=ENGINES,
                   help="closed-loop engine (default: the one that runs the settings)")
    _out(p)
    _json_flag(p)


@command("redundancy", "why redundant actuation needs force control: internal force against "
         "assembly-error size, per controller", _redundancy_args)
def _redundancy(args: argparse.Namespace) -> int:
    from .description.urdf import robot_fingerprint
    from .options import CONTROLLERS as ALL_CONTROLLERS
    from .report.figures import REDUNDANCY_FIGURES, redundancy_figures
    from .studies.redundancy import SEEDS, SIZES, redundancy_study

    controllers = tuple(c.strip() for c in args.controllers.split(",") if c.strip())
    bad = [c for c in controllers if c not in ALL_CONTROLLERS]
    if bad or not controllers:
        raise SettingError("controllers", f"expected some of {ALL_CONTROLLERS}, got "
                           f"{args.controllers!r}")
    if args.workers < 1:
        raise SettingError("workers", f"expected an integer >= 1, got {args.workers}")
    quick = args.quick
    sizes = args.sizes or ((0.0, 0.1e-3, 1e-3) if quick else SIZES)
    seeds = args.seeds or ((0,) if quick else SEEDS)
    cases = {"rigid": (False,), "compliant": (True,), "both": (False, True)}[
        "rigid" if quick and args.transmission == "both" else args.transmission]
    over = {"duration": 1.0} if quick and args.duration is None else {}
    robot = _robot(args)
    base = _settings(args, **over)
    folder = _staged(args, "redundancy", REDUNDANCY_FIGURES)
    with folder or contextlib.nullcontext():
        study = redundancy_study(robot, base, controllers=controllers, sizes=sizes,
                                 seeds=seeds, compliance=cases, workers=args.workers,
                                 engine=args.engine)
        return _present(args, study, folder, figures=redundancy_figures,
                        fingerprint=robot_fingerprint(robot), wrote=True)


# --------------------------------------------------------------------------- identify
def _identify_args(p: argparse.ArgumentParser) -> None:
    _params(p)
    p.add_argument("--partitions", default=None, type=argtype(PARTITION, as_list=True),
                   help="fuzzy sets per input (2-50), five counts or one for all, e.g. "
                        "3,3,3,3,3 or 5 (default: the project's)")
    p.add_argument("--method", default="rls", choices=["rls", "ls"])
    p.add_argument("--search", action="store_true",
                   help="score candidate partitions and priors on the validation set (the "
                        "default's choice; about 70 fits)")
    p.add_argument("--train-trajectory", action="append", default=[], metavar="FILE",
                   help="a TOML/CSV trajectory file added to the training set (repeatable)")
    p.add_argument("--test-trajectory", action="append", default=[], metavar="FILE",
                   help="a TOML/CSV trajectory file added to the held-out test set "
                        "(repeatable)")
    p.add_argument("--data", action="append", default=[], metavar="FILE",
                   help="a measured log (CSV or Parquet: t, x..beta or s1..s6, F1..F6 or "
                        "i1..i6; units in brackets in the header) to fit on (repeatable); "
                        "fits the physics, LPV T-S, T-S and affine models on it")
    p.add_argument("--test-data", action="append", default=[], metavar="FILE",
                   help="a measured log held out for scoring (repeatable; with --data)")
    p.add_argument("--filter-window", type=argtype(FILTER_WINDOW),
                   default=FILTER_WINDOW.default,
                   help="Savitzky-Golay window of the logs' rates and accelerations [samples, "
                        "odd] (default 15: -3 dB at 14 Hz at 200 Hz)")
    p.add_argument("--filter-order", type=argtype(FILTER_ORDER), default=3,
                   help="its polynomial order (default 3; 5 for fast excitations)")
    p.add_argument("--in-loop", dest="in_loop", action="store_true",
                   help="also run each identified model as branch 6's feed-forward and "
                        "feedback on a mismatched simulated plant (the reference trajectory; "
                        "without --data, the models are fitted on simulated logs of that "
                        "plant: a 10 s reference run and a 10 s excitation run); JSON key "
                        "'in_loop' (docs/identification.md)")
    p.add_argument("--tool-mass", dest="plant_tool_mass", default=None,
                   type=argtype(SETTINGS["tool_mass"]),
                   help="with --in-loop: the plant's tool at the platform origin [kg] "
                        "(default 10 %% of the platform mass)")
    p.add_argument("--friction-viscous", dest="plant_viscous", default=None,
                   type=argtype(SETTINGS["friction_viscous"]),
                   help="with --in-loop: the plant's viscous slider friction [N s/m] "
                        "(default 200)")
    p.add_argument("--friction-coulomb", dest="plant_coulomb", default=None,
                   type=argtype(SETTINGS["friction_coulomb"]),
                   help="with --in-loop: the plant's Coulomb slider friction [N] (default 5)")
    _out(p, "folder for the models and the Fig. 9 PNG")
    _json_flag(p)


def _identify_in_loop(args: argparse.Namespace, robot: Any,
                      parts: tuple[int, ...] | None) -> int:
    """``identify --in-loop``: the models on the mismatched plant's branch 6."""
    from .description.urdf import robot_fingerprint
    from .studies.identification import identify_from_data
    from .studies.identification_loop import (
        PLANT_COULOMB,
        PLANT_VISCOUS,
        DataAndLoop,
        PlantMismatch,
        in_loop_study,
    )

    plant = PlantMismatch(
        tool_mass=args.plant_tool_mass,
        friction_viscous=PLANT_VISCOUS if args.plant_viscous is None else args.plant_viscous,
        friction_coulomb=PLANT_COULOMB if args.plant_coulomb is None else args.plant_coulomb)
    folder = _staged(args, "identify", [])
    with folder or contextlib.nullcontext():
        data = (identify_from_data(robot, args.data, args.test_data, parts,
                                   window=args.filter_window, order=args.filter_order)
                if args.data else None)
        loop = in_loop_study(robot, plant, identified=None if data is None else {"data": data})
        return _present(args, DataAndLoop(data, loop), folder,
                        fingerprint=robot_fingerprint(robot))


@command("identify", "T-S fuzzy identification of the six driving forces (Sect. 3, Fig. 9)",
         _identify_args)
def _identify(args: argparse.Namespace) -> int:
    from .description.trajectory_file import file_trajectory_data, load_trajectory
    from .description.urdf import robot_fingerprint
    from .force_data import identification_sets, with_trajectories
    from .report.figures import IDENTIFICATION_FIGURES, identification_figures
    from .studies.identification import identification_study, partition_search

    robot = _robot(args)
    if args.search:
        return _present(args, partition_search(robot, method=args.method))
    parts = args.partitions
    if parts is not None and len(parts) == 1:
        parts = parts * 5
    if parts is not None and len(parts) != 5:
        raise SettingError("--partitions", f"expected one count or five (one per pose input "
                           f"x, y, z, alpha, beta), got {len(parts)}")
    if args.test_data and not args.data:
        raise SettingError("--test-data", "held-out logs need training logs: add --data FILE")
    for dest, flag in (("plant_tool_mass", "--tool-mass"), ("plant_viscous",
                       "--friction-viscous"), ("plant_coulomb", "--friction-coulomb")):
        if getattr(args, dest) is not None and not args.in_loop:
            raise SettingError(flag, "describes the in-loop plant: add --in-loop")
    if args.in_loop:
        if args.search:
            raise SettingError("--in-loop", "runs identified models; it does not take "
                               "--search")
        return _identify_in_loop(args, robot, parts)
    if args.data:
        from .studies.identification import identify_from_data

        folder = _staged(args, "identify", [])
        with folder or contextlib.nullcontext():
            study_d = identify_from_data(robot, args.data, args.test_data, parts,
                                         window=args.filter_window,
                                         order=args.filter_order)
            return _present(args, study_d, folder, fingerprint=robot_fingerprint(robot))
    folder = _staged(args, "identify", ["ts_models.npz", *IDENTIFICATION_FIGURES])
    with folder or contextlib.nullcontext():
        sets = None
        if args.train_trajectory or args.test_trajectory:
            sets = with_trajectories(identification_sets(robot), robot, *(
                [file_trajectory_data(load_trajectory(f, robot), robot) for f in files]
                for files in (args.train_trajectory, args.test_trajectory)))
        study = identification_study(robot, parts, args.method, sets=sets)
        return _present(args, study, folder, figures=identification_figures,
                        files=[_File("ts_models.npz", study.models.save, "model_file")],
                        fingerprint=robot_fingerprint(robot), text=_identification_text,
                        wrote=True)


def _identification_text(study: IdentificationStudy, data: dict) -> str:
    """What ``pusupu identify`` prints: the fit, the data sets, the RMSE table, the means."""
    sets = data["data"]
    mean = data["mean_rmse_N"]
    return "\n".join([
        f"T-S models: partitions {tuple(data['partitions'])}, {data['rules']} rules stored, "
        f"{data['parameters']} parameters per branch, method {study.method}, fit "
        f"{study.fit_s:.3f} s",
        "data: " + "; ".join(f"{r} {sum(p['samples'] for p in sets[r])} samples "
                             f"({', '.join(p['name'] for p in sets[r])})"
                             for r in ("train", "validation", "test"))
        + f"; training poses rank {sets['train_rank']}, condition number "
        f"{sets['train_condition_number']:.2f}",
        study.table(),
        f"test RMSE, mean over the branches: T-S {mean['ts']['test']:.3f} N, affine "
        f"{mean['affine']['test']:.3f} N (T-S gain {100 * study.gain_over_affine:.1f} %), "
        f"Kane static floor {mean['static']['test']:.3f} N",
        *("models that see the rates and accelerations, test RMSE mean: "
          + ", ".join(f"{m} {d['mean_rmse_N']['test']:.4f} N" for m, d in dyn.items())
          for dyn in [data.get("dynamic_models", {})] if dyn)])


# --------------------------------------------------------------------------- view
def _view_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("result", nargs="?", default=None, help="simulation result .npz")
    p.add_argument("--trajectory", type=argtype(SETTINGS["trajectory"]), default=None,
                   metavar="NAME|FILE", help=f"animate a desired trajectory instead of a "
                   f"result: one of {list(TRAJECTORIES)} or a TOML/CSV trajectory file")
    p.add_argument("--html", default=None, help="write a standalone HTML file instead")
    _option(p, FPS)
    _option(p, TIME_SCALE)
    _option(p, ARROWS)
    _option(p, MAGNIFY)
    _option(p, LOOP)
    p.add_argument("--force", action="store_true",
                   help="overwrite an HTML file pusupu did not write, and draw a result that "
                        "its folder's run manifest does not vouch for")
    p.add_argument("--host", default="127.0.0.1",
                   help="address the live viewer binds (default 127.0.0.1: this machine only; "
                        "any other address is reachable by others and warned about)")
    _option(p, PORT)
    _params(p)


def _stop(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


@command("view", "Meshcat animation of a result or a trajectory (server or standalone HTML)",
         _view_args)
def _view(args: argparse.Namespace) -> int:
    from .description.trajectory import desired_trajectory
    from .description.trajectory_file import (
        file_trajectory_data,
        is_trajectory_file,
        load_trajectory,
    )
    from .visualization import export_html, load_result, serve
    from .visualization.static_html import COMMANDS_VAR

    if args.html:
        check_output_file(args.html, inputs=(args.result, args.params), force=args.force,
                          marker=COMMANDS_VAR.encode())
    robot = _robot(args)
    if args.result:
        r = load_result(args.result, robot, check_manifest=not args.force)
        data = (r.t, r.pose, r.forces_actual, r.forces_theory)
        run, controller = Path(args.result).name, r.controller or ""
    else:
        name = args.trajectory or "reference"
        tr = (file_trajectory_data(load_trajectory(name, robot), robot)
              if is_trajectory_file(name) else desired_trajectory(robot, name))
        data = (tr.t, tr.pose, None, None)
        run, controller = f"trajectory {name}", "none (the desired motion)"
    if args.html:
        info = export_html(robot, *data, fps=args.fps, time_scale=args.time_scale,
                           path=args.html, arrows=args.arrows, magnify=args.magnify,
                           loop=args.loop, run=run, controller=controller)
        print(f"{info.path}: {info.size_bytes / 1e6:.2f} MB, {info.frames} frames, "
              f"{info.duration_s:.2f} s")
        return 0
    # A terminating signal (`timeout`, a service manager, a closed terminal) must still close
    # the server: turn it into the Ctrl-C path that serve() cleans up after. (A hard kill is
    # covered by the server itself: it exits with its parent.)
    previous = {sig: signal.signal(sig, _stop) for sig in (signal.SIGTERM, signal.SIGHUP)}
    try:
        serve(robot, *data, fps=args.fps, time_scale=args.time_scale, host=args.host,
              port=args.port, arrows=args.arrows, magnify=args.magnify, loop=args.loop,
              run=run, controller=controller)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


# --------------------------------------------------------------------------- reproduce
def _reproduce_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="reproduction", help="output folder (replaced as a whole "
                   "when it holds only an earlier report; default: reproduction)")
    _force(p)
    p.add_argument("--quick", action="store_true", help="short smoke version (1 s runs)")
    p.add_argument("--engine", default=None, choices=ENGINES,
                   help=f"closed-loop engine (default {DEFAULT_ENGINE})")
    _setting(p, "trajectory", help="desired path of the closed-loop stages (controllers, delay, "
             "claim map): a shipped trajectory or a TOML/CSV file")
    _params(p)
    p.add_argument("--calibration", default=None, metavar="DIR",
                   help="the folder of a finished 'pusupu calibrate' run, for the report's "
                   "section 'Which explanation of Table 1 survives' (default: none)")
    _json_flag(p, "print results.json to stdout")


@command("reproduce", "the whole paper reproduction: report.md, index.html, results.json",
         _reproduce_args)
def _reproduce(args: argparse.Namespace) -> int:
    from .report import REPORT_FILES, write_report
    from .report.calibration_section import read_calibration
    from .report.stage_figures import StageFigures
    from .studies.reproduction import reproduce

    def say(line: str) -> None:
        print(line, file=sys.stderr if args.json else sys.stdout, flush=True)

    if args.calibration is not None:
        read_calibration(args.calibration)  # a bad folder fails before the run
    folder = OutputFolder(args.out, "reproduce", force=args.force, inputs=(args.params,),
                          planned=REPORT_FILES)
    robot = _robot(args)
    with folder, StageFigures(robot, folder.path, args.quick, folder.run_id) as early:
        rep = reproduce(robot, quick=args.quick, progress=say, engine=args.engine,
                        trajectory=args.trajectory, on_stage=early)
        results = write_report(rep, folder, progress=say, calibration=args.calibration,
                               early=early)
    if args.json:
        _print_json(results)
    return 0


# --------------------------------------------------------------------------- sweep
def _cluster_options(p: argparse.ArgumentParser) -> None:
    """``--workers N`` (a local Dask cluster) or ``--scheduler ADDRESS`` (a running one)."""
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=argtype(WORKERS), default=None, metavar="N",
                       help=WORKERS.help)
    where.add_argument("--scheduler", type=argtype(SCHEDULER), default=None,
                       metavar="tcp://HOST:PORT",
                       help="address of a running Dask scheduler instead of a local cluster")


def _sweep_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", help="SPEC TOML file (docs/sweep.md)")
    _cluster_options(p)
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (default: [sweep] out, else <SPEC stem>-sweep)")
    p.add_argument("--force", action="store_true", help="write into a folder that is not a "
                   "sweep's even where it holds files with the sweep's names")
    p.add_argument("--format", choices=TABLE_FORMATS, default=None,
                   help="table format (default: [sweep] format, else parquet)")
    p.add_argument("--dashboard", action="store_true",
                   help="serve the Dask dashboard and print its link (needs bokeh)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _json_flag(p, "print the summary as JSON")


@command("sweep", "robustness sweep on dask.distributed: one closed-loop run per SPEC point",
         _sweep_args)
def _sweep(args: argparse.Namespace) -> int:
    from .sweep import handle

    return handle(args)


# --------------------------------------------------------------------------- calibrate
def _calibrate_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", help="calibration SPEC TOML file (docs/calibration.md, "
                   "examples/calibration.toml)")
    _cluster_options(p)
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (default: [calibration] out, else <SPEC stem>-calibration); "
                   "a rerun into it resumes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _json_flag(p, "print the result as JSON")


@command("calibrate", "which explanation of Table 1 survives: hypotheses fitted to the paper's "
         "numbers, with profiles and a positive control", _calibrate_args)
def _calibrate(args: argparse.Namespace) -> int:
    from .calibration import run_calibration

    result = run_calibration(args.spec, workers=args.workers, scheduler=args.scheduler,
                             out=args.out, progress=not args.quiet)
    if args.json:
        _print_json(result.to_dict())
        return 0
    print(result.table())
    print(f"\n{result.conclusion()}\n\npositive control:\n{result.control_table()}")
    print(f"\n{result.out_dir}: {result.computed} points computed, {result.reused} reused, "
          f"{result.wall_s:.1f} s")
    return 0


# --------------------------------------------------------------------------- workspace
#: The command line's grids (finer than the report's): volume cells per axis, slice cells.
WORKSPACE_CELLS = 48
WORKSPACE_SLICE_CELLS = 101


#: Grid sizes and what-if bounds of `pusupu workspace`. A volume pose peaks at 1.6-2.7 kB
#: (tracemalloc, 20^3 and 30^3 grids, 2026-12-15): at most 100^3 poses, about 2 GB.
CELLS = Option("cells", int, WORKSPACE_CELLS, help="cells per axis of the volume grid",
               minimum=2, maximum=100)
SLICE_CELLS = Option("slice_cells", int, WORKSPACE_SLICE_CELLS,
                     help="cells per side of each slice", minimum=2, maximum=500)
ACCEL = Option("accel", float, 1.0, "m/s^2", "acceleration of the peak-force map", minimum=0.0)
MAX_JOINT_ANGLE = Option("max_joint_angle", float, None, "deg", "what-if bound on every U-joint "
                         "and hinge articulation (the parameters have none)", minimum=0.0,
                         strict=True, maximum=180.0, optional=True)


def _workspace_args(p: argparse.ArgumentParser) -> None:
    _params(p)
    _out(p, "folder for the figures and workspace.json")
    _option(p, CELLS, metavar="N")
    _option(p, SLICE_CELLS, metavar="N")
    _option(p, ACCEL, metavar="A")
    _option(p, MAX_JOINT_ANGLE, metavar="DEG")
    _json_flag(p)


@command("workspace", "reachable workspace, conditioning and force maps; the paper's literal "
         "layout beside ours", _workspace_args)
def _workspace(args: argparse.Namespace) -> int:
    from .description.urdf import robot_fingerprint
    from .report.figures import WORKSPACE_FIGURES, workspace_figures
    from .studies.workspace import workspace_study

    robot = _robot(args)
    folder = _staged(args, "workspace", ["workspace.json", *WORKSPACE_FIGURES])
    with folder or contextlib.nullcontext():
        study = workspace_study(robot, volume_cells=args.cells, slice_cells=args.slice_cells,
                                accel=args.accel, max_joint_angle_deg=args.max_joint_angle)
        return _present(args, study, folder, figures=workspace_figures,
                        json_file="workspace.json", fingerprint=robot_fingerprint(robot),
                        text=_workspace_text, wrote=True)


def _workspace_text(study: WorkspaceStudy, data: dict) -> str:
    """What ``pusupu workspace`` prints: the table, the two sentences, the grid's speed."""
    sp = study.speed
    return "\n".join([
        study.table(), "", *study.sentences(),
        f"\n{study.poses} poses in {study.wall_s:.2f} s; volume grid "
        f"{study.volume_cells}^3: {sp.get('classify_poses_per_s', 0.0):.0f} poses/s "
        f"classified, {sp.get('maps_poses_per_s', 0.0):.0f} poses/s with the force maps of "
        f"the valid ones"])


# --------------------------------------------------------------------------- bench
def _bench_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="smaller sizes, fewer repeats")
    p.add_argument("--only", default=None, type=argtype(BENCH, as_list=True),
                   help=f"comma list of {','.join(BENCH_MODULES)}")
    _json_flag(p, "print JSON with stable keys")


@command("bench", "benchmark harness: medians and ratios against floors measured in the run",
         _bench_args)
def _bench(args: argparse.Namespace) -> int:
    from .bench import run as bench_run

    results = bench_run.run_all(quick=args.quick, only=args.only)
    flat = {k: v for r in results.values() for k, v in r.items() if k != "bench_wall_s"}
    flat["quick"] = args.quick
    if args.json:
        _print_json(flat)
        return 0
    for module, numbers in results.items():
        print(f"{module} ({numbers['bench_wall_s']:.1f} s)")
        for key, value in numbers.items():
            if key != "bench_wall_s":
                print(f"  {key:<34} {value:.4g}" if isinstance(value, float)
                      else f"  {key:<34} {value}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered sub-command."""
    parser = argparse.ArgumentParser(
        prog="pusupu", description="Dynamics and force/position hybrid control of the 6PUS-UPU "
        "redundantly actuated robot. `pusupu reproduce` runs the whole paper reproduction.")
    parser.add_argument("--version", action="version", version=f"pusupu {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (handler, builder, help_text) in _COMMANDS.items():
        sp = sub.add_parser(name, help=help_text, description=help_text)
        builder(sp)
        sp.set_defaults(handler=handler)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pusupu`` command; returns the exit code.

    0 done; 1 a check failed; 2 a bad argument (argparse names it) or a named error
    (:class:`~pusupu.errors.PusupuError`, one line on stderr); 130 interrupted (Ctrl-C);
    141 stdout closed early (``pusupu ... | head``).
    """
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a bad argument that argparse reported
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    try:
        return int(args.handler(args))
    except PusupuError as exc:
        print(f"pusupu {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pusupu {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # Later writes (the interpreter's final flush) must not raise again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
