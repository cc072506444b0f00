"""netswarm.Simulation: a run driven event by event is the run, and looking into it changes nothing."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import netswarm
from netswarm.config import Scenario, parse_scenario
from netswarm.sim import RunResult
from netswarm.simulation import Simulation, SimulationEnded


def _scenario(**tables: dict[str, Any]) -> Scenario:
    data: dict[str, Any] = {"name": "small", "seed": 4, "swarm": {"n_robots": 6},
                            "path": {"kind": "line", "length_m": 1500.0},
                            "radio": {"loss": [{"kind": "bernoulli", "p": 0.2}]},
                            "faults": {"gps": {"kind": "gaussian", "sigma_m": 3.0}}}
    for table, values in tables.items():
        data.setdefault(table, {}).update(values)
    return parse_scenario(data)


def _same(a: RunResult, b: RunResult) -> None:
    # json.dumps spells NaN as NaN on both sides: undefined metrics must be undefined in both.
    assert json.dumps(a.metrics.as_dict(), sort_keys=True) == json.dumps(b.metrics.as_dict(), sort_keys=True)
    assert np.array_equal(a.final_positions, b.final_positions)
    assert np.array_equal(a.arrival_times_s, b.arrival_times_s, equal_nan=True)
    assert a.events_processed == b.events_processed
    assert a.events == b.events
    assert a.counters == b.counters


@pytest.fixture(scope="module")
def whole() -> RunResult:
    return netswarm.run(_scenario(), seed=4)


def test_simulation_run_to_the_end_equals_netswarm_run(whole: RunResult) -> None:
    sim = Simulation(_scenario(), seed=4)
    result = sim.run()
    assert result is not None and sim.ended
    _same(result, whole)
    assert sim.result() is result


@settings(max_examples=4)
@given(st.lists(st.floats(min_value=0.0, max_value=400.0), min_size=1, max_size=6),
       st.integers(min_value=1, max_value=200))
def test_any_mix_of_steps_and_runs_until_gives_the_same_run(whole: RunResult, stops: list[float],
                                                             single_steps: int) -> None:
    sim = Simulation(_scenario(), seed=4)
    for t in sorted(stops):
        sim.run(until_s=max(t, sim.now_s))
        sim.metrics() if sim.now_s > 0 else None  # folding mid-run must not disturb the run
        for _ in range(single_steps):
            if sim.ended:
                break
            sim.step()
    result = sim.run()
    assert result is not None
    _same(result, whole)


def test_run_until_stops_before_the_first_event_at_or_after_it() -> None:
    sim = Simulation(_scenario(), seed=4)
    assert sim.run(until_s=50.0) is None
    assert sim.now_s < 50.0 <= sim.peek()


def test_views_are_read_only_copies() -> None:
    sim = Simulation(_scenario(), seed=4)
    sim.run(until_s=60.0)
    state = sim.state()
    with pytest.raises(ValueError, match="read-only"):
        state.true_position[0, 0] = 1e9
    table = sim.table()
    with pytest.raises(ValueError, match="read-only"):
        table.position[0, 0] = 1e9
    # A writable copy a user changes does not reach the run.
    mine = state.true_position.copy()
    mine[:] = 0.0
    assert not np.array_equal(sim.state().true_position, mine)


def test_state_separates_ground_truth_from_belief_under_gps_error() -> None:
    sim = Simulation(_scenario(), seed=4)
    sim.run(until_s=30.0)
    state = sim.state()
    offset_m = np.linalg.norm(state.believed_position - state.true_position, axis=1)
    assert (offset_m > 0).all() and offset_m.max() < 30.0  # sigma 3 m per axis


def test_table_of_a_robot_holds_only_what_it_heard() -> None:
    sim = Simulation(_scenario(), seed=4)
    sim.run(until_s=40.0)
    every = sim.table()
    for robot in range(6):
        mine = sim.table(robot)
        assert (mine.owner == robot).all() and robot not in mine.neighbour.tolist()
        assert mine.size == int(np.count_nonzero(every.owner == robot))
        assert (mine.heard_at_s <= sim.now_s).all()
    with pytest.raises(ValueError, match=r"robot: must be in \[0, 5\], not 6"):
        sim.table(6)


def test_metrics_so_far_count_the_control_rounds_run() -> None:
    sim = Simulation(_scenario(), seed=4)
    with pytest.raises(RuntimeError, match="no control round"):
        sim.metrics()
    sim.run(until_s=100.0)
    first = sim.metrics()
    sim.run(until_s=200.0)
    later = sim.metrics()
    assert later.control_steps > first.control_steps > 0
    assert math.isnan(first.travel_time_s)  # nobody has arrived at 100 s: undefined, not a number


def test_result_before_the_end_and_steps_after_it_are_errors() -> None:
    sim = Simulation(_scenario(), seed=4)
    with pytest.raises(RuntimeError, match="not over"):
        sim.result()
    sim.run(until_s=10.0)
    with pytest.raises(ValueError, match="until_s: must be at least the current time"):
        sim.run(until_s=1.0)
    sim.run()
    with pytest.raises(SimulationEnded):
        sim.step()
    assert sim.peek() == math.inf


def test_simulation_reads_a_scenario_file(tmp_path: Path) -> None:
    f = tmp_path / "s.toml"
    f.write_text('name = "f"\nseed = 2\n[swarm]\nn_robots = 4\n[path]\nlength_m = 800.0\n', encoding="utf-8")
    sim = Simulation(f)
    assert sim.seed == 2 and sim.scenario.swarm.n_robots == 4
    assert sim.run() is not None


def test_netswarm_run_writes_an_mcap_log_only_to_a_fresh_place(tmp_path: Path, whole: RunResult) -> None:
    log = tmp_path / "run.mcap"
    logged = netswarm.run(_scenario(), seed=4, mcap=log)
    _same_metrics = json.dumps(logged.metrics.as_dict(), sort_keys=True)
    assert _same_metrics == json.dumps(whole.metrics.as_dict(), sort_keys=True)
    assert log.stat().st_size > 0 and not list(tmp_path.glob("*.incomplete*"))
    with pytest.raises(ValueError, match="mcap: give a log path or a recorder, not both"):
        netswarm.run(_scenario(), seed=4, mcap=tmp_path / "b.mcap", recorder=object())  # type: ignore[arg-type]


def test_public_names_are_the_documented_ones() -> None:
    assert set(netswarm.__all__) == {"RunMetrics", "RunResult", "Scenario", "ScenarioError", "Simulation",
                                     "SimulationEnded", "SwarmState", "__version__", "load_scenario", "run"}
    for name in netswarm.__all__:
        assert getattr(netswarm, name) is not None
    with pytest.raises(AttributeError):
        _ = netswarm.not_a_name  # type: ignore[attr-defined]


def test_version_is_the_installed_packages() -> None:
    from importlib.metadata import version

    assert netswarm.__version__ == version("netswarm")
