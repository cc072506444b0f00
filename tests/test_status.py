"""How far a sweep has got (netswarm.experiments.status) and ``netswarm sweep --status``."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from netswarm.cli import EXIT_BAD_INPUT, main
from netswarm.experiments.runner import run_one
from netswarm.experiments.status import sweep_status
from netswarm.experiments.store import Store
from netswarm.experiments.sweep import expand
from tests.sweeps import make_sweep


def test_status_counts_each_points_runs_its_unbroken_seeds_and_the_core_time_left() -> None:
    specs = expand(make_sweep(grid={"swarm.n_robots": [3, 4, 5]}, seeds=4))
    by = {(s.point_index, s.seed): s.key for s in specs}
    # Point 0: seeds 1, 2 and 4 finished (a gap at 3); point 1: seed 1 finished, 2 failed, 3 died;
    # point 2: nothing finished. A row of a key the sweep does not produce is not counted.
    statuses = {by[0, 1]: "finished", by[0, 2]: "finished", by[0, 4]: "finished",
                by[1, 1]: "finished", by[1, 2]: "failed", by[1, 3]: "died", "stale": "finished"}
    finished = {by[0, 1]: (10.0, "a"), by[0, 2]: (20.0, "a"), by[0, 4]: (30.0, "b"),
                by[1, 1]: (5.0, "a"), "stale": (1.0, "c")}
    st = sweep_status("t", specs, statuses, finished)
    p0, p1, p2 = st.points
    assert (p0.finished, p0.seeds_unbroken, p0.wall_mean_s, p0.left_core_s) == (3, 2, 20.0, 20.0)
    assert (p1.finished, p1.failed, p1.died, p1.seeds_unbroken, p1.left_core_s) == (1, 1, 1, 1, 15.0)
    assert (p2.finished, p2.seeds_unbroken) == (0, 0) and math.isnan(p2.wall_mean_s)
    assert (st.total, st.finished, st.failed, st.died, st.left, st.seeds_unbroken) == (12, 4, 1, 1, 8, 0)
    assert math.isnan(st.left_core_s)  # point 2 has runs left and nothing to estimate them from
    assert st.codes == {"a": 3, "b": 1}
    done = sweep_status("t", specs[:1], {specs[0].key: "finished"}, {specs[0].key: (2.0, "a")})
    assert done.left_core_s == 0.0 and done.points[0].left_core_s == 0.0


def test_unbroken_seeds_follow_the_sweeps_own_seed_order() -> None:
    # A seed list is run in its own order: seeds 7 and 3 finished make two unbroken seeds of [7, 3, 5].
    specs = expand(make_sweep(seeds=[7, 3, 5]))
    key = {s.seed: s.key for s in specs}
    st = sweep_status("t", specs, {key[7]: "finished", key[3]: "finished"},
                      {key[7]: (1.0, None), key[3]: (1.0, None)})
    assert st.points[0].seeds_unbroken == 2
    st = sweep_status("t", specs, {key[3]: "finished", key[5]: "finished"},
                      {key[3]: (1.0, None), key[5]: (1.0, None)})
    assert st.points[0].seeds_unbroken == 0


def test_cli_status_prints_progress_and_left_time_and_runs_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "s.toml"
    f.write_text('name = "s"\nseeds = 3\n[scenario]\nswarm.n_robots = 3\npath.length_m = 1000.0\n'
                 'run.max_time_s = 300.0\n[grid]\nswarm.n_robots = [3, 4]\n', encoding="utf-8")
    from netswarm.experiments.sweep import load_sweep

    specs = expand(load_sweep(f))
    store_path = tmp_path / "s.sqlite"
    with Store(store_path) as store:
        for spec in (s for s in specs if (s.point_index, s.seed) in {(0, 1), (0, 2), (1, 1)}):
            store.put_result(spec, {**run_one(spec.scenario, spec.seed), "wall_time_s": 3600.0})
        before = store.raw_rows()
    assert main(["sweep", str(f), "--store", str(store_path), "--status", "--workers", "2"]) == 0
    out = capsys.readouterr().out
    assert f"s in {store_path}: 3 of 6 runs finished (50.0 %), 0 failed, 0 died, 3 to run" in out
    assert "every point has its first 1 seeds finished" in out
    assert "left: about 3.0 core-hours (1.5 h on 2 workers)" in out
    assert "3 finished runs by netswarm" in out and "(this code)" in out
    with Store(store_path) as store:
        assert store.raw_rows() == before


def test_cli_status_needs_a_sweep_file_and_an_existing_store(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "s.toml"
    f.write_text('name = "s"\nseeds = 1\n[scenario]\nswarm.n_robots = 3\n', encoding="utf-8")
    missing = tmp_path / "none.sqlite"
    assert main(["sweep", str(f), "--store", str(missing), "--status"]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err == f"netswarm: error: --store: {missing}: no such store\n"
    assert not missing.exists()
    assert main(["sweep", "--status", "--store", str(missing)]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err.startswith("netswarm: error: --status: give the sweep file")
    assert main(["sweep", str(f), "--status", "--export", str(tmp_path / "x.csv")]) == EXIT_BAD_INPUT
    assert "--status: not with --export" in capsys.readouterr().err
