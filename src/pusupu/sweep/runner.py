"""Run a sweep on ``dask.distributed``: a local process cluster or an existing scheduler.

The client expands the SPEC into points (random draws included), skips the points already in
the output folder's store, submits the others (one task per point, named by its key), and
stores each result as it arrives. Then it writes the table and the figures. Dask reschedules
the tasks of a worker that dies; a point that diverges or raises is a result, not a failure.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

from ..errors import InputError, OutputError, PusupuError, SettingError
from ..io import atomic_write_text, check_not_input, check_writable_dir
from ..options import TABLE_FORMATS
from ..schema import SCHEDULER
from ..studies.claim_map import claim_conclusion
from .claim_plots import claim_map_figure, claim_rows
from .evaluate import run_point
from .plots import plot_path, plot_sweep
from .points import AnyPoint, expand_points
from .result import PointResult
from .spec import GridAxis, SweepSpec, load_spec
from .store import PointStore, table_rows, write_table

if TYPE_CHECKING:
    import pandas as pd
    from distributed import Client, LocalCluster


@dataclass(frozen=True)
class SweepResult:
    """What a sweep run did and wrote.

    Attributes:
        spec: The SPEC.
        out_dir: The output folder.
        table_path: The table file (``sweep.parquet`` or ``sweep.csv``).
        plot_paths: The figures (PNG).
        n_points: Rows of the table.
        n_unique: Distinct point keys (rows sharing every setting are computed once).
        submitted: Points computed in this run.
        reused: Points found in the store.
        failed: Points whose task failed outside the simulation (not stored; a rerun retries
            them), e.g. a worker that kept dying on them.
        unstable: Rows with ``stable = False`` (diverged or raised).
        wall_s: Wall time of the run [s].
        dashboard_link: The Dask dashboard address ("" when not asked or not available).
        frame: The table.
        conclusion: A claim map's conclusion (:func:`pusupu.studies.claim_map.claim_conclusion`;
            empty for other sweeps), also written to ``conclusion.md``.
    """

    spec: SweepSpec
    out_dir: Path
    table_path: Path
    plot_paths: tuple[Path, ...]
    n_points: int
    n_unique: int
    submitted: int
    reused: int
    failed: int
    unstable: int
    wall_s: float
    dashboard_link: str = ""
    frame: pd.DataFrame | None = field(default=None, repr=False)
    conclusion: tuple[str, ...] = ()

    def summary(self) -> str:
        """One paragraph for the terminal."""
        lines = [f"sweep '{self.spec.name}': {self.n_points} points ({self.n_unique} distinct), "
                 f"{self.submitted} computed, {self.reused} reused, {self.unstable} unstable, "
                 f"{self.failed} failed, {self.wall_s:.1f} s",
                 f"  table: {self.table_path}"]
        lines += [f"  plot:  {p}" for p in self.plot_paths]
        lines += [f"  {c}" for c in self.conclusion]
        return "\n".join(lines)


class SchedulerError(PusupuError, ConnectionError):
    """The Dask scheduler address is malformed, or no scheduler answers there.

    Attributes:
        address: The address given.
    """

    def __init__(self, address: str, message: str):
        super().__init__(f"scheduler {address!r}: {message}")
        self.address = address


class SweepInterrupted(KeyboardInterrupt):
    """The sweep was interrupted (Ctrl-C); the finished points are stored.

    A :class:`KeyboardInterrupt` (not an error: ``except Exception`` does not swallow it).

    Attributes:
        stored: Points of this sweep in the store (finished before and during this run).
        total: Distinct points of the sweep.
        out_dir: The output folder (rerunning the same command resumes from its store).
    """

    def __init__(self, stored: int, total: int, out_dir: Path):
        super().__init__(f"interrupted: {stored} of {total} points stored in {out_dir}")
        self.stored = stored
        self.total = total
        self.out_dir = out_dir


#: Seconds to wait for a scheduler to answer before giving up.
CONNECT_TIMEOUT_S = 10.0


def check_scheduler_address(address: str) -> str:
    """``address`` if it reads ``scheme://host:port`` (:data:`pusupu.schema.SCHEDULER`).

    Raises:
        SchedulerError: Another shape (e.g. no port, a port outside 1-65535).
    """
    try:
        return str(SCHEDULER.check(address))
    except SettingError as exc:
        raise SchedulerError(str(address), exc.reason) from None


def default_out_dir(spec_path: str | Path, spec: SweepSpec) -> Path:
    """``[sweep] out`` of the SPEC, else ``<SPEC folder>/<SPEC stem>-sweep``."""
    if spec.out is not None:
        return spec.out
    p = Path(spec_path)
    return p.with_name(f"{p.stem}-sweep")


#: Dask settings of the local cluster's workers. The statistical profiler samples the task
#: thread every 10 ms and takes the GIL to walk its stack: ~20 % of a pure-Python simulation.
WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


def local_cluster(n_workers: int | None = None, dashboard: bool = False,
                  silence_logs: int | None = None) -> LocalCluster:
    """A ``LocalCluster`` of single-threaded worker processes with :data:`WORKER_CONFIG`.

    Args:
        n_workers: Worker processes (default: the CPU count).
        dashboard: Serve the dashboard on 127.0.0.1:8787 (or the next free port).
        silence_logs: Logging level of the cluster's messages (default: ``logging.ERROR``).
    """
    import dask
    from distributed import LocalCluster

    n = n_workers if n_workers is not None else (os.cpu_count() or 1)
    with dask.config.set(WORKER_CONFIG):  # nannies pass the config on to their workers
        # The scheduler's HTTP server (the dashboard's) on loopback only; without a dashboard
        # on a free port, so that a second cluster does not warn that 8787 is taken.
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                            dashboard_address="127.0.0.1:8787" if dashboard else None,
                            scheduler_kwargs=None if dashboard else {
                                "dashboard": False, "dashboard_address": "127.0.0.1:0"},
                            silence_logs=logging.ERROR if silence_logs is None else silence_logs)


def _start_client(workers: int | None, scheduler: str | None, dashboard: bool
                  ) -> tuple[Client, LocalCluster | None]:
    """A client on ``scheduler``, or on a new :func:`local_cluster` of ``workers`` processes."""
    from distributed import Client

    if scheduler is not None:
        check_scheduler_address(scheduler)
        try:
            return Client(scheduler, timeout=CONNECT_TIMEOUT_S), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise SchedulerError(scheduler, f"no scheduler answered within "
                                 f"{CONNECT_TIMEOUT_S:g} s ({type(exc).__name__}: {exc})"
                                 ) from None
    with _workers_ignore_sigint():
        cluster = local_cluster(workers, dashboard)
    return Client(cluster), cluster


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Client]:
    """A client on ``scheduler`` or on a new :func:`local_cluster`, closed quietly after use.

    Raises:
        SchedulerError: A malformed or unreachable scheduler address.
    """
    client, cluster = _start_client(workers, scheduler, False)
    try:
        yield client
    finally:
        _close_quietly(client, cluster)


@contextlib.contextmanager
def _workers_ignore_sigint() -> Iterator[None]:
    """Start worker processes with SIGINT ignored.

    Ctrl-C reaches the terminal's whole process group; only this process should act on it (it
    stops the cluster).
    """
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: signals are not ours to change
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


_LOGGERS = ("distributed", "tornado", "asyncio")


def _silence_logs() -> None:
    """Mute Dask's loggers in this process (run on the workers and nannies before shutdown)."""
    for name in _LOGGERS:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def _close_quietly(client: Client | None, cluster: LocalCluster | None) -> None:
    """Close our client and local cluster without Dask's shutdown noise.

    A worker whose heartbeat is in flight while it closes logs the failure as an error with a
    traceback (a race inside Dask, seen about once in five interrupted sweeps on a loaded
    machine): the cluster's processes are muted first, then closed.
    """
    levels = {n: logging.getLogger(n).level for n in _LOGGERS}
    _silence_logs()
    try:
        with contextlib.suppress(Exception):
            if client is not None and cluster is not None:
                client.run(_silence_logs)
                client.run(_silence_logs, nanny=True)
        with contextlib.suppress(Exception):
            if client is not None:
                client.close(timeout=5)
        with contextlib.suppress(Exception):
            if cluster is not None:
                cluster.close(timeout=10)
    finally:
        for name, level in levels.items():
            logging.getLogger(name).setLevel(level)


def _dashboard(client: Client) -> str:
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return ""
    return str(client.dashboard_link or "")


def compute_points(client: Client, points: Sequence[AnyPoint], store: PointStore,
                   progress: bool = True, timeout: float | None = None,
                   on_result: Callable[[PointResult], None] | None = None
                   ) -> tuple[dict[str, PointResult], dict[str, str]]:
    """Run ``points`` (distinct keys) on ``client``; store each result as it completes.

    Args:
        client: A connected Dask client.
        points: Points to compute, with distinct keys.
        store: Where finished points go.
        progress: Show a progress bar (tqdm) on stderr.
        timeout: Give up when no point finishes for this long [s] (``None``: wait forever).
        on_result: Called with each stored result, in completion order.

    Returns:
        The results by key, and the tasks that failed outside the simulation (e.g. a worker
        that kept dying on them): point key -> the error.

    Raises:
        TimeoutError: ``timeout`` passed with points outstanding.
    """
    from distributed import as_completed

    if not points:
        return {}, {}
    # Task names from the point keys: resubmitting an identical point on a shared scheduler
    # reuses its computation.
    futures = client.map(run_point, list(points), key=[f"pusupu-point-{p.key}" for p in points],
                         pure=False)
    results: dict[str, PointResult] = {}
    failures: dict[str, str] = {}
    by_task = {f.key: p.key for f, p in zip(futures, points, strict=True)}
    bar = tqdm(total=len(points), desc="sweep", unit="pt", disable=not progress,
               file=sys.stderr, mininterval=0.5)
    try:
        for fut, res in as_completed(futures, with_results=True, raise_errors=False,
                                     timeout=timeout):
            if fut.status == "error" or not isinstance(res, PointResult):
                exc = res[1] if isinstance(res, tuple) and len(res) > 1 else res
                failures[by_task[fut.key]] = f"{type(exc).__name__}: {exc}"
            else:
                store.put(res)
                results[res.key] = res
                if on_result is not None:
                    on_result(res)
            bar.update(1)
    finally:
        bar.close()
        for f in futures:
            f.release()
    return results, failures


def run_sweep(spec_path: str | Path, workers: int | None = None, scheduler: str | None = None,
              out: str | Path | None = None, progress: bool = True, dashboard: bool = False, *,
              table_format: str | None = None, client: Client | None = None,
              timeout: float | None = None,
              on_result: Callable[[PointResult], None] | None = None,
              force: bool = False) -> SweepResult:
    """Run (or resume) the sweep of a SPEC file.

    Args:
        spec_path: The SPEC TOML file.
        workers: Worker processes of the local cluster (default: the CPU count); one thread
            each.
        scheduler: Address of a running scheduler, e.g. ``"tcp://10.0.0.5:8786"``, instead of a
            local cluster.
        out: Output folder (default: ``[sweep] out``, else ``<SPEC stem>-sweep`` next to it).
        progress: Show a progress bar on stderr.
        dashboard: Serve the Dask dashboard and print its link (needs ``bokeh``).
        table_format: ``"parquet"`` or ``"csv"`` (default: ``[sweep] format``).
        client: An existing Dask client to use (then ``workers``/``scheduler`` must be unset).
        timeout: Fail when no point finishes for this long [s] (default: wait).
        on_result: Called with each newly computed result as it is stored.
        force: Write into an existing folder that is not a sweep's (it has no ``points``
            store) even where it holds files with the sweep's names.

    Returns:
        The run's summary with the table.

    Raises:
        SpecError: A bad SPEC (the message names the key).
        InputError: Conflicting arguments.
        OutputError: The output folder is a file, unwritable, an input, or a folder of other
            files with the sweep's file names (without ``force``).
        SchedulerError: A malformed or unreachable scheduler address.
        SweepInterrupted: Ctrl-C; the finished points are stored (rerun to resume).
        TimeoutError: ``timeout`` passed with points outstanding (the finished ones are stored).
    """
    t0 = time.perf_counter()
    given = [n for n, v in (("workers", workers), ("scheduler", scheduler), ("client", client))
             if v is not None]
    if len(given) > 1:
        raise InputError(f"give at most one of workers, scheduler and client (got {given})")
    if workers is not None and workers < 1:
        raise InputError(f"workers: expected an integer >= 1, got {workers!r}")
    if table_format is not None and table_format not in TABLE_FORMATS:
        raise InputError(f"table format: expected one of {list(TABLE_FORMATS)}, got "
                         f"{table_format!r}")
    if scheduler is not None:
        check_scheduler_address(scheduler)
    spec = load_spec(spec_path)
    points = expand_points(spec)
    out_dir = Path(out) if out is not None else default_out_dir(spec_path, spec)
    fmt = table_format or spec.table_format
    check_output_dir(out_dir, spec, fmt, inputs=(spec_path, spec.params_file), force=force)
    store = PointStore(out_dir / "points")
    unique = list({p.key: p for p in points}.values())
    results = store.get_many((p.key for p in unique), quarantine=True)
    todo = [p for p in unique if p.key not in results]
    reused = len(results)
    failures: dict[str, str] = {}
    link = ""
    if todo:
        own = client is None
        cluster = None
        try:
            if own:
                client, cluster = _start_client(workers, scheduler, dashboard)
            assert client is not None
            if dashboard:
                link = _dashboard(client)
                print(f"dashboard: {link}" if link else
                      "dashboard: not available (pip install 'bokeh>=3.1')", flush=True)
            new, failures = compute_points(client, todo, store, progress=progress,
                                         timeout=timeout, on_result=on_result)
            results.update(new)
        except KeyboardInterrupt:
            if own:
                _close_quietly(client, cluster)
                own = False
            stored = len(store.keys() & {p.key for p in unique})
            raise SweepInterrupted(stored, len(unique), out_dir) from None
        finally:
            if own:
                _close_quietly(client, cluster)
    if spec.text:
        atomic_write_text(out_dir / "spec.toml", spec.text)
    rows = table_rows(points, results, spec.metrics, failures)
    table_path, frame = write_table(rows, out_dir, fmt)
    plots = tuple(plot_sweep(frame, p, spec, out_dir) for p in spec.plots)
    conclusion: tuple[str, ...] = ()
    if _claim_map(spec):  # the claim heat map and its conclusion, from every column
        rows_c = claim_rows(points, results)
        axes_c = {a.name: a.values for a in spec.axes if isinstance(a, GridAxis)}
        plots += (claim_map_figure(rows_c, axes_c, out_dir / CLAIM_FILES[0]),)
        conclusion = tuple(claim_conclusion(rows_c, axes_c))
        atomic_write_text(out_dir / CLAIM_FILES[1], f"# {spec.name}: where fuzzy-PI wins\n\n"
                          + "\n".join(f"* {c}" for c in conclusion) + "\n")
    return SweepResult(spec=spec, out_dir=out_dir, table_path=table_path, plot_paths=plots,
                       n_points=len(points), n_unique=len(unique), submitted=len(todo),
                       reused=reused, failed=len(failures),
                       unstable=int((~frame["stable"].astype(bool)).sum()),
                       wall_s=time.perf_counter() - t0, dashboard_link=link, frame=frame,
                       conclusion=conclusion)


#: The files a claim map adds to a sweep folder: the heat map and the conclusion.
CLAIM_FILES = ("claim_map.png", "conclusion.md")


def _claim_map(spec: SweepSpec) -> bool:
    """Whether a SPEC is a claim map with a grid to draw (no random axis)."""
    return spec.evaluate == "claim" and not spec.has_random and bool(spec.axes)


def check_output_dir(out_dir: Path, spec: SweepSpec, table_format: str,
                     inputs: Sequence[str | Path | None] = (), force: bool = False) -> None:
    """Check a sweep's output folder before anything runs.

    A folder with a ``points`` store is a sweep's: its files are replaced. Any other existing
    folder keeps its files, unless one has a name the sweep writes (then ``force`` is needed).

    Raises:
        OutputError: A file where the folder (or its ``points`` store) is expected, an
            unwritable place, an input file among the outputs, or (without ``force``) a file of
            another origin with a name the sweep writes.
    """
    check_writable_dir(out_dir)
    names = ["spec.toml", f"sweep.{table_format}"] + [plot_path(out_dir, p).name
                                                      for p in spec.plots]
    if _claim_map(spec):
        names += list(CLAIM_FILES)
    for n in names:
        check_not_input(out_dir / n, inputs)
    points = out_dir / "points"
    if points.exists() and not points.is_dir():
        raise OutputError("is a file; the sweep's point store (a folder) is expected here",
                          points)
    if out_dir.is_dir() and not points.is_dir() and not force:
        clash = sorted(n for n in names if (out_dir / n).exists())
        if clash:
            raise OutputError(f"holds {clash} but no sweep point store: files of another "
                              f"origin; choose another --out or pass --force to overwrite "
                              f"them", out_dir)
