"""Selections (netswarm.experiments.selection): ``--only KEY=VALUE`` and ``--seeds`` keep part of a sweep's
runs under the whole sweep's keys; a selection that keeps nothing, or names no field, is a one-line error."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from netswarm.cli import EXIT_BAD_INPUT, main
from netswarm.config import ScenarioError
from netswarm.experiments.selection import parse_only, parse_seeds, select
from netswarm.experiments.store import Store
from netswarm.experiments.sweep import expand, load_sweep
from tests.sweeps import make_sweep

PAPER = Path(__file__).parent.parent / "scenarios" / "paper"


def test_only_a_strategy_selects_fig9s_hierarchical_half_run_for_run() -> None:
    # The half that Fig. 9's hierarchical columns and the remedy sweeps read, under the whole sweep's keys,
    # point indices and seeds, so it lands in Fig. 9's store as that sweep's own runs.
    sweep = load_sweep(PAPER / "sweep_fig9.toml")
    specs = expand(sweep)
    half = select(specs, sweep, only=parse_only(["leader.strategy=hierarchical"]))
    assert len(half) == 2400
    assert half == [s for s in specs if s.overrides["leader.strategy"] == "hierarchical"]


def test_a_repeated_key_takes_any_of_its_values_and_different_keys_all_must_match() -> None:
    sweep = make_sweep(grid={"swarm.n_robots": [3, 4, 5], "radio.range_m": [280.0, 300.0]}, seeds=3)
    specs = expand(sweep)
    got = select(specs, sweep, only=parse_only(["swarm.n_robots=3", "swarm.n_robots=5",
                                                "radio.range_m=300"]), seeds=parse_seeds("2-3"))
    assert {(s.overrides["swarm.n_robots"], s.overrides["radio.range_m"], s.seed) for s in got} == {
        (3, 300.0, 2), (3, 300.0, 3), (5, 300.0, 2), (5, 300.0, 3)}
    assert got == [s for s in specs if s in got]  # in the sweep's order


def test_values_are_normalised_as_overrides_are() -> None:
    # An integer for a float field, and a loss table without its defaults, match the resolved values.
    sweep = make_sweep(grid={"radio.loss": [[], [{"kind": "bernoulli", "p": 0.2}]]})
    specs = expand(sweep)
    lossy = select(specs, sweep, only=parse_only(['radio.loss=[{kind = "bernoulli", p = 0.2}]']))
    assert [s.seed for s in lossy] == [1, 2] and all(s.overrides["radio.loss"] for s in lossy)
    assert select(specs, sweep, only=parse_only(["radio.range_m=300"])) == specs  # a field not swept


@pytest.mark.parametrize(("only", "seeds", "message"), [
    (["leader.strategy=hier"], None,
     "--only: leader.strategy: no run of the sweep has hier (its runs have leaderless)"),
    (["swarm.nrobots=3"], None, "--only: swarm.nrobots: no such scenario field"),
    (["swarm.n_robots"], None, "--only: must be KEY=VALUE with a dotted scenario key, got 'swarm.n_robots'"),
    (["swarm.n_robots="], None, "--only: swarm.n_robots: give a value after '='"),
    (["path.kind=li ne"], None, "--only: path.kind: 'li ne' is neither a TOML value nor a bare word"),
    ([], "3", "--seeds: 3 is not one of the sweep's seeds (1 of the 1 asked for are not)"),
    ([], "2-1", "--seeds: the range 2-1 runs backwards"),
    ([], "1,,2", "--seeds: must be seeds and ranges like 1-20,31, got '1,,2'"),
])
def test_a_selection_that_cannot_keep_anything_is_a_one_line_error(
        only: list[str], seeds: str | None, message: str) -> None:
    sweep = make_sweep(grid={"swarm.n_robots": [3, 4]})
    with pytest.raises(ScenarioError) as err:
        select(expand(sweep), sweep, only=parse_only(only),
               seeds=parse_seeds(seeds) if seeds is not None else None)
    assert str(err.value) == message


@given(st.lists(st.tuples(st.integers(0, 500), st.integers(0, 20)), min_size=1, max_size=6))
def test_seed_ranges_parse_to_every_seed_they_name(ranges: list[tuple[int, int]]) -> None:
    text = ",".join(f"{lo}-{lo + width}" if width else str(lo) for lo, width in ranges)
    assert parse_seeds(text) == {s for lo, width in ranges for s in range(lo, lo + width + 1)}


def test_cli_runs_only_the_selection_into_the_sweeps_store_and_counts_the_rest_as_left(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "s.toml"
    f.write_text('name = "s"\nseeds = 3\n[scenario]\npath.length_m = 1000.0\nrun.max_time_s = 300.0\n'
                 '[grid]\nswarm.n_robots = [3, 4]\n', encoding="utf-8")
    store = tmp_path / "s.sqlite"
    assert main(["sweep", str(f), "--store", str(store), "--workers", "1",
                 "--only", "swarm.n_robots=4", "--seeds", "1,3"]) == 0
    # The summary counts the selection and says so; the whole sweep's size is beside it.
    assert re.search(r"selected \(--only, --seeds\) +│ +2 of the sweep's 6 │", capsys.readouterr().out)
    specs = expand(load_sweep(f))
    want = {s.key for s in specs if s.overrides["swarm.n_robots"] == 4 and s.seed in (1, 3)}
    with Store(store) as s:
        assert set(s.statuses("s")) == want
    # The runs left out are not stale: nothing is pruned, and the whole sweep then runs only the rest.
    assert main(["sweep", str(f), "--store", str(store), "--workers", "1", "--prune"]) == 0
    out = capsys.readouterr()
    assert "pruned" not in out.err and re.search(r"finished before \(skipped\) +│ +2 │", out.out)
    assert re.search(r"in the sweep +│ +6 │", out.out)
    with Store(store) as s:
        assert set(s.statuses("s")) == {spec.key for spec in specs}
    assert main(["sweep", str(f), "--store", str(store), "--status", "--seeds", "2"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("the selection (--only, --seeds): 2 of the sweep's 6 runs\n")
    assert "2 of 2 runs finished" in out
    assert main(["sweep", str(f), "--store", str(store), "--export", str(tmp_path / "x.csv"),
                 "--only", "swarm.n_robots=4"]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err == ("netswarm: error: --only: not with --export (an export writes every "
                                       "row of the store, or of the sweep)\n")
    assert not (tmp_path / "x.csv").exists()
