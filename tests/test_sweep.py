"""Sweeps (netswarm.experiments.sweep): the file, pure expansion and run keys, run_one, and execution on a
local Dask cluster into the store — resuming after an interrupt or kill -9, failed and died runs, the CLI.

One 2-worker LocalCluster serves the whole module; its scheduler gives up on a task at the first worker
death (allowed-failures = 0) so the died-worker test is quick.
"""

from __future__ import annotations

import itertools
import logging
import math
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
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from netswarm.cli import EXIT_BAD_INPUT, main
from netswarm.config import ScenarioError, parse_scenario
from netswarm.experiments.store import Store, metric_columns
from netswarm.experiments.sweep import (
    LOCAL_SCHEDULER,
    RunSpec,
    Sweep,
    execute,
    expand,
    load_sweep,
    parse_sweep,
    run_one,
    submission_order,
)
from netswarm.sim import run

# A run of ~0.1 s: three robots, 1 km, a short time limit.
TINY = {"name": "tiny", "swarm": {"n_robots": 3}, "path": {"kind": "line", "length_m": 1000.0},
        "run": {"max_time_s": 300.0}}


def _sweep(grid: dict[str, list[Any]] | None = None, points: list[dict[str, Any]] | None = None,
           seeds: Any = 2, name: str = "t", scenario: dict[str, Any] | None = None) -> Sweep:
    data: dict[str, Any] = {"name": name, "scenario": scenario or TINY, "seeds": seeds}
    if grid is not None:
        data["grid"] = grid
    if points is not None:
        data["points"] = points
    return parse_sweep(data)


# --------------------------------------------------------------------------------------------- file
def test_sweep_file_with_relative_base_and_unquoted_dotted_grid_keys(tmp_path: Path) -> None:
    (tmp_path / "scen").mkdir()
    (tmp_path / "scen" / "base.toml").write_text('name = "b"\n[swarm]\nn_robots = 4\n', encoding="utf-8")
    (tmp_path / "sweeps").mkdir()
    f = tmp_path / "sweeps" / "s.toml"
    f.write_text('base = "../scen/base.toml"\nseeds = [3, 9]\n[grid]\nradio.range_m = [280.0, 320.0]\n'
                 '"motion.v_max_mps" = [10.0]\n', encoding="utf-8")
    sw = load_sweep(f)
    assert sw.name == "s"  # the file's stem when the file names none
    assert sw.base.swarm.n_robots == 4
    assert sw.grid == {"radio.range_m": [280.0, 320.0], "motion.v_max_mps": [10.0]}
    assert sw.seeds == (3, 9)


def test_example_loss_sweep_expands_to_six_loss_rates_times_ten_seeds() -> None:
    sw = load_sweep(Path(__file__).parent.parent / "scenarios" / "sweeps" / "loss.toml")
    specs = expand(sw)
    assert len(specs) == 60
    ps = sorted({(s.point_index, tuple(m["p"] for m in s.overrides["radio.loss"])) for s in specs})
    assert [p for _, p in ps] == [(), (0.1,), (0.2,), (0.3,), (0.4,), (0.5,)]


@pytest.mark.parametrize(("data", "message"), [
    ({"scenario": TINY}, "seeds: required"),
    ({"scenario": TINY, "seeds": 0}, "seeds: must be a count k >= 1"),
    ({"scenario": TINY, "seeds": [1, 1]}, "seeds: must be a count k >= 1"),
    ({"scenario": TINY, "seeds": True}, "seeds: must be a count k >= 1"),
    ({"seeds": 1}, "base: give exactly one of"),
    ({"scenario": TINY, "base": "x.toml", "seeds": 1}, "base: give exactly one of"),
    ({"scenario": TINY, "seeds": 1, "sedes": 2}, "sedes: unknown key"),
    ({"scenario": TINY, "seeds": 1, "grid": {"swarm.n_robots": 5}},
     "grid.swarm.n_robots: must be a non-empty list of values"),
    ({"scenario": TINY, "seeds": 1, "grid": {"swarm": {"n_robots": []}}},
     "grid.swarm.n_robots: must be a non-empty list of values"),
    ({"scenario": TINY, "seeds": 1, "grid": {"seed": [1, 2]}}, "grid.seed: set seeds with the sweep's"),
    ({"scenario": TINY, "seeds": 1, "grid": {"swarm.n_robots": [3]}, "points": [{"swarm.n_robots": 4}]},
     "points[0].swarm.n_robots: also in [grid]"),
    ({"scenario": TINY, "seeds": 1, "points": [{}]}, "points[0]: an explicit point needs at least one"),
    ({"scenario": {**TINY, "swarm": {"n_robots": 0}}, "seeds": 1},
     "scenario.swarm.n_robots: Input should be greater than or equal to 1"),
    ({"name": "a/b", "scenario": TINY, "seeds": 1}, "name: String should match pattern"),
])
def test_malformed_sweep_gives_one_line_error_naming_the_field(data: dict[str, Any], message: str) -> None:
    with pytest.raises(ScenarioError) as info:
        expand(parse_sweep({"name": "t", **data}))
    text = str(info.value)
    assert text.startswith(message), text
    assert "\n" not in text


def test_bad_grid_value_is_reported_with_its_point_before_anything_runs() -> None:
    sw = _sweep(grid={"swarm.n_robots": [3, 4], "radio.range_m": [300.0, 200.0]})
    with pytest.raises(ScenarioError) as info:
        expand(sw)
    assert str(info.value) == ('grid (swarm.n_robots=3, radio.range_m=200.0): motion.desired_distance_m: '
                               'must not exceed radio.range_m (200.0)')
    with pytest.raises(ScenarioError, match=r"^grid \(radio.rnage_m=1\): radio.rnage_m: unknown key$"):
        expand(_sweep(grid={"radio.rnage_m": [1]}))
    with pytest.raises(ScenarioError, match=r"^points\[1\]: radio.loss.0.p: no such field$"):
        expand(_sweep(points=[{"swarm.n_robots": 4}, {"radio.loss.0.p": 0.2}]))


def test_a_sweep_file_without_a_name_needs_a_stem_that_is_a_valid_name(tmp_path: Path) -> None:
    f = tmp_path / "my sweep.toml"
    f.write_text('seeds = 1\n[scenario]\nswarm.n_robots = 3\n', encoding="utf-8")
    with pytest.raises(ScenarioError,
                       match=r"^name: required \(the default, 'my sweep', is not a valid name\)$"):
        load_sweep(f)


def test_missing_base_file_is_an_error_naming_base(tmp_path: Path) -> None:
    f = tmp_path / "s.toml"
    f.write_text('base = "nope.toml"\nseeds = 1\n', encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"^base: .*nope.toml: cannot read scenario"):
        load_sweep(f)


# --------------------------------------------------------------------------------------------- expansion
def test_grid_expands_to_cartesian_product_first_key_slowest_then_seeds() -> None:
    specs = expand(_sweep(grid={"swarm.n_robots": [3, 4], "radio.range_m": [300.0, 350.0, 400.0]},
                          seeds=2))
    got = [(s.overrides["swarm.n_robots"], s.overrides["radio.range_m"], s.seed) for s in specs]
    want = [(n, r, seed) for n in (3, 4) for r in (300.0, 350.0, 400.0) for seed in (1, 2)]
    assert got == want
    assert [s.point_index for s in specs] == [i // 2 for i in range(12)]
    assert all(s.scenario["seed"] == s.seed for s in specs)
    assert parse_scenario(specs[-1].scenario).radio.range_m == 400.0


def test_explicit_points_are_combined_with_every_grid_combination() -> None:
    latency = {"kind": "uniform", "low_s": 0.0, "high_s": 0.2}
    specs = expand(_sweep(points=[{"radio.latency": latency}, {"radio": {"hello_period_s": 2.0}}],
                          grid={"swarm.n_robots": [3, 4]}, seeds=1))
    assert [s.overrides for s in specs] == [
        {"radio.latency": latency, "swarm.n_robots": 3}, {"radio.latency": latency, "swarm.n_robots": 4},
        {"radio.hello_period_s": 2.0, "swarm.n_robots": 3},
        {"radio.hello_period_s": 2.0, "swarm.n_robots": 4}]
    # A table under a union-typed field replaces the base's; a fixed section is entered key by key.
    assert parse_scenario(specs[0].scenario).radio.latency.kind == "uniform"
    assert parse_scenario(specs[2].scenario).radio.hello_jitter_s == 0.05


def test_points_alone_and_no_overrides_at_all() -> None:
    specs = expand(_sweep(points=[{"swarm.n_robots": 4}, {"swarm.n_robots": 5}], seeds=[7]))
    assert [(s.overrides, s.seed) for s in specs] == [({"swarm.n_robots": 4}, 7), ({"swarm.n_robots": 5}, 7)]
    base_only = expand(_sweep(seeds=3))
    assert [(s.overrides, s.seed) for s in base_only] == [({}, 1), ({}, 2), ({}, 3)]


def test_expansion_is_deterministic_and_run_keys_are_stable_across_processes() -> None:
    sw = _sweep(grid={"swarm.n_robots": [3, 4], "radio.loss": [[], [{"kind": "bernoulli", "p": 0.1}]]})
    specs = expand(sw)
    assert specs == expand(sw)
    code = ("import json, sys; from netswarm.experiments.sweep import parse_sweep, expand; "
            "print(json.dumps([s.key for s in expand(parse_sweep(json.loads(sys.argv[1])))]))")
    import json

    data = {"name": "t", "scenario": TINY, "seeds": 2, "grid": sw.grid}
    out = subprocess.run([sys.executable, "-c", code, json.dumps(data)], capture_output=True, text=True,
                         check=True, env={**os.environ, "PYTHONHASHSEED": "12345"})
    assert json.loads(out.stdout) == [s.key for s in specs]


def test_run_key_depends_only_on_base_overrides_and_seed() -> None:
    a = {(tuple(s.overrides.items()), s.seed): s.key
         for s in expand(_sweep(grid={"swarm.n_robots": [3, 4], "radio.range_m": [300.0, 350.0]}))}
    # Reordered grid keys, and an extra value: the shared runs keep their keys.
    b = {(tuple(sorted(s.overrides.items())), s.seed): s.key
         for s in expand(_sweep(grid={"radio.range_m": [350.0, 300.0, 400.0], "swarm.n_robots": [4, 3]},
                                seeds=[2, 1, 3]))}
    assert a.items() <= b.items()
    # The sweep's name and the base's own seed are not part of a run's identity; the base scenario is.
    c = {s.key for s in expand(_sweep(name="other", grid={"swarm.n_robots": [3, 4],
                                                           "radio.range_m": [300.0, 350.0]},
                                      scenario={**TINY, "seed": 99}))}
    assert c == set(a.values())
    d = {s.key for s in expand(_sweep(grid={"swarm.n_robots": [3, 4], "radio.range_m": [300.0, 350.0]},
                                      scenario={**TINY, "description": "changed"}))}
    assert not d & set(a.values())


def test_values_spelled_differently_are_one_point_and_duplicates_are_rejected() -> None:
    one = expand(_sweep(grid={"radio.range_m": [300]}))
    two = expand(_sweep(grid={"radio.range_m": [300.0]}))
    assert [s.key for s in one] == [s.key for s in two]
    assert one[0].overrides == {"radio.range_m": 300.0}
    with pytest.raises(ScenarioError, match=r"^grid \(radio.range_m=300.0\): the same point as grid "):
        expand(_sweep(grid={"radio.range_m": [300, 350, 300.0]}))


_VALUES: dict[str, list[Any]] = {
    "swarm.n_robots": [2, 3, 4, 5, 6],
    "radio.range_m": [280.0, 300.0, 320.0, 340.0],
    "radio.hello_period_s": [0.5, 1.0, 2.0],
    "motion.v_max_mps": [5.0, 10.0, 15.0, 20.0],
    "radio.loss": [[], [{"kind": "bernoulli", "p": 0.1}], [{"kind": "bernoulli", "p": 0.4}]],
}


@st.composite
def _grids(draw: st.DrawFn) -> dict[str, list[Any]]:
    keys = draw(st.lists(st.sampled_from(sorted(_VALUES)), unique=True, max_size=3))
    # Draw distinct indices: the loss values are lists, which hypothesis cannot deduplicate.
    return {k: [_VALUES[k][i] for i in draw(st.lists(st.integers(0, len(_VALUES[k]) - 1), min_size=1,
                                                     max_size=3, unique=True))]
            for k in keys}


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid=_grids(), seeds=st.one_of(st.integers(1, 4),
                                      st.lists(st.integers(0, 50), min_size=1, max_size=4, unique=True)))
def test_number_of_runs_is_product_of_grid_sizes_times_seeds_and_keys_are_unique(
        grid: dict[str, list[Any]], seeds: Any) -> None:
    specs = expand(_sweep(grid=grid, seeds=seeds))
    n_seeds = seeds if isinstance(seeds, int) else len(seeds)
    assert len(specs) == math.prod(len(v) for v in grid.values()) * n_seeds
    assert len({s.key for s in specs}) == len(specs)
    assert len({s.point_id for s in specs}) == len(specs) // n_seeds
    order = submission_order(specs)
    assert sorted(order, key=lambda s: s.key) == sorted(specs, key=lambda s: s.key)


def test_submission_is_seed_major_so_a_partial_sweep_covers_every_point() -> None:
    specs = expand(_sweep(grid={"swarm.n_robots": [3, 4, 5]}, seeds=2))
    assert [(s.seed, s.point_index) for s in submission_order(specs)] == [
        (1, 0), (1, 1), (1, 2), (2, 0), (2, 1), (2, 2)]


# --------------------------------------------------------------------------------------------- run_one
def test_run_one_returns_every_metric_wall_time_events_and_version() -> None:
    spec = expand(_sweep(seeds=[5]))[0]
    rec = run_one(spec.scenario, 5)
    assert set(metric_columns()) | {"wall_time_s", "events", "version"} == set(rec)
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
    specs = expand(_sweep(grid={"swarm.n_robots": [3, 4]}, seeds=3))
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
    specs = expand(_sweep(grid={"swarm.n_robots": [3, 4, 5]}, seeds=3))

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
    specs = expand(_sweep(grid={"swarm.n_robots": [3, 4]}, seeds=3))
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
    specs = expand(_sweep(grid={"swarm.n_robots": [3]}, seeds=3))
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


# --------------------------------------------------------------------------------------------- CLI
def test_cli_malformed_sweep_file_exits_2_with_one_line_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "bad.toml"
    f.write_text('name = "bad"\nseeds = 2\n[scenario]\nswarm.n_robots = 3\n[grid]\n'
                 'radio.range_m = [300.0, -5.0]\n', encoding="utf-8")
    store = tmp_path / "bad.sqlite"
    assert main(["sweep", str(f), "--store", str(store)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err == ("netswarm: error: grid (radio.range_m=-5.0): radio.range_m: Input should be greater "
                   "than 0\n")
    assert not store.exists()
    f.write_text("name = \n", encoding="utf-8")
    assert main(["sweep", str(f), "--store", str(store)]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err.startswith(f"netswarm: error: {f}: malformed TOML")
    assert main(["sweep", "--export", str(tmp_path / "x.csv")]) == EXIT_BAD_INPUT
    assert "--store: give the store to export" in capsys.readouterr().err
    assert main(["sweep", "--export", str(tmp_path / "x.csv"), "--store", str(store)]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err == f"netswarm: error: {store}: no such store\n"
    assert main(["sweep", str(f), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == EXIT_BAD_INPUT


def test_cli_sweep_on_its_own_local_cluster_then_export_writes_one_csv_line_per_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    f = tmp_path / "c.toml"
    f.write_text('name = "c"\nseeds = 2\n[scenario]\nswarm.n_robots = 3\npath.length_m = 1000.0\n'
                 'run.max_time_s = 300.0\n[grid]\n"radio.loss" = [[], [{ kind = "bernoulli", p = 0.2 }]]\n',
                 encoding="utf-8")
    monkeypatch.chdir(tmp_path)  # the default store is out/<name>.sqlite
    assert main(["sweep", str(f), "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "finished (in the store)" in out and "results in out/c.sqlite" in out
    assert main(["sweep", str(f), "--export", "c.csv", "--quiet"]) == 0
    import csv

    with open(tmp_path / "c.csv", newline="", encoding="utf-8") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 4
    assert {r["status"] for r in table} == {"finished"}
    assert sorted(r["param.radio.loss"] for r in table) == [
        "[]", "[]", '[{"kind": "bernoulli", "p": 0.2}]', '[{"kind": "bernoulli", "p": 0.2}]']
    assert all(set(metric_columns()) <= set(r) for r in table)
    with sqlite3.connect(tmp_path / "out" / "c.sqlite") as db:
        name, runs, definition = db.execute("SELECT name, runs, definition FROM sweeps").fetchone()
    assert (name, runs) == ("c", 4) and '"seeds": [1, 2]' in definition
    # Running it again runs nothing: every run is already finished.
    assert main(["sweep", str(f), "--workers", "1"]) == 0
    assert "│ ran now                   │     0 │" in capsys.readouterr().out


def test_sweep_points_in_toml_are_run_as_written(tmp_path: Path) -> None:
    f = tmp_path / "p.toml"
    f.write_text('name = "p"\nseeds = [4]\n[scenario]\nswarm.n_robots = 3\n'
                 '[[points]]\nradio.range_m = 350.0\n'
                 '[[points]]\nradio.latency = { kind = "constant", delay_s = 0.1 }\n', encoding="utf-8")
    specs = expand(load_sweep(f))
    assert [s.overrides for s in specs] == [
        {"radio.range_m": 350.0}, {"radio.latency": {"kind": "constant", "delay_s": 0.1}}]
    keys = list(itertools.chain.from_iterable(s.overrides for s in specs))
    assert keys == ["radio.range_m", "radio.latency"]


def test_cli_warns_of_stale_rows_and_prune_deletes_them(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "s.toml"
    f.write_text('name = "s"\nseeds = 1\n[scenario]\nswarm.n_robots = 3\npath.length_m = 1000.0\n'
                 'run.max_time_s = 300.0\n', encoding="utf-8")
    store = tmp_path / "s.sqlite"
    current = expand(load_sweep(f))
    # The same sweep name run from an older base scenario: its key is not one of the file's runs.
    stale = expand(_sweep(name="s", seeds=1, scenario={**TINY, "description": "older base"}))
    with Store(store) as s:
        for spec in current + stale:
            s.put_result(spec, run_one(spec.scenario, spec.seed))
    # Every run of the file is finished, so no cluster starts; the stale row is reported, then pruned.
    assert main(["sweep", str(f), "--store", str(store)]) == 0
    assert "1 rows of this sweep in" in capsys.readouterr().err
    assert main(["sweep", str(f), "--store", str(store), "--prune"]) == 0
    assert "pruned 1 stale rows" in capsys.readouterr().err
    with Store(store) as s:
        assert set(s.statuses("s")) == {spec.key for spec in current}


def test_cli_reuse_copies_runs_with_the_same_scenario_and_seed_from_another_store(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    body = 'seeds = 2\n[scenario]\nswarm.n_robots = 3\npath.length_m = 1000.0\nrun.max_time_s = 300.0\n'
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text(f'name = "a"\n{body}', encoding="utf-8")
    # Another sweep whose one point is a's scenario spelled differently (the default GPS model).
    b.write_text(f'name = "b"\n{body}[grid]\n"faults.gps" = [{{ kind = "none" }}]\n', encoding="utf-8")
    store_a, store_b = tmp_path / "a.sqlite", tmp_path / "b.sqlite"
    with Store(store_a) as s:
        for spec in expand(load_sweep(a)):
            s.put_result(spec, run_one(spec.scenario, spec.seed))
    # Every run of b is in a, so nothing is simulated and no cluster starts.
    assert main(["sweep", str(b), "--store", str(store_b), "--reuse", str(store_a)]) == 0
    assert "2 runs copied" in capsys.readouterr().err
    with Store(store_a) as sa, Store(store_b) as sb:
        got = {r["seed"]: r for r in sb.rows(sweep="b")}
        want = {r["seed"]: r for r in sa.rows(sweep="a")}
    assert sorted(got) == [1, 2]
    for seed, row in got.items():
        assert row["extra"]["reused_from"] == f"{store_a}#{want[seed]['run_key']}"
        assert row["travel_time_s"] == want[seed]["travel_time_s"]
        assert row["params"] == {"faults.gps": {"kind": "none"}}
    assert main(["sweep", str(b), "--store", str(store_b), "--reuse", str(tmp_path / "no.sqlite")]) == 2
    assert "--reuse: " in capsys.readouterr().err
