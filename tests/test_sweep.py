"""Sweep files and their pure expansion (netswarm.experiments.sweep): validation with one-line errors,
grid and explicit points, run keys that are stable across processes and independent of grid position."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from netswarm.config import ScenarioError, parse_scenario
from netswarm.experiments.runner import submission_order
from netswarm.experiments.sweep import expand, load_sweep, parse_sweep
from tests.sweeps import TINY, make_sweep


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
    ({"scenario": TINY, "seeds": 0}, "seeds: must be a count k in 1..100,000"),
    ({"scenario": TINY, "seeds": [1, 1]}, "seeds: must be a count k in 1..100,000"),
    ({"scenario": TINY, "seeds": True}, "seeds: must be a count k in 1..100,000"),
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
    sw = make_sweep(grid={"swarm.n_robots": [3, 4], "radio.range_m": [300.0, 200.0]})
    with pytest.raises(ScenarioError) as info:
        expand(sw)
    assert str(info.value) == ('grid (swarm.n_robots=3, radio.range_m=200.0): motion.desired_distance_m: '
                               'must not exceed radio.range_m (200.0)')
    with pytest.raises(ScenarioError, match=r"^grid \(radio.rnage_m=1\): radio.rnage_m: unknown key$"):
        expand(make_sweep(grid={"radio.rnage_m": [1]}))
    with pytest.raises(ScenarioError, match=r"^points\[1\]: radio.loss.0.p: no such field$"):
        expand(make_sweep(points=[{"swarm.n_robots": 4}, {"radio.loss.0.p": 0.2}]))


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
    specs = expand(make_sweep(grid={"swarm.n_robots": [3, 4], "radio.range_m": [300.0, 350.0, 400.0]},
                          seeds=2))
    got = [(s.overrides["swarm.n_robots"], s.overrides["radio.range_m"], s.seed) for s in specs]
    want = [(n, r, seed) for n in (3, 4) for r in (300.0, 350.0, 400.0) for seed in (1, 2)]
    assert got == want
    assert [s.point_index for s in specs] == [i // 2 for i in range(12)]
    assert all(s.scenario["seed"] == s.seed for s in specs)
    assert parse_scenario(specs[-1].scenario).radio.range_m == 400.0


def test_explicit_points_are_combined_with_every_grid_combination() -> None:
    latency = {"kind": "uniform", "low_s": 0.0, "high_s": 0.2}
    specs = expand(make_sweep(points=[{"radio.latency": latency}, {"radio": {"hello_period_s": 2.0}}],
                          grid={"swarm.n_robots": [3, 4]}, seeds=1))
    assert [s.overrides for s in specs] == [
        {"radio.latency": latency, "swarm.n_robots": 3}, {"radio.latency": latency, "swarm.n_robots": 4},
        {"radio.hello_period_s": 2.0, "swarm.n_robots": 3},
        {"radio.hello_period_s": 2.0, "swarm.n_robots": 4}]
    # A table under a union-typed field replaces the base's; a fixed section is entered key by key.
    assert parse_scenario(specs[0].scenario).radio.latency.kind == "uniform"
    assert parse_scenario(specs[2].scenario).radio.hello_jitter_s == 0.05


def test_points_alone_and_no_overrides_at_all() -> None:
    specs = expand(make_sweep(points=[{"swarm.n_robots": 4}, {"swarm.n_robots": 5}], seeds=[7]))
    assert [(s.overrides, s.seed) for s in specs] == [({"swarm.n_robots": 4}, 7), ({"swarm.n_robots": 5}, 7)]
    base_only = expand(make_sweep(seeds=3))
    assert [(s.overrides, s.seed) for s in base_only] == [({}, 1), ({}, 2), ({}, 3)]


def test_expansion_is_deterministic_and_run_keys_are_stable_across_processes() -> None:
    sw = make_sweep(grid={"swarm.n_robots": [3, 4], "radio.loss": [[], [{"kind": "bernoulli", "p": 0.1}]]})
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
         for s in expand(make_sweep(grid={"swarm.n_robots": [3, 4], "radio.range_m": [300.0, 350.0]}))}
    # Reordered grid keys, and an extra value: the shared runs keep their keys.
    b = {(tuple(sorted(s.overrides.items())), s.seed): s.key
         for s in expand(make_sweep(grid={"radio.range_m": [350.0, 300.0, 400.0], "swarm.n_robots": [4, 3]},
                                seeds=[2, 1, 3]))}
    assert a.items() <= b.items()
    # The sweep's name and the base's own seed are not part of a run's identity; the base scenario is.
    c = {s.key for s in expand(make_sweep(name="other", grid={"swarm.n_robots": [3, 4],
                                                           "radio.range_m": [300.0, 350.0]},
                                      scenario={**TINY, "seed": 99}))}
    assert c == set(a.values())
    d = {s.key for s in expand(make_sweep(grid={"swarm.n_robots": [3, 4], "radio.range_m": [300.0, 350.0]},
                                      scenario={**TINY, "description": "changed"}))}
    assert not d & set(a.values())


def test_values_spelled_differently_are_one_point_and_duplicates_are_rejected() -> None:
    one = expand(make_sweep(grid={"radio.range_m": [300]}))
    two = expand(make_sweep(grid={"radio.range_m": [300.0]}))
    assert [s.key for s in one] == [s.key for s in two]
    assert one[0].overrides == {"radio.range_m": 300.0}
    with pytest.raises(ScenarioError, match=r"^grid \(radio.range_m=300.0\): the same point as grid "):
        expand(make_sweep(grid={"radio.range_m": [300, 350, 300.0]}))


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
    specs = expand(make_sweep(grid=grid, seeds=seeds))
    n_seeds = seeds if isinstance(seeds, int) else len(seeds)
    assert len(specs) == math.prod(len(v) for v in grid.values()) * n_seeds
    assert len({s.key for s in specs}) == len(specs)
    assert len({s.point_id for s in specs}) == len(specs) // n_seeds
    order = submission_order(specs)
    assert sorted(order, key=lambda s: s.key) == sorted(specs, key=lambda s: s.key)


def test_a_field_added_later_at_its_old_value_leaves_run_keys_as_they_were():
    from netswarm.experiments.sweep import key_identity

    data = {"name": "x", "run": {"max_time_s": 100.0, "start": "oracle", "start_delay_s": 5.0,
                                 "start_hops": None}}
    assert key_identity(data) == {"name": "x", "run": {"max_time_s": 100.0}}
    flood = {"name": "x", "run": {"max_time_s": 100.0, "start": "flood", "start_delay_s": 5.0}}
    assert key_identity(flood) == flood  # at any other value every field is part of the key


def test_the_start_rule_is_part_of_a_runs_identity_only_when_it_is_not_the_oracle():
    from netswarm.experiments.sweep import run_fingerprint

    base = parse_scenario({"name": "a"}).model_dump(mode="json")
    oracle = {**base, "run": {**base["run"], "start": "oracle"}}
    flood = {**base, "run": {**base["run"], "start": "flood"}}
    older = {**base, "run": {k: v for k, v in base["run"].items()
                             if k not in ("start", "start_delay_s", "start_hops")}}
    assert run_fingerprint(oracle) == run_fingerprint(older)
    assert run_fingerprint(flood) != run_fingerprint(oracle)
