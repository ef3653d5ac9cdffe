"""The ``pusupu`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

import numpy as np

from .errors import PusupuError

Handler = Callable[[argparse.Namespace], int]
_COMMANDS: dict[str, tuple[Handler, Callable[[argparse.ArgumentParser], None], str]] = {}


def command(name: str, help_text: str):
    """Register a sub-command: decorate ``handler`` and give it an ``add_arguments`` later."""

    def wrap(handler: Handler) -> Handler:
        _COMMANDS[name] = (handler, lambda p: None, help_text)
        return handler

    return wrap


def arguments(name: str):
    """Attach an argument-builder to a registered sub-command."""

    def wrap(builder: Callable[[argparse.ArgumentParser], None]):
        handler, _, help_text = _COMMANDS[name]
        _COMMANDS[name] = (handler, builder, help_text)
        return builder

    return wrap


def _print_json(data: dict) -> None:
    print(json.dumps(data, indent=2, sort_keys=True, default=_json_default))


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


# --------------------------------------------------------------------------- info
@command("info", "robot parameters, home pose, workspace margins, reference trajectory ranges")
def _info(args: argparse.Namespace) -> int:
    from .robot import load_robot
    from .trajectory import reference_trajectory, validation_trajectory

    robot = load_robot(args.params)
    p = robot.params
    home = robot.home_pose
    rep = robot.workspace_report(home)
    mot = robot.motion(home)
    trajs = [reference_trajectory(robot), validation_trajectory(robot)]
    data = {
        "parameters": {
            "source": p.source,
            "geometry": p.geometry.__dict__,
            "inertia": p.inertia.__dict__,
            "motor": p.motor.__dict__,
            "controller": p.controller.__dict__,
        },
        "derived": {
            "total_moving_mass_kg": robot.total_mass,
            "force_per_amp_N_per_A": p.motor.force_per_amp,
            "reflected_rotor_inertia_kg": p.motor.reflected_inertia,
            "force_bound_N": p.motor.force_bound,
        },
        "home": {
            "pose": home,
            "sliders_m": mot.sliders[0],
            "link_elevation_deg": np.degrees(np.arcsin(-mot.n[0, :, 2])),
            "reach_margin_m": rep.reach_margin[0],
            "stroke_margin_m": np.minimum(rep.stroke_low[0], rep.stroke_high[0]),
            "cond_JH": float(rep.condition[0]),
        },
        "trajectories": {},
    }
    for tr in trajs:
        r = robot.workspace_report(tr.pose)
        m = robot.motion(tr.pose, tr.vel, tr.acc)
        data["trajectories"][tr.name] = {
            "samples": int(tr.t.size),
            "duration_s": tr.spec.duration,
            "ranges": tr.ranges(),
            "max_slider_speed_m_s": float(np.abs(m.sliders_dot).max()),
            "min_reach_margin_m": float(r.reach_margin.min()),
            "max_cond_JH": float(r.condition.max()),
        }
    if args.json:
        _print_json(data)
        return 0
    g = p.geometry
    print(f"6PUS-UPU robot ({p.source})")
    print(f"  link L = {g.link_length} m, rails on R_A = {g.rail_radius} m at "
          f"{list(g.rail_azimuths_deg)} deg, hinges on r = {g.platform_radius} m at "
          f"{list(g.hinge_azimuths_deg)} deg")
    print(f"  moving mass {robot.total_mass:.2f} kg; force per amp "
          f"{p.motor.force_per_amp:.1f} N/A; reflected rotor inertia "
          f"{p.motor.reflected_inertia:.1f} kg per slider")
    h = data["home"]
    print(f"home pose {np.array2string(home, precision=4)}")
    print(f"  sliders {np.array2string(h['sliders_m'], precision=4)} m")
    print(f"  link elevation {np.array2string(h['link_elevation_deg'], precision=2)} deg")
    print(f"  reach margin min {h['reach_margin_m'].min() * 1e3:.1f} mm, stroke margin min "
          f"{h['stroke_margin_m'].min() * 1e3:.1f} mm, cond(J_H) {h['cond_JH']:.3f}")
    for name, t in data["trajectories"].items():
        print(f"trajectory '{name}': {t['samples']} samples over {t['duration_s']} s")
        for k, (lo, hi) in t["ranges"].items():
            unit = "m" if k in ("x", "y", "z") else "rad"
            print(f"  {k:>5}: [{lo:+.4f}, {hi:+.4f}] {unit}")
        print(f"  max slider speed {t['max_slider_speed_m_s'] * 1e3:.1f} mm/s, min reach margin "
              f"{t['min_reach_margin_m'] * 1e3:.1f} mm, max cond(J_H) {t['max_cond_JH']:.3f}")
    return 0


@arguments("info")
def _info_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", default=None, help="parameter TOML file (default: shipped)")
    p.add_argument("--json", action="store_true", help="print JSON")


# --------------------------------------------------------------------------- check
#: Tolerances of `pusupu check` (relative force error, closure residual [m]).
CHECK_FORCE_TOL = 1e-9
CHECK_CLOSURE_TOL = 1e-10


@command("check", "Kane vs Pinocchio discrepancy and closure residuals; exit 1 past tolerance")
def _check(args: argparse.Namespace) -> int:
    from .dynamics import KaneModel, PinocchioModel
    from .robot import load_robot
    from .trajectory import reference_trajectory, validation_trajectory

    robot = load_robot(args.params)
    kane, pm = KaneModel(robot), PinocchioModel(robot)
    rng = np.random.default_rng(args.seed)
    box = np.array([0.05, 0.05, 0.05, 0.10, 0.10])
    n = args.samples
    random = (robot.home_pose + rng.uniform(-1, 1, (n, 5)) * box,
              rng.normal(size=(n, 5)) * np.array([0.05, 0.05, 0.05, 0.2, 0.2]),
              rng.normal(size=(n, 5)) * np.array([0.5, 0.5, 0.5, 2.0, 2.0]))
    sets = {"reference": reference_trajectory(robot), "validation": validation_trajectory(robot)}
    cases = {k: (t.pose, t.vel, t.acc) for k, t in sets.items()}
    cases["random"] = random
    report: dict = {"cases": {}}
    worst_f, worst_c = 0.0, 0.0
    for name, (p, v, a) in cases.items():
        rk, rp = kane.inverse_dynamics(p, v, a), pm.inverse_dynamics(p, v, a)
        rel = float(np.max(np.abs(rk.forces - rp.forces)) / np.max(np.abs(rp.forces)))
        n_err = float(np.max(np.abs(rk.internal_direction - rp.internal_direction)))
        res = pm.closure_residuals(*pm.full_state(p, v, a)).max_norms()
        report["cases"][name] = {
            "samples": int(p.shape[0]), "max_rel_force_error": rel,
            "max_internal_direction_error": n_err, "max_closure_residual_m": res[0],
            "max_closure_velocity_residual_m_s": res[1],
            "max_closure_acceleration_residual_m_s2": res[2],
            "max_abs_force_N": float(np.max(np.abs(rp.forces)))}
        worst_f, worst_c = max(worst_f, rel, n_err), max(worst_c, res[0])
    report["max_rel_force_error"] = worst_f
    report["max_closure_residual_m"] = worst_c
    report["tolerances"] = {"force": CHECK_FORCE_TOL, "closure_m": CHECK_CLOSURE_TOL}
    ok = worst_f < CHECK_FORCE_TOL and worst_c < CHECK_CLOSURE_TOL
    report["ok"] = ok
    if args.json:
        _print_json(report)
    else:
        for name, c in report["cases"].items():
            print(f"{name:>10}: {c['samples']:5d} states, max |u*| {c['max_abs_force_N']:.1f} N, "
                  f"Kane vs Pinocchio {c['max_rel_force_error']:.2e} (rel), closure "
                  f"{c['max_closure_residual_m']:.1e} m")
        print("OK" if ok else "FAILED: a discrepancy exceeds its tolerance")
    return 0 if ok else 1


@arguments("check")
def _check_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", default=None, help="parameter TOML file (default: shipped)")
    p.add_argument("--samples", type=int, default=200, help="random states (default 200)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random states")
    p.add_argument("--json", action="store_true", help="print JSON")


# --------------------------------------------------------------------------- bench
def _import_benchmarks():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    if not (root / "benchmarks" / "run.py").exists():
        from .errors import PusupuError

        raise PusupuError(f"benchmarks/ not found next to src/ ({root}); run from a source "
                          "checkout installed with `pip install -e .`")
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    from benchmarks import run as bench_run

    return bench_run


@command("bench", "benchmark harness: medians and ratios against floors measured in the run")
def _bench(args: argparse.Namespace) -> int:
    bench_run = _import_benchmarks()
    only = tuple(f"bench_{m}" for m in args.only.split(",")) if args.only else None
    results = bench_run.run_all(quick=args.quick, only=only)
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


@arguments("bench")
def _bench_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="smaller sizes, fewer repeats")
    p.add_argument("--only", default=None, help="comma list: dynamics,identification,simulation")
    p.add_argument("--json", action="store_true", help="print JSON with stable keys")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered sub-command."""
    parser = argparse.ArgumentParser(prog="pusupu", description=__doc__)
    from . import __version__

    parser.add_argument("--version", action="version", version=f"pusupu {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (handler, builder, help_text) in _COMMANDS.items():
        sp = sub.add_parser(name, help=help_text, description=help_text)
        builder(sp)
        sp.set_defaults(handler=handler)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pusupu`` command; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.handler(args))
    except PusupuError as exc:
        print(f"pusupu {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
