"""The ``pusupu sweep`` sub-command: argument builder and handler for :mod:`pusupu.cli`."""

from __future__ import annotations

import argparse
import json

from .spec import TABLE_FORMATS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``pusupu sweep`` arguments to ``parser``."""
    parser.add_argument("spec", help="SPEC TOML file (docs/sweep.md)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="worker processes of a local Dask cluster (default: CPU count)")
    where.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                       help="address of a running Dask scheduler instead of a local cluster")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="output folder (default: [sweep] out, else <SPEC stem>-sweep)")
    parser.add_argument("--format", choices=TABLE_FORMATS, default=None,
                        help="table format (default: [sweep] format, else parquet)")
    parser.add_argument("--dashboard", action="store_true",
                        help="serve the Dask dashboard and print its link (needs bokeh)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def handle(args: argparse.Namespace) -> int:
    """Run the sweep of ``args``; exit code 0, or 1 when some point's task failed.

    Unstable points (diverged or raised) are results, not failures.
    """
    from .runner import run_sweep

    res = run_sweep(args.spec, workers=args.workers, scheduler=args.scheduler, out=args.out,
                    progress=not args.quiet, dashboard=args.dashboard,
                    table_format=args.format)
    if args.json:
        print(json.dumps({"name": res.spec.name, "points": res.n_points,
                          "distinct": res.n_unique, "submitted": res.submitted,
                          "reused": res.reused, "failed": res.failed,
                          "unstable": res.unstable, "wall_s": res.wall_s,
                          "table": str(res.table_path),
                          "plots": [str(p) for p in res.plot_paths],
                          "dashboard": res.dashboard_link}, indent=2, sort_keys=True))
    else:
        print(res.summary())
    return 0 if res.failed == 0 else 1


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry point: ``python -m pusupu.sweep SPEC.toml ...``."""
    import sys

    from ..errors import PusupuError

    parser = argparse.ArgumentParser(prog="pusupu sweep", description=__doc__)
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return handle(args)
    except PusupuError as exc:
        print(f"pusupu sweep: error: {exc}", file=sys.stderr)
        return 2
