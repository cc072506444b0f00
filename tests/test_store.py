"""The SQLite results store (netswarm.experiments.store): schema, durability, finished rows final,
retries, the results() reader for figure scripts, schema growth."""

from __future__ import annotations

import math
import sqlite3
import typing
from pathlib import Path
from typing import Any

import pytest

from netswarm.experiments.store import Store, StoreError, metric_columns, results
from netswarm.experiments.sweep import RunSpec, expand, parse_sweep
from netswarm.metrics import RunMetrics

TINY = {"name": "tiny", "swarm": {"n_robots": 3}, "path": {"kind": "line", "length_m": 1000.0}}


def _specs(n_seeds: int = 2) -> list[RunSpec]:
    return expand(parse_sweep({"name": "st", "scenario": TINY, "seeds": n_seeds,
                               "grid": {"swarm.n_robots": [3, 4],
                                        "radio.loss": [[], [{"kind": "bernoulli", "p": 0.1}]]}}))


def _result(seed: int) -> dict[str, Any]:
    """A result record as run_one returns it, with values of each field's type (and one NaN)."""
    hints = typing.get_type_hints(RunMetrics)
    sample = {int: seed, float: 0.25 * seed, bool: True, str: "leaderless"}
    rec: dict[str, Any] = {name: sample[hints[name]] for name in metric_columns()}
    rec["hop_settle_s"] = math.nan
    rec.update(wall_time_s=0.5, events=1234, version="9.9.9")
    return rec


def test_schema_has_one_column_per_metric_and_the_file_is_in_wal_mode(tmp_path: Path) -> None:
    with Store(tmp_path / "a" / "s.sqlite") as store:
        cols = set(store.columns)
    assert set(metric_columns()) <= cols
    assert {"run_key", "sweep", "point_id", "seed", "params", "scenario", "status", "error", "traceback",
            "wall_time_s", "events", "version", "attempts", "finished_at"} <= cols
    with sqlite3.connect(tmp_path / "a" / "s.sqlite") as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        types = {r[1]: r[2] for r in db.execute("PRAGMA table_info(runs)")}
    assert (types["travel_time_s"], types["member_loss"], types["timed_out"], types["strategy"]) == (
        "REAL", "INTEGER", "INTEGER", "TEXT")


def test_each_row_is_committed_as_it_is_written(tmp_path: Path) -> None:
    spec = _specs()[0]
    with Store(tmp_path / "s.sqlite") as store:
        store.put_result(spec, _result(1))
        # Another connection (another process, or what survives a kill -9) already sees it.
        with sqlite3.connect(tmp_path / "s.sqlite") as other:
            assert other.execute("SELECT run_key, status FROM runs").fetchall() == [(spec.key, "finished")]


def test_a_finished_row_is_never_overwritten(tmp_path: Path) -> None:
    spec = _specs()[0]
    with Store(tmp_path / "s.sqlite") as store:
        store.put_result(spec, _result(1))
        first = store.raw_rows()
        store.put_failure(spec, "died", "KilledWorker: late report")
        store.put_result(spec, _result(7))
        assert store.raw_rows() == first


def test_a_failed_run_retried_to_finished_counts_attempts_and_clears_the_error(tmp_path: Path) -> None:
    spec = _specs()[1]
    with Store(tmp_path / "s.sqlite") as store:
        store.put_failure(spec, "failed", "RuntimeError: boom\n  more  detail", "Traceback ...\nboom")
        (row,) = store.rows(status=None)
        assert (row["status"], row["error"], row["attempts"]) == (
            "failed", "RuntimeError: boom more detail", 1)
        assert row["traceback"] == "Traceback ...\nboom"
        assert store.finished_keys() == set()
        store.put_failure(spec, "died", "KilledWorker: gone")
        store.put_result(spec, _result(2))
        (row,) = store.rows()
    assert (row["status"], row["error"], row["traceback"], row["attempts"]) == ("finished", None, None, 3)
    with pytest.raises(ValueError, match="status: must be 'failed' or 'died'"):
        Store(tmp_path / "s.sqlite").put_failure(spec, "finished", "x")


def test_results_returns_dicts_with_params_nan_and_booleans_restored(tmp_path: Path) -> None:
    specs = _specs()
    path = tmp_path / "s.sqlite"
    with Store(path) as store:
        for s in specs[:3]:
            store.put_result(s, _result(s.seed))
        store.put_failure(specs[3], "failed", "ValueError: bad")
    rows = results(path)
    assert [r["run_key"] for r in rows] == [s.key for s in specs[:3]]
    r = rows[2]
    assert r["params"] == specs[2].overrides and r["scenario"] == specs[2].scenario
    assert r["timed_out"] is True and r["strategy"] == "leaderless" and r["member_loss"] == specs[2].seed
    assert math.isnan(r["hop_settle_s"]) and r["travel_time_s"] == 0.25 * specs[2].seed
    assert (r["wall_time_s"], r["events"], r["version"]) == (0.5, 1234, "9.9.9")
    assert len(results(path, status=None)) == 4
    assert [x["status"] for x in results(path, status="failed")] == ["failed"]
    assert results(path, sweep="another") == []


def test_unknown_result_keys_go_to_the_extra_column(tmp_path: Path) -> None:
    spec = _specs()[0]
    with Store(tmp_path / "s.sqlite") as store:
        store.put_result(spec, {**_result(1), "a_metric_from_a_newer_worker": 3.5})
        (row,) = store.rows()
    assert row["extra"] == {"a_metric_from_a_newer_worker": 3.5}


def test_an_old_store_gains_columns_for_metrics_added_since(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    with Store(path) as store:
        store.put_result(_specs()[0], _result(1))
    with sqlite3.connect(path) as db:
        db.execute("ALTER TABLE runs DROP COLUMN lost_leader_max")
    with Store(path) as store:
        assert "lost_leader_max" in store.columns
        (row,) = store.rows()
        assert row["lost_leader_max"] is None and row["travel_time_s"] == 0.25
        store.put_result(_specs()[1], _result(2))
        assert store.rows()[1]["lost_leader_max"] == 2


def test_a_file_that_is_not_a_store_is_a_one_line_error(tmp_path: Path) -> None:
    bad = tmp_path / "s.sqlite"
    bad.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(StoreError, match=r"^.*s.sqlite: not a results store \(file is not a database\)$"):
        Store(bad)
    with pytest.raises(StoreError, match=r"no such store$"):
        results(tmp_path / "missing.sqlite")
    with pytest.raises(StoreError, match=r": not a file$"):
        Store(tmp_path)


def test_prune_deletes_only_this_sweeps_rows_the_file_no_longer_produces(tmp_path: Path) -> None:
    old = _specs()
    new = expand(parse_sweep({"name": "st", "scenario": {**TINY, "description": "edited base"},
                              "seeds": 2, "grid": {"swarm.n_robots": [3, 4]}}))
    other = expand(parse_sweep({"name": "other", "scenario": TINY, "seeds": 1}))
    assert not {s.key for s in old} & {s.key for s in new}  # an edited base gives every run a new key
    with Store(tmp_path / "s.sqlite") as store:
        for spec in old + new + other:
            store.put_result(spec, _result(spec.seed))
        assert store.prune("st", {s.key for s in new}) == len(old)
        assert set(store.statuses("st")) == {s.key for s in new}
        assert set(store.statuses("other")) == {s.key for s in other}


def test_bypass_and_split_metrics_get_typed_columns_and_round_trip(tmp_path: Path) -> None:
    cols = metric_columns()
    assert cols["ever_split"] == "INTEGER" and cols["longest_split_s"] == "REAL"
    for name in ("obstacle_efficiency_walker", "obstacle_efficiency_swarm", "topology_stability_bypass"):
        assert cols[name] == "REAL"
    new = {"ever_split": True, "longest_split_s": 2.5, "obstacle_efficiency_walker": 0.9,
           "obstacle_efficiency_swarm": 0.5, "topology_stability_bypass": math.nan}
    path = tmp_path / "s.sqlite"
    with Store(path) as store:
        store.put_result(_specs()[0], {**_result(1), **new})
        assert set(new) <= set(store.columns)
    (row,) = results(path)
    assert row["ever_split"] is True and row["longest_split_s"] == 2.5
    assert (row["obstacle_efficiency_walker"], row["obstacle_efficiency_swarm"]) == (0.9, 0.5)
    assert math.isnan(row["topology_stability_bypass"])
