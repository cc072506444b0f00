"""Running sweeps (netswarm.experiments.runner): run_one, and execution on a local Dask cluster into the
store — seed-major submission, resuming after an interrupt or kill -9, failed and died runs.

One 2-worker LocalCluster serves the whole module; its scheduler gives up on a task at the first worker
death (allowed-failures = 0) so the died-worker test is quick.
"""

from __future__ import annotations

import logging
import os
import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import dask
import pytest
from distributed import Client, LocalCluster

from netswarm.config import parse_scenario
from netswarm.experiments.runner import LOCAL_SCHEDULER, connect, execute, run_one, submission_order
from netswarm.experiments.store import Store, metric_columns
from netswarm.experiments.sweep import RunSpec, expand, load_sweep
from netswarm.fingerprint import code_fingerprint
from netswarm.sim import run
from tests.sweeps import TINY, make_sweep


def test_submission_is_seed_major_so_a_partial_sweep_covers_every_point() -> None:
    specs = expand(make_sweep(grid={"swarm.n_robots": [3, 4, 5]}, seeds=2))
    assert [(s.seed, s.point_index) for s in submission_order(specs)] == [
        (1, 0), (1, 1), (1, 2), (2, 0), (2, 1), (2, 2)]


def test_a_resumed_sweep_fills_every_points_earliest_missing_seeds_first() -> None:
    # Point 0 has seeds 1-2 finished (e.g. copied by --reuse), point 1 none: point 1's seed 1 must come
    # before anyone's seed 3, so a sweep stopped early leaves both points on the same seeds.
    specs = expand(make_sweep(grid={"swarm.n_robots": [3, 4]}, seeds=4))
    done = {s.key for s in specs if s.point_index == 0 and s.seed <= 2}
    assert [(s.seed, s.point_index) for s in submission_order(specs, done)] == [
        (1, 1), (2, 1), (3, 0), (3, 1), (4, 0), (4, 1)]


# --------------------------------------------------------------------------------------------- run_one
def test_run_one_returns_every_metric_wall_time_events_version_and_code() -> None:
    spec = expand(make_sweep(seeds=[5]))[0]
    rec = run_one(spec.scenario, 5)
    assert set(metric_columns()) | {"wall_time_s", "events", "version", "code"} == set(rec)
    assert rec["code"] == code_fingerprint()
    ref = run(parse_scenario(TINY), 5)
    assert {k: rec[k] for k in metric_columns()} == pytest.approx(ref.metrics.as_dict(), nan_ok=True)
    assert rec["events"] == ref.events_processed and rec["wall_time_s"] > 0
    again = run_one(spec)  # the spec's own seed
    assert {k: again[k] for k in metric_columns()} == pytest.approx(
        {k: rec[k] for k in metric_columns()}, nan_ok=True)


# --------------------------------------------------------------------------------------------- execution
@pytest.fixture(scope="module")
def client() -> Iterator[Client]:
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.CRITICAL, scheduler_kwargs=LOCAL_SCHEDULER)
    with Client(cluster) as c:
        yield c
    cluster.close()


def _raise_on_seed_2(scenario: Mapping[str, Any], seed: int) -> dict[str, Any]:
    if seed == 2:
        raise RuntimeError("injected failure\nsecond line")
    return run_one(scenario, seed)


def _die_on_seed_2(scenario: Mapping[str, Any], seed: int) -> dict[str, Any]:
    if seed == 2:
        os._exit(3)  # the worker process dies mid-run
    return run_one(scenario, seed)


def _rows(store: Store) -> dict[str, dict[str, Any]]:
    return {r["run_key"]: r for r in store.rows(status=None)}


def test_small_sweep_on_local_cluster_fills_the_store(client: Client, tmp_path: Path) -> None:
    specs = expand(make_sweep(grid={"swarm.n_robots": [3, 4]}, seeds=3))
    seen: list[str] = []
    with Store(tmp_path / "s.sqlite") as store:
        report = execute(specs, store, client=client, on_result=lambda s, st, r: seen.append(st))
        rows = _rows(store)
    assert (report.total, report.finished, report.failed, report.skipped) == (6, 6, 0, 0)
    assert seen == ["finished"] * 6
    assert set(rows) == {s.key for s in specs}
    spec = specs[3]
    row = rows[spec.key]
    assert (row["sweep"], row["point_id"], row["seed"], row["params"]) == (
        "t", spec.point_id, spec.seed, {"swarm.n_robots": 4})
    assert row["status"] == "finished" and row["attempts"] == 1 and row["error"] is None
    # A worker's run is the run this process would make, metric for metric.
    local = run_one(spec.scenario, spec.seed)
    assert {k: row[k] for k in metric_columns()} == pytest.approx(
        {k: local[k] for k in metric_columns()}, nan_ok=True)
    assert row["events"] == local["events"] and row["version"] == local["version"]


def test_interrupted_sweep_reruns_to_every_run_exactly_once_keeping_earlier_rows(
        client: Client, tmp_path: Path) -> None:
    specs = expand(make_sweep(grid={"swarm.n_robots": [3, 4, 5]}, seeds=3))

    def stop_after_3(spec: RunSpec, status: str, result: Any, count: list[int] = [0]) -> None:  # noqa: B006
        count[0] += 1
        if count[0] == 3:
            raise KeyboardInterrupt

    with Store(tmp_path / "s.sqlite") as store:
        with pytest.raises(KeyboardInterrupt):
            execute(specs, store, client=client, on_result=stop_after_3)
        before = {r[0]: r for r in store.raw_rows()}
        assert len(before) == 3
        report = execute(specs, store, client=client)
        after = {r[0]: r for r in store.raw_rows()}
    assert (report.skipped, report.finished) == (3, 6)
    assert set(after) == {s.key for s in specs}
    assert all(after[k] == row for k, row in before.items())  # byte for byte: never re-run or rewritten
    with sqlite3.connect(tmp_path / "s.sqlite") as db:
        counts = db.execute("SELECT count(*), sum(attempts), min(status), max(status) FROM runs").fetchone()
    assert counts == (9, 9, "finished", "finished")


def _sweep_file(tmp_path: Path, n_points: int, seeds: int) -> Path:
    f = tmp_path / "k.toml"
    lengths = ", ".join(f"{1500.0 + 100 * i}" for i in range(n_points))
    f.write_text(f'name = "k"\nseeds = {seeds}\n[scenario]\nswarm.n_robots = 5\n'
                 f'run.max_time_s = 400.0\n[grid]\n"path.length_m" = [{lengths}]\n', encoding="utf-8")
    return f


def _wait_for_rows(db: Path, proc: subprocess.Popen[bytes], at_least: int, timeout_s: float = 60.0) -> int:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if db.exists():
            try:
                with sqlite3.connect(db, timeout=1.0) as c:
                    n = int(c.execute("SELECT count(*) FROM runs WHERE status = 'finished'").fetchone()[0])
                if n >= at_least:
                    return n
            except sqlite3.OperationalError:
                pass  # the schema is not there yet
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError("no rows appeared")


def _cli(*args: str) -> list[str]:
    # Restore Python's Ctrl-C handler: a test run started in the background inherits SIGINT ignored.
    code = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
            "from netswarm.cli import main; sys.exit(main(sys.argv[1:]))")
    return [sys.executable, "-c", code, "sweep", *args]


def test_sweep_killed_with_sigkill_loses_no_finished_row_and_rerun_completes(
        client: Client, tmp_path: Path) -> None:
    f, db = _sweep_file(tmp_path, 6, 4), tmp_path / "k.sqlite"
    specs = expand(load_sweep(f))
    addr = client.scheduler.address
    proc = subprocess.Popen(_cli(str(f), "--store", str(db), "--scheduler", addr, "--quiet"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _wait_for_rows(db, proc, 2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(10)
    with Store(db) as store:
        before = {r[0]: r for r in store.raw_rows()}
        assert 2 <= len(before) < len(specs)
        assert set(store.statuses().values()) == {"finished"}
        report = execute(specs, store, client=client)
        after = {r[0]: r for r in store.raw_rows()}
    assert report.skipped == len(before) and report.finished == len(specs) - len(before)
    assert set(after) == {s.key for s in specs}
    assert all(after[k] == row for k, row in before.items())


def test_sigint_cancels_the_sweep_exits_130_and_keeps_finished_rows(client: Client, tmp_path: Path) -> None:
    f, db = _sweep_file(tmp_path, 6, 4), tmp_path / "k.sqlite"
    proc = subprocess.Popen(_cli(str(f), "--store", str(db), "--scheduler", client.scheduler.address),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _wait_for_rows(db, proc, 1)
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert b"every finished run is kept in" in err
    with Store(db) as store:
        n = len(store.finished_keys())
    assert 1 <= n < 24


def test_run_that_raises_is_recorded_failed_the_others_finish_and_a_rerun_retries_it(
        client: Client, tmp_path: Path) -> None:
    specs = expand(make_sweep(grid={"swarm.n_robots": [3, 4]}, seeds=3))
    with Store(tmp_path / "s.sqlite") as store:
        report = execute(specs, store, client=client, run_fn=_raise_on_seed_2)
        rows = _rows(store)
        assert (report.finished, report.failed, report.died) == (4, 2, 0)
        failed = [r for r in rows.values() if r["status"] == "failed"]
        assert sorted(r["seed"] for r in failed) == [2, 2]
        assert failed[0]["error"] == "RuntimeError: injected failure"
        assert "_raise_on_seed_2" in failed[0]["traceback"] and "second line" in failed[0]["traceback"]
        assert all(r["travel_time_s"] is None and r["wall_time_s"] is None for r in failed)  # no metrics
        finished_before = {r[0]: r for r in store.raw_rows() if r[6] == "finished"}
        again = execute(specs, store, client=client)
        rows = _rows(store)
        assert (again.skipped, again.finished) == (4, 2)
        assert {r["status"] for r in rows.values()} == {"finished"}
        assert sorted(r["attempts"] for r in rows.values()) == [1, 1, 1, 1, 2, 2]
        assert all(r in store.raw_rows() for r in finished_before.values())


def test_run_whose_worker_dies_is_recorded_died_and_rerun_finishes_it(
        client: Client, tmp_path: Path) -> None:
    specs = expand(make_sweep(grid={"swarm.n_robots": [3]}, seeds=3))
    with Store(tmp_path / "s.sqlite") as store:
        report = execute(specs, store, client=client, run_fn=_die_on_seed_2)
        rows = _rows(store)
        by_seed = {r["seed"]: r for r in rows.values()}
        assert by_seed[2]["status"] == "died"
        assert by_seed[2]["error"].startswith("KilledWorker: every worker that ran it died")
        # A run queued on the same worker may die with it; every other run finished.
        assert report.died >= 1 and report.finished + report.died == 3
        client.wait_for_workers(2, timeout=60)
        again = execute(specs, store, client=client)
        assert again.finished == report.died
        assert {r["status"] for r in _rows(store).values()} == {"finished"}


def _sampling(dask_worker: Any) -> dict[str, Any]:
    return {"profiler": "profile" in dask_worker.periodic_callbacks,
            "tick_s": dask_worker._tick_interval}


def test_the_local_cluster_does_not_sample_the_runs_for_a_dashboard() -> None:
    # Dask's defaults walk the running simulation's stack every 10 ms and time each event loop every
    # 20 ms, for a dashboard netswarm's local cluster does not serve (runner.QUIET_LOCAL_CLUSTER).
    with connect(n_workers=1) as c:
        (seen,) = c.run(_sampling).values()
        assert seen == {"profiler": False, "tick_s": 1.0}
        assert c.run_on_scheduler(lambda dask_scheduler: dask_scheduler._tick_interval) == 1.0
    assert dask.config.get("distributed.worker.profile.enabled")  # this process's config is as it was
