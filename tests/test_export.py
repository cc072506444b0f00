"""netswarm.experiments.export: a store's runs as a DataFrame, CSV and Parquet, with one layout; the store
itself as an archive."""

from __future__ import annotations

import csv
import gzip
import math
import sqlite3
from pathlib import Path

import pandas as pd
import pytest

from netswarm.cli import EXIT_BAD_INPUT, main
from netswarm.experiments.export import dataframe, export_archive, export_csv, export_parquet
from netswarm.experiments.store import Store, metric_columns
from tests.test_store import _result, _specs


def _filled(path: Path) -> int:
    specs = _specs()
    with Store(path) as store:
        for s in specs[:-1]:
            store.put_result(s, _result(s.seed))
        store.put_failure(specs[-1], "failed", "RuntimeError: one line")
    return len(specs)


def test_export_csv_writes_one_line_per_run_with_params_flattened(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    total = _filled(path)
    assert export_csv(path, tmp_path / "out" / "r.csv") == total
    lines = (tmp_path / "out" / "r.csv").read_text(encoding="utf-8").splitlines()
    assert len(lines) == 1 + total
    with open(tmp_path / "out" / "r.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert {"param.swarm.n_robots", "param.radio.loss", *metric_columns()} <= set(rows[0])
    assert "scenario" not in rows[0] and "traceback" not in rows[0]
    assert [r["param.swarm.n_robots"] for r in rows] == ["3", "3", "3", "3", "4", "4", "4", "4"]
    assert rows[0]["hop_settle_s"] == "" and rows[0]["timed_out"] == "True"
    assert (rows[-1]["status"], rows[-1]["error"], rows[-1]["travel_time_s"]) == (
        "failed", "RuntimeError: one line", "")


def test_dataframe_expands_params_to_columns_and_keeps_undefined_metrics_missing(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    total = _filled(path)
    frame = dataframe(path)  # finished runs only, by default
    assert len(frame) == total - 1 and set(frame["status"]) == {"finished"}
    assert {"param.swarm.n_robots", "param.radio.loss", *metric_columns(), "code"} <= set(frame.columns)
    # A numeric override is a number column; a loss chain is its canonical JSON, so equal chains group.
    assert frame["param.swarm.n_robots"].tolist() == [3, 3, 3, 3, 4, 4, 4]
    assert sorted(set(frame["param.radio.loss"])) == ['[]', '[{"kind": "bernoulli", "p": 0.1}]']
    assert frame.groupby("param.radio.loss").size().to_dict() == {
        '[]': 4, '[{"kind": "bernoulli", "p": 0.1}]': 3}
    assert frame["hop_settle_s"].isna().all() and frame["travel_time_s"].dtype == "float64"
    every = dataframe(path, status=None)
    failed = every[every["status"] == "failed"].iloc[0]
    # A failed run's metrics are missing, never False or 0.
    assert failed["timed_out"] is pd.NA and failed["control_steps"] is pd.NA
    assert math.isnan(failed["travel_time_s"])
    assert str(every["timed_out"].dtype) == "boolean" and str(every["control_steps"].dtype) == "Int64"


def test_parquet_export_reads_back_as_the_dataframe(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    total = _filled(path)
    target = tmp_path / "out" / "r.parquet"
    assert export_parquet(path, target) == total
    back = pd.read_parquet(target)
    pd.testing.assert_frame_equal(back, dataframe(path, status=None))
    assert not list(target.parent.glob(".*.tmp"))  # written under a temporary name, renamed


def test_cli_export_chooses_the_format_by_suffix_and_refuses_others(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "s.sqlite"
    total = _filled(path)
    assert main(["sweep", "--export", str(tmp_path / "r.parquet"), "--store", str(path)]) == 0
    assert f"{total} runs written" in capsys.readouterr().out
    assert len(pd.read_parquet(tmp_path / "r.parquet")) == total
    # An archive by its double suffix: the store itself.
    assert main(["sweep", "--export", str(tmp_path / "r.sqlite.gz"), "--store", str(path)]) == 0
    assert f"{total} runs written" in capsys.readouterr().out
    with Store(_unpacked(tmp_path / "r.sqlite.gz", tmp_path)) as back:
        assert len(back.rows(status=None)) == total
    assert main(["sweep", "--export", str(tmp_path / "r.xlsx"), "--store", str(path)]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err == (f"netswarm: error: --export: the file name must end in .csv, "
                                       f".parquet, .sqlite.gz, not {tmp_path / 'r.xlsx'}\n")
    assert not (tmp_path / "r.xlsx").exists()


def _unpacked(archive: Path, tmp_path: Path) -> Path:
    plain = tmp_path / "unpacked.sqlite"
    plain.write_bytes(gzip.decompress(archive.read_bytes()))
    return plain


def test_archive_unpacks_to_a_store_with_every_row_of_the_original(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    total = _filled(path)
    with Store(path) as live:  # the store stays open, its last row in the WAL, as during a sweep
        retried = _specs()[-1]
        live.put_result(retried, _result(retried.seed))
        target = tmp_path / "results" / "s.sqlite.gz"
        assert export_archive(live, target) == total
        plain = _unpacked(target, tmp_path)
        # Self-contained: no WAL to carry beside it (a Store opening it turns WAL on again).
        assert sqlite3.connect(plain).execute("PRAGMA journal_mode").fetchone()[0] == "delete"
        with Store(plain) as back:
            assert back.rows(status=None) == live.rows(status=None)
            # A resumed sweep skips the same runs, the one finished since the WAL's last checkpoint too.
            assert back.finished_keys() == live.finished_keys() and len(back.finished_keys()) == total
    assert not list(target.parent.glob(".*.tmp"))


def test_archive_of_one_sweep_keeps_only_its_rows_and_the_same_store_gives_the_same_bytes(
        tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    _filled(path)
    with Store(path) as store:
        names = {r["sweep"] for r in store.rows(status=None)}
        other = next(iter(names))
        store.put_sweep("other", {}, 0, None)
    assert export_archive(path, tmp_path / "a.sqlite.gz", sweep=other) == sum(
        1 for r in Store(path).rows(status=None) if r["sweep"] == other)
    with Store(_unpacked(tmp_path / "a.sqlite.gz", tmp_path)) as back:
        assert {r["sweep"] for r in back.rows(status=None)} == {other}
    export_archive(path, tmp_path / "b.sqlite.gz")
    export_archive(path, tmp_path / "c.sqlite.gz")
    assert (tmp_path / "b.sqlite.gz").read_bytes() == (tmp_path / "c.sqlite.gz").read_bytes()
