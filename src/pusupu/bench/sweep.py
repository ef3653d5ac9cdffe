"""Benchmarks of the Dask sweep runner: throughput with 1 and 2 workers, overhead per point.

The points are closed-loop runs (force-PI and fuzzy-PI, Smith predictor, delays 0.05-0.2 s) of
``DURATION`` simulated seconds. Each cluster is started and warmed up (imports, the T–S fit
cached on every worker) before its clock starts, so the numbers are steady-state throughput.
Before a time counts, its results are checked: every point stable, the 1- and 2-worker runs
bit-identical, and equal to the in-process runs to ``SERIAL_RTOL``.

* ``sweep_points_per_s_1w`` / ``_2w``: points finished per wall second, stored included.
* ``sweep_scaling_2w_over_1w``: their ratio (2.0 is perfect on two cores).
* ``sweep_point_s``: a point's own run time in-process (mean) [s]; ``sweep_point_worker_s``:
  the same measured inside the worker.
* ``sweep_overhead_per_point_s``: 1-worker wall per point minus the worker's own time per point
  (scheduling, serialisation, result transfer, the atomic store write) [s], and
  ``sweep_overhead_ratio``: that over the point's own time [-].
* ``sweep_wall_over_inprocess_1w``: 1-worker wall per point over the in-process time per point
  [-]; besides the overhead it includes the worker's single-threaded BLAS (Dask's nanny sets
  OMP/OPENBLAS_NUM_THREADS=1), which is why a point can be slower on a worker than in-process.

Without the ``sweep`` extra (dask.distributed) only ``sweep_available = 0`` is reported, as
the MuJoCo benchmark does without MuJoCo: a plain ``pip install pusupu`` runs ``pusupu bench``.

Run ``pusupu bench --only sweep [--quick]``; :func:`run` returns the numbers.
"""

from __future__ import annotations

import logging
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from pusupu.sweep import (
    PointStore,
    compute_points,
    expand_points,
    local_cluster,
    parse_spec,
    run_point,
)
from pusupu.sweep.spec import TIMING_METRICS

DURATION = 1.0  # [s] simulated time of one point
SERIAL_RTOL = 1e-9  # [-] in-process (multi-threaded BLAS) vs worker (single-threaded) results
SERIAL_ATOL = 1e-12  # [N, m] the closure residual (~1e-11 m) is round-off: compare absolutely


def bench_points(n: int, duration: float = DURATION):
    """``n`` points (n/2 delays x 2 controllers) of ``duration`` seconds."""
    delays = np.linspace(0.05, 0.2, max(1, n // 2)).tolist()
    spec = parse_spec({"sweep": {"name": "bench", "controller": ["force-pi", "fuzzy-pi"]},
                       "fixed": {"duration": duration, "smith": True},
                       "parameters": {"delay": {"values": delays}}})
    return expand_points(spec)


def _deterministic(metrics: dict) -> dict:
    return {k: v for k, v in metrics.items() if k not in TIMING_METRICS}


def time_cluster(points, n_workers: int, rounds: int = 1) -> tuple[float, float, dict]:
    """Best wall [s] of the sweep on a fresh warmed-up LocalCluster, its start [s], results."""
    from distributed import Client

    t0 = time.perf_counter()
    cluster = local_cluster(n_workers, silence_logs=logging.CRITICAL)  # what run_sweep starts
    client = Client(cluster)
    try:
        client.wait_for_workers(n_workers, timeout=120)
        for p in {p.settings.controller: p for p in points}.values():
            client.run(run_point, p)  # warm every worker: imports, each controller's T–S fit
        start = time.perf_counter() - t0
        wall = math.inf
        for _ in range(rounds):  # best of: other processes on the machine only add time
            with tempfile.TemporaryDirectory() as tmp:
                t1 = time.perf_counter()
                res, failures = compute_points(client, points, PointStore(Path(tmp)),
                                             progress=False, timeout=600)
                took = time.perf_counter() - t1
                assert not failures, failures
                if took < wall:
                    wall, results = took, res
    finally:
        client.close()
        cluster.close()
    assert len(results) == len(points)
    assert all(r.stable for r in results.values())
    return wall, start, results


def _timed(point) -> float:
    t0 = time.perf_counter()
    run_point(point)
    return time.perf_counter() - t0


def run(quick: bool = False) -> dict:
    """All sweep numbers, with stable keys; only ``sweep_available = 0`` without Dask."""
    try:
        import distributed  # noqa: F401  (the sweep extra)
    except ImportError:
        return {"sweep_available": 0.0}
    n = 8 if quick else 16
    points = bench_points(n)
    for p in {p.settings.controller: p for p in points}.values():
        run_point(p)  # warm up in-process
    serial = {p.key: run_point(p) for p in points}
    t_serial = [min(_timed(p) for _ in range(1 if quick else 3)) for p in points]
    rounds = 1 if quick else 3
    wall1, start1, res1 = time_cluster(points, 1, rounds)
    wall2, start2, res2 = time_cluster(points, 2, rounds)
    for p in points:
        a, b, s = res1[p.key], res2[p.key], serial[p.key]
        assert _deterministic(a.metrics) == _deterministic(b.metrics)
        da, ds = _deterministic(a.metrics), _deterministic(s.metrics)
        assert all(math.isclose(da[k], ds[k], rel_tol=SERIAL_RTOL, abs_tol=SERIAL_ATOL)
                   for k in ds), p.label()
    worker_s = float(np.mean([r.wall_s for r in res1.values()]))  # of the best round
    point_s = float(np.mean(t_serial))
    overhead = wall1 / n - worker_s
    return {
        "sweep_available": 1.0,
        "sweep_points": n,
        "sweep_point_duration_s": DURATION,
        "sweep_point_s": point_s,
        "sweep_point_worker_s": worker_s,
        "sweep_points_per_s_serial": n / float(np.sum(t_serial)),
        "sweep_points_per_s_1w": n / wall1,
        "sweep_points_per_s_2w": n / wall2,
        "sweep_scaling_2w_over_1w": wall1 / wall2,
        "sweep_wall_per_point_1w_s": wall1 / n,
        "sweep_overhead_per_point_s": overhead,
        "sweep_overhead_ratio": overhead / worker_s,
        "sweep_wall_over_inprocess_1w": (wall1 / n) / point_s,
        "sweep_cluster_start_1w_s": start1,
        "sweep_cluster_start_2w_s": start2,
    }
