"""``netswarm sweep`` (netswarm.experiments.command): bad files, a sweep on its own local cluster, CSV
export, stale rows and --prune, --reuse from another store."""

from __future__ import annotations

import itertools
import sqlite3
from pathlib import Path

import pytest

from netswarm.cli import EXIT_BAD_INPUT, main
from netswarm.experiments.runner import run_one
from netswarm.experiments.store import Store, metric_columns
from netswarm.experiments.sweep import expand, load_sweep
from netswarm.fingerprint import code_fingerprint
from tests.sweeps import TINY, make_sweep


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
    stale = expand(make_sweep(name="s", seeds=1, scenario={**TINY, "description": "older base"}))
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


def _two_sweeps(tmp_path: Path, b_extra: str, code_of_seed: dict[int, str | None] | None = None
                ) -> tuple[Path, Path, Path]:
    """Sweep files a and b over the same tiny scenario (b with ``b_extra`` appended), a's two runs
    stored (with the ``code`` of ``code_of_seed`` where given). Returns b's file and both stores."""
    body = 'seeds = 2\n[scenario]\nswarm.n_robots = 3\npath.length_m = 1000.0\nrun.max_time_s = 300.0\n'
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text(f'name = "a"\n{body}', encoding="utf-8")
    b.write_text(f'name = "b"\n{body}{b_extra}', encoding="utf-8")
    store_a, store_b = tmp_path / "a.sqlite", tmp_path / "b.sqlite"
    with Store(store_a) as s:
        for spec in expand(load_sweep(a)):
            rec = run_one(spec.scenario, spec.seed)
            if code_of_seed and spec.seed in code_of_seed:
                rec = {**rec, "code": code_of_seed[spec.seed]}
            s.put_result(spec, rec)
    return b, store_a, store_b


def test_cli_reuse_copies_runs_with_the_same_scenario_and_seed_from_another_store(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # b's one point is a's scenario spelled differently (the default GPS model).
    b, store_a, store_b = _two_sweeps(tmp_path, '[grid]\n"faults.gps" = [{ kind = "none" }]\n')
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


def test_cli_refuses_a_store_with_runs_of_other_code_unless_told_to_keep_or_rerun_them(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "o.toml"
    f.write_text('name = "o"\nseeds = 2\n[scenario]\nswarm.n_robots = 3\npath.length_m = 1000.0\n'
                 'run.max_time_s = 300.0\n', encoding="utf-8")
    store = tmp_path / "o.sqlite"
    specs = expand(load_sweep(f))
    with Store(store) as s:
        for spec in specs:
            rec = run_one(spec.scenario, spec.seed)
            if spec.seed == 1:
                rec = {**rec, "code": "netswarm 0.0.9 src 0123456789ab"}  # as an older checkout made it
            s.put_result(spec, rec)
    assert main(["sweep", str(f), "--store", str(store)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.startswith("netswarm: error: --store: 1 finished runs of this sweep in")
    assert "(1 by netswarm 0.0.9 src 0123456789ab; this is netswarm " in err and err.count("\n") == 1
    # keep: nothing runs, the old row stays.
    assert main(["sweep", str(f), "--store", str(store), "--other-code", "keep"]) == 0
    assert "1 finished runs made by other code, kept as done" in capsys.readouterr().err
    with Store(store) as s:
        assert sorted(s.finished_codes().values()) == sorted([code_fingerprint(),
                                                              "netswarm 0.0.9 src 0123456789ab"])
    # rerun: the old row is replaced by this code's run of the same scenario and seed.
    assert main(["sweep", str(f), "--store", str(store), "--other-code", "rerun", "--workers", "1"]) == 0
    assert "to be run again, their rows replaced" in capsys.readouterr().err
    with Store(store) as s:
        assert set(s.finished_codes().values()) == {code_fingerprint()}
        assert len(s.rows(sweep="o")) == 2
    assert main(["sweep", str(f), "--store", str(store)]) == 0  # now every row is this code's


def test_cli_reuse_skips_rows_of_other_code_and_says_how_many(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # Seed 2 of a's store comes from before fingerprints.
    b, store_a, store_b = _two_sweeps(tmp_path, "", code_of_seed={2: None})
    assert main(["sweep", str(b), "--store", str(store_b), "--reuse", str(store_a), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert "1 runs copied" in err and "1 matching rows skipped: made by other code" in err
    with Store(store_b) as s:
        rows = {r["seed"]: r for r in s.rows(sweep="b")}
    assert "reused_from" in rows[1]["extra"] and "reused_from" not in rows[2]["extra"]
    assert rows[2]["code"] == code_fingerprint()
