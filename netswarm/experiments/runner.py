"""Running a sweep: one (scenario, seed) in :func:`run_one`, all of them on a Dask cluster in :func:`execute`.

In the style of Mesa's ``batch_run``, the experiment lives outside the model:
:mod:`netswarm.experiments.sweep` expands a sweep file into
:class:`~netswarm.experiments.sweep.RunSpec` s (pure), and this module runs them.

* :func:`run_one` runs a single (scenario, seed) and returns a flat record; it is a top-level function of
  plain data so a Dask worker on any machine can import and call it;
* :func:`execute` submits the runs the store does not have as finished to a dask.distributed cluster (a
  local one by default, :func:`connect`), in :func:`submission_order`, writes each result to the store as
  it arrives (only this process writes), records a run that raised as ``failed`` and one whose worker died
  as ``died`` — both retried by the next invocation — and keeps every finished row when interrupted.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import signal
import time
import traceback as tb_mod
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from netswarm.config import ScenarioError, parse_scenario
from netswarm.experiments.sweep import RunSpec

if TYPE_CHECKING:
    from distributed import Client

    from netswarm.experiments.store import Store
    from netswarm.sim import RunResult

__all__ = [
    "LOCAL_SCHEDULER",
    "QUIET_LOCAL_CLUSTER",
    "ResultHook",
    "RunFn",
    "SweepReport",
    "connect",
    "execute",
    "result_record",
    "run_one",
    "runs_per_minute",
    "submission_order",
]

RunFn = Callable[[Mapping[str, Any], int], dict[str, Any]]
"""What a worker calls for one run: (scenario as a JSON-ready dict, seed) -> flat result record."""

ResultHook = Callable[[RunSpec, str, dict[str, Any] | None], None]
"""Called in the main process after each run's row is committed: (spec, status, result or None)."""


# --------------------------------------------------------------------------------------------- one run
def run_one(spec: RunSpec | Mapping[str, Any], seed: int | None = None) -> dict[str, Any]:
    """Run one (scenario, seed) and return every metric plus ``wall_time_s``, ``events`` and ``version``.

    Takes a :class:`RunSpec` or a scenario as a plain dict (what the sweep sends a worker: cheap to ship,
    no state beyond its arguments). ``seed`` defaults to the spec's.
    """
    from netswarm.sim import run

    if isinstance(spec, RunSpec):
        data: Mapping[str, Any] = spec.scenario
        seed = spec.seed if seed is None else seed
    else:
        data = spec
    if seed is None:
        raise TypeError("run_one: a seed is required with a scenario dict")
    return result_record(run(parse_scenario(dict(data)), seed))


def result_record(result: RunResult) -> dict[str, Any]:
    """A finished run as the store keeps it: every metric plus ``wall_time_s``, ``events``, ``version``
    and ``code`` (the fingerprint of the code that ran it, on the worker that ran it)."""
    record = {**result.metrics.as_dict(), **result.extra_metrics}
    record.update(wall_time_s=result.wall_time_s, events=result.events_processed, version=result.version,
                  code=result.code)
    return record


# --------------------------------------------------------------------------------------------- execution
@dataclass
class SweepReport:
    """What one invocation of :func:`execute` did."""

    total: int
    skipped: int = 0
    finished: int = 0
    failed: int = 0
    died: int = 0
    wall_s: float = 0.0
    workers: int = 0


def submission_order(specs: Sequence[RunSpec], done: Collection[str] = ()) -> list[RunSpec]:
    """The specs whose key is not in ``done``, seed-major (every point's first seed, then every point's
    second...): a sweep stopped early has every point covered by its first seeds rather than the first
    points by all of theirs. Seeds rank by their place in the whole sweep, not among the runs left, so a
    resumed sweep fills each point's earliest missing seeds first and its points stay on the same seeds."""
    rank = {s: i for i, s in enumerate(dict.fromkeys(sp.seed for sp in specs))}
    return sorted((sp for sp in specs if sp.key not in done), key=lambda sp: (rank[sp.seed], sp.point_index))


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    # Worker processes started now inherit "ignore SIGINT": a terminal's Ctrl-C (sent to the whole
    # process group) then reaches only this process, which cancels the runs and closes the cluster in order.
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: nothing to arrange
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


# No dashboard; the scheduler's remaining HTTP routes (health, metrics) on any free local port, so that
# several sweeps, or another Dask user on the machine, never contend for the default 8787.
LOCAL_SCHEDULER: dict[str, Any] = {"dashboard": False, "dashboard_address": "127.0.0.1:0"}

# What Dask's servers sample for a dashboard the local cluster does not serve, made rare or switched off:
# each worker's statistical profiler walks the running simulation's stack every 10 ms, and every server
# times its own event loop every 20 ms and its process every 0.5 s; the nanny's memory check (which
# restarts a worker near the memory limit) runs each second instead of ten times a second. Measured on a
# one-worker sweep of 10 s runs, nothing else running, per-thread CPU over 30 s: the sweep's own process
# 4.4 % of a core and the worker's event loop 6.5 %, leaving the run 95.1 %; with these settings 1.0 %,
# 0.6 % and 99.8 %. The sampling also took the GIL from the run a hundred times a second. A cluster given
# by --scheduler keeps its own settings.
QUIET_LOCAL_CLUSTER: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}


@contextlib.contextmanager
def connect(scheduler: str | None = None, n_workers: int | None = None) -> Iterator[Client]:
    """A client of the cluster at ``scheduler`` or, by default, of a new local cluster of processes.

    The local cluster has ``n_workers`` (default: one per core) single-threaded worker processes — the
    simulator is pure Python holding the GIL, so threads would not help — no dashboard, and none of the
    sampling a dashboard would show (:data:`QUIET_LOCAL_CLUSTER`).
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")  # type: ignore[no-untyped-call]
        except (OSError, TimeoutError) as err:
            raise ScenarioError(f"scheduler: cannot connect to {scheduler} ({err})") from None
        try:
            yield client
        finally:
            client.close()  # type: ignore[no-untyped-call]
        return
    n = n_workers if n_workers is not None else (os.cpu_count() or 1)
    # The nanny hands its config to the worker process it starts, so the settings reach the workers.
    with _sigint_ignored(), dask.config.set(QUIET_LOCAL_CLUSTER):
        cluster = LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
            silence_logs=logging.CRITICAL, scheduler_kwargs=LOCAL_SCHEDULER)
    try:
        with Client(cluster) as client:  # type: ignore[no-untyped-call]
            yield client
    finally:
        cluster.close()


def _one_line(exc: BaseException) -> str:
    from distributed import KilledWorker

    if isinstance(exc, KilledWorker):
        return "KilledWorker: every worker that ran it died (a crash, or out of memory)"
    text = str(exc).strip().splitlines()
    line = f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
    return line if len(line) <= 500 else line[:497] + "..."


def execute(specs: Sequence[RunSpec], store: Store, *, client: Client | None = None,
            scheduler: str | None = None, n_workers: int | None = None, run_fn: RunFn = run_one,
            on_result: ResultHook | None = None, rerun: Collection[str] = ()) -> SweepReport:
    """Run every spec the store does not hold as finished, on Dask, writing each row as it completes.

    ``rerun``: run keys to run again although finished (rows made by other code), their rows replaced.

    Uses ``client`` if given, else connects to ``scheduler`` or starts a local cluster (closed at the end).
    ``run_fn`` must be importable by the workers (default :func:`run_one`). A run that raises is stored as
    ``failed`` with its error, one whose worker died as ``died``; the sweep goes on. On KeyboardInterrupt
    (or an exception from ``on_result``) the outstanding runs are cancelled, the cluster is closed, and the
    exception propagates: every row already written stays.
    """
    from distributed import CancelledError, KilledWorker, as_completed

    t0 = time.perf_counter()
    report = SweepReport(total=len(specs))
    again = set(rerun)
    done = store.finished_keys() - again
    todo = submission_order(specs, done)
    report.skipped = report.total - len(todo)
    if not todo:
        return report
    with contextlib.ExitStack() as stack:
        if client is None:
            client = stack.enter_context(connect(scheduler, n_workers))
        report.workers = len(client.scheduler_info().get("workers", {}))
        # pure=False: runs are identified by the store's key, not Dask's hashing of the arguments.
        # retries=0: a run is deterministic, so one that raised would raise again; a worker's death is
        # retried by the scheduler (distributed.scheduler.allowed-failures) and then reported as died.
        futures = client.map(run_fn, [s.scenario for s in todo], [s.seed for s in todo], pure=False,
                             retries=0)
        by_key = {f.key: s for f, s in zip(futures, todo, strict=True)}
        pending = set(futures)
        try:
            for fut in as_completed(futures):  # type: ignore[no-untyped-call]
                pending.discard(fut)
                spec = by_key[fut.key]
                result: dict[str, Any] | None = None
                status = "finished"
                try:
                    result = fut.result()
                except CancelledError:
                    continue  # not run: retried next time
                except Exception as exc:
                    status = "died" if isinstance(exc, KilledWorker) else "failed"
                    store.put_failure(spec, status, _one_line(exc), "".join(
                        tb_mod.format_exception(type(exc), exc, exc.__traceback__)))
                else:
                    if isinstance(result, Mapping):
                        store.put_result(spec, result, replace=spec.key in again)
                    else:  # a run function's bug, not the store's: record it like any failed run
                        status = "failed"
                        store.put_failure(spec, status, f"TypeError: run function returned "
                                                        f"{type(result).__name__}, not a dict")
                        result = None
                fut.release()
                setattr(report, status, getattr(report, status) + 1)
                if on_result is not None:
                    on_result(spec, status, result)
        except BaseException:
            client.cancel(list(pending))  # type: ignore[no-untyped-call]
            raise
        finally:
            report.wall_s = time.perf_counter() - t0
    return report


def runs_per_minute(runs: int, wall_s: float) -> float:
    """Throughput, as the summary and the benchmark report it."""
    return 60.0 * runs / wall_s if wall_s > 0 else math.nan
