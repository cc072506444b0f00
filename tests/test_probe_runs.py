"""analysis/probe_runs.py: the hash that decides whether two code versions make the same runs."""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import numpy as np

from netswarm.config.loading import load_scenario
from netswarm.result import RunResult
from netswarm.sim import run

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("probe_runs", ROOT / "analysis" / "probe_runs.py")
assert _spec is not None and _spec.loader is not None
probe_runs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(probe_runs)


def _short(seed: int) -> RunResult:
    sc = load_scenario(ROOT / "scenarios" / "paper" / "fig4_sine_leaderless.toml").with_overrides(
        {"swarm.n_robots": 5, "run.max_time_s": 40.0})
    return run(sc, seed)


def test_the_same_run_hashes_the_same_and_any_reported_difference_changes_the_hash() -> None:
    a, b = _short(1), _short(1)
    assert probe_runs.run_hash(a) == probe_runs.run_hash(b)
    assert probe_runs.run_hash(_short(2)) != probe_runs.run_hash(a)
    # One robot's final position off by one ulp is another run.
    moved = a.final_positions.copy()
    moved[0, 0] = np.nextafter(moved[0, 0], np.inf)
    assert probe_runs.run_hash(dataclasses.replace(a, final_positions=moved)) != probe_runs.run_hash(a)
    # So is one event more or less.
    assert probe_runs.run_hash(dataclasses.replace(a, events_processed=a.events_processed + 1)) != \
        probe_runs.run_hash(a)


def test_every_probe_names_a_paper_scenario() -> None:
    for file, _, _ in probe_runs.PROBES.values():
        assert (ROOT / "scenarios" / "paper" / f"{file}.toml").is_file()
