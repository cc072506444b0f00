"""End-to-end runs of netswarm.sim: determinism, arrival, 3-D motion, loss, timeouts."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from netswarm.config import Scenario, ScenarioError, parse_scenario
from netswarm.sim import RunResult, describe, run


def _scenario(**tables: dict[str, Any]) -> Scenario:
    data: dict[str, Any] = {"name": "small", "seed": 1, "swarm": {"n_robots": 5},
                            "path": {"kind": "line", "length_m": 2000.0}}
    for table, values in tables.items():
        data.setdefault(table, {}).update(values)
    return parse_scenario(data)


def _assert_metrics_identical(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert a.keys() == b.keys()
    for key in a:
        va, vb = a[key], b[key]
        if isinstance(va, float) and math.isnan(va):
            assert isinstance(vb, float) and math.isnan(vb), key
        else:
            assert va == vb, key


class FirstStep:
    """A recorder that keeps the true positions of the first control step (t = 0)."""

    def __init__(self) -> None:
        self.initial: np.ndarray | None = None
        self.events: list[str] = []

    def medium_observer(self) -> None:
        return None

    def on_run_event(self, t_s: float, kind: str, data: dict[str, Any]) -> None:
        self.events.append(kind)

    def on_table_changes(self, t_s: float, changes: Any) -> None:
        return None

    def on_step(self, snap: Any) -> None:
        if self.initial is None:
            assert snap.t_s == 0.0
            self.initial = snap.true_position.copy()

    def wants_steps(self) -> bool:
        return True


@pytest.fixture(scope="module")
def perfect() -> RunResult:
    return run(_scenario(), seed=1)


def test_same_scenario_and_seed_give_identical_metrics_and_positions(perfect: RunResult) -> None:
    again = run(_scenario(), seed=1)
    _assert_metrics_identical(perfect.metrics.as_dict(), again.metrics.as_dict())
    np.testing.assert_array_equal(perfect.final_positions, again.final_positions)
    np.testing.assert_array_equal(perfect.arrival_times_s, again.arrival_times_s)
    assert perfect.counters == again.counters
    assert perfect.events_processed == again.events_processed


def test_seed_defaults_to_the_scenarios_own(perfect: RunResult) -> None:
    own = run(_scenario(), seed=None)
    assert own.seed == 1
    _assert_metrics_identical(perfect.metrics.as_dict(), own.metrics.as_dict())


def test_different_seed_gives_different_metrics(perfect: RunResult) -> None:
    other = run(_scenario(), seed=2)
    assert other.seed == 2
    assert not np.array_equal(perfect.final_positions, other.final_positions)
    a, b = perfect.metrics.as_dict(), other.metrics.as_dict()
    assert any(a[k] != b[k] for k in a if not (isinstance(a[k], float) and math.isnan(a[k])))


def test_small_perfect_network_run_arrives_intact(perfect: RunResult) -> None:
    m = perfect.metrics
    assert m.n_robots == 5
    assert m.arrived_fraction == 1.0
    assert m.member_loss == 0
    assert m.connected_fraction == 1.0
    assert m.ever_split is False and m.longest_split_s == 0.0
    assert not m.timed_out
    assert m.packets_sent > 0
    assert m.packet_delivery_ratio == 1.0
    assert m.latency_mean_s == 0.0
    assert m.control_steps > 0
    assert not np.isnan(perfect.arrival_times_s).any()
    assert m.completion_time_s == pytest.approx(float(np.max(perfect.arrival_times_s)))
    assert m.travel_time_s == pytest.approx(float(np.mean(perfect.arrival_times_s)))
    assert m.path_length_m == pytest.approx(2000.0)


def test_robots_end_near_the_destination(perfect: RunResult) -> None:
    centroid = perfect.final_positions.mean(axis=0)
    # The swarm moved from around the source (origin) towards T = (2000, 0, 0).
    assert centroid[0] > 1000.0
    assert abs(centroid[1]) < 500.0
    np.testing.assert_array_equal(perfect.final_positions[:, 2], 0.0)


def test_packets_sent_matches_medium_counter(perfect: RunResult) -> None:
    assert perfect.metrics.packets_sent == perfect.counters.sent > 0
    ctr = perfect.counters
    assert ctr.delivered + ctr.lost_channel + ctr.lost_receiver_failed == ctr.in_range
    # Roughly one HELLO per robot per second of simulated time.
    expected = perfect.metrics.n_robots * perfect.metrics.sim_time_s / 1.0
    assert perfect.metrics.packets_sent == pytest.approx(expected, rel=0.05)


def test_three_dimensional_run_moves_along_all_three_axes() -> None:
    sc = _scenario(swarm={"n_robots": 5, "dimensions": 3}, path={"direction": [1.0, 1.0, 1.0]})
    rec = FirstStep()
    result = run(sc, seed=3, recorder=rec)
    assert rec.initial is not None
    displacement = result.final_positions - rec.initial
    # The line leaves the origin along (1, 1, 1)/sqrt(3): every robot moves a long way on every axis.
    assert np.all(displacement > 0.4 * 2000.0 / np.sqrt(3.0))
    assert result.metrics.arrived_fraction == 1.0
    assert rec.events[0] == "start"
    assert rec.events[-1] == "end"
    assert "travel_start" in rec.events


def test_two_dimensional_run_stays_in_the_plane() -> None:
    rec = FirstStep()
    result = run(_scenario(swarm={"n_robots": 4}), seed=5, recorder=rec)
    assert rec.initial is not None
    np.testing.assert_array_equal(rec.initial[:, 2], 0.0)
    np.testing.assert_array_equal(result.final_positions[:, 2], 0.0)


def test_twenty_percent_bernoulli_loss_gives_delivery_ratio_near_eighty_percent() -> None:
    sc = _scenario(radio={"loss": [{"kind": "bernoulli", "p": 0.2}]})
    result = run(sc, seed=1)
    ctr = result.counters
    assert ctr.in_range > 2000
    tol = 5 * math.sqrt(0.2 * 0.8 / ctr.in_range)
    assert result.metrics.packet_delivery_ratio == pytest.approx(0.8, abs=tol)
    assert ctr.lost_channel > 0
    assert ctr.delivered + ctr.lost_channel + ctr.lost_receiver_failed == ctr.in_range


def test_latency_metrics_reflect_the_constant_latency_model() -> None:
    sc = _scenario(swarm={"n_robots": 4}, path={"length_m": 1500.0},
                   radio={"latency": {"kind": "constant", "delay_s": 0.05}})
    m = run(sc, seed=2).metrics
    assert m.latency_mean_s == pytest.approx(0.05)
    assert m.latency_max_s == pytest.approx(0.05)
    assert m.packet_delivery_ratio == 1.0


def test_tiny_max_time_times_out_and_still_returns_metrics() -> None:
    sc = _scenario(swarm={"n_robots": 4}, run={"max_time_s": 2.0})
    result = run(sc, seed=1)
    m = result.metrics
    assert m.timed_out is True
    assert m.arrived_fraction == 0.0
    assert math.isnan(m.travel_time_s)
    assert result.final_positions.shape == (4, 3)
    assert np.isfinite(result.final_positions).all()
    record = describe(result)
    assert record["metrics"]["timed_out"] is True
    assert record["seed"] == 1
    assert record["scenario"] == "small"


def test_run_that_times_out_during_travel_reports_partial_progress() -> None:
    # Long enough to start travelling, far too short to cover 3 km at 20 m/s.
    sc = _scenario(path={"length_m": 3000.0}, run={"max_time_s": 40.0, "init_max_s": 10.0})
    m = run(sc, seed=1).metrics
    assert m.timed_out is True
    assert m.arrived_fraction < 1.0
    assert m.control_steps > 0
    assert m.init_time_s <= 10.0


def test_init_repair_brings_a_hanging_robot_back_to_a_biconnected_start() -> None:
    # fig8_line_n5, seed 1: early repulsion leaves one robot with a single neighbour (docs/paper-notes.md,
    # "Initialisation"); the repair rule pulls it in until it has two.
    base = parse_scenario({"name": "init", "swarm": {"n_robots": 5}, "path": {"kind": "line"},
                           "run": {"max_time_s": 125.0, "init_repair": False}})
    plain = run(base, seed=1).metrics
    repaired = run(base.with_overrides({"run.init_repair": True}), seed=1).metrics
    assert not plain.init_biconnected and plain.init_time_s == base.run.init_max_s
    assert repaired.init_biconnected and repaired.init_time_s < base.run.init_max_s


def test_arrival_believed_under_a_huge_gps_error_is_not_counted_as_arrival() -> None:
    # sigma = 1 km: robots believe they are at T long before they are. They stop (their own decision,
    # on belief), but the metrics judge arrival on true positions: none arrived, T/L/E_ff undefined.
    sc = _scenario(faults={"gps": {"kind": "gaussian", "sigma_m": 1000.0}}, run={"max_time_s": 600.0})
    m = run(sc, seed=1).metrics
    assert m.false_arrivals > 0
    assert m.arrived_fraction < 1.0
    assert m.progress_mean_m < m.path_length_m - sc.radio.range_m
    assert math.isnan(m.travel_efficiency) and math.isnan(m.travel_distance_m)


def test_motion_metrics_of_a_run_where_nobody_arrived_are_undefined() -> None:
    sc = _scenario(path={"length_m": 3000.0}, run={"max_time_s": 40.0, "init_max_s": 10.0})
    m = run(sc, seed=1).metrics
    assert m.arrived_fraction == 0.0
    for name in ("travel_time_s", "completion_time_s", "travel_distance_m", "travel_efficiency",
                 "travel_variance_index"):
        assert math.isnan(getattr(m, name)), name
    assert 0.0 < m.travel_efficiency_progress <= 1.0
    assert m.travel_distance_to_t_m > m.path_length_m - m.progress_mean_m


def test_progress_efficiency_stays_at_most_one_where_the_papers_e_ff_exceeds_it(perfect: RunResult) -> None:
    # The back of the swarm stops short of T, so L < path length and E_ff > 1; measured on each robot's
    # own progress along P, efficiency is below 1, and L plus the distance left exceeds the path.
    m = perfect.metrics
    assert m.arrived_fraction == 1.0 and m.false_arrivals == 0
    # Progress counts from each robot's own start (some start ahead of S): on a line it cannot exceed
    # the distance travelled.
    assert m.travel_efficiency_progress <= 1.0 + 1e-9
    assert m.travel_distance_to_t_m >= m.path_length_m * 0.999


def test_ideal_channel_keeps_every_table_entry_current() -> None:
    # Ideal information: each robot hears every in-range neighbour a microsecond before each control
    # round, and an entry not refreshed at a round is gone by it.
    sc = _scenario(radio={"channel": "ideal"})
    m = run(sc, seed=1).metrics
    assert m.table_age_mean_s < 1e-5
    assert m.table_missing_fraction == 0.0
    assert m.table_out_of_range_fraction == 0.0
    assert m.packets_sent == pytest.approx(5 * m.sim_time_s / sc.motion.control_period_s, rel=0.05)


def test_ideal_channel_refuses_a_loss_model() -> None:
    with pytest.raises(ScenarioError, match=r"^radio.loss: must be empty when channel = 'ideal'"):
        _scenario(radio={"channel": "ideal", "loss": [{"kind": "bernoulli", "p": 0.1}]})


def test_original_profile_restores_the_first_readings_unless_a_field_is_set() -> None:
    sc = parse_scenario({"profile": "original", "adaptive": {"ratio_max": 2.0}})
    assert sc.motion.stop_slack == "followers" and sc.run.init_repair is False
    assert sc.adaptive.ratio_max == 2.0 and sc.adaptive.stable_rule == "range"
    # Switching profile by override brings the profile's readings, as a sweep grid over it would.
    back = sc.with_overrides({"profile": "fidelity"})
    assert back.motion.stop_slack == "all" and back.adaptive.ratio_max == 3.0
    assert back.adaptive.stable_rule == "desired" and back.run.init_repair is True


def test_field_defaults_are_the_fidelity_profile() -> None:
    from netswarm.config import PROFILES, Profile, Scenario

    sc = Scenario()
    for dotted, value in PROFILES[Profile.FIDELITY].items():
        table, key = dotted.split(".")
        assert getattr(getattr(sc, table), key) == value, dotted


@pytest.mark.parametrize("seed", [1, 2])
def test_dead_reckoned_neighbours_make_a_1hz_swarm_chatter_less_and_arrive_sooner(seed: int) -> None:
    def metrics(estimate: str):
        return run(parse_scenario({
            "swarm": {"n_robots": 10}, "path": {"kind": "sine", "length_m": 3000.0, "amplitude_m": 500.0},
            "motion": {"neighbour_estimate": estimate}}), seed).metrics

    heard, reckoned = metrics("last_heard"), metrics("dead_reckoning")
    assert reckoned.velocity_change_mean_mps < 0.5 * heard.velocity_change_mean_mps
    assert reckoned.travel_time_s < heard.travel_time_s
    assert reckoned.arrived_fraction == heard.arrived_fraction == 1.0
