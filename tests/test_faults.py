"""Fault injection (netswarm.world.faults, radio.jamming, radio.loss.WindowedLossModel): GPS error,
robot failure, loss bursts, jammed regions and clock drift behave as the scenario says."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import simpy

from netswarm.config import (
    GaussianGpsError,
    JammedRegionConfig,
    NoGpsError,
    ScenarioError,
    UniformGpsError,
    parse_scenario,
)
from netswarm.radio.delay import ConstantDelay
from netswarm.radio.jamming import JammedRegions
from netswarm.radio.loss import LossChain, WindowedLossModel
from netswarm.radio.medium import Medium, MediumObserver
from netswarm.radio.packets import Hello
from netswarm.sim import run
from netswarm.world.faults import clock_periods, gps_offsets


# ----------------------------------------------------------------------------------------- GPS error
def test_uniform_gps_error_has_magnitude_within_max_and_uniform_spread() -> None:
    off = gps_offsets(UniformGpsError(max_m=5.0), 20_000, 3, np.random.default_rng(1))
    assert off is not None
    mag = np.linalg.norm(off, axis=1)
    assert mag.max() <= 5.0
    assert mag.mean() == pytest.approx(2.5, abs=0.05)  # uniform in [0, 5]
    # Direction is isotropic: each axis averages to zero.
    np.testing.assert_allclose(off.mean(axis=0), 0.0, atol=0.05)


def test_gps_error_of_a_planar_swarm_stays_in_the_plane() -> None:
    for cfg in (UniformGpsError(max_m=5.0), GaussianGpsError(sigma_m=2.0)):
        off = gps_offsets(cfg, 500, 2, np.random.default_rng(2))
        assert off is not None
        assert (off[:, 2] == 0.0).all()
        assert np.abs(off[:, :2]).max() > 0.0


def test_gaussian_gps_error_has_the_configured_spread_per_axis() -> None:
    off = gps_offsets(GaussianGpsError(sigma_m=2.0), 20_000, 3, np.random.default_rng(3))
    assert off is not None
    np.testing.assert_allclose(off.std(axis=0), 2.0, rtol=0.03)


def test_no_gps_error_means_no_offsets() -> None:
    assert gps_offsets(NoGpsError(), 5, 3, np.random.default_rng(0)) is None


def test_gps_error_changes_believed_positions_but_run_stays_deterministic() -> None:
    sc = _scenario(faults={"gps": {"kind": "uniform", "max_m": 5.0}})
    a, b = run(sc, seed=4), run(sc, seed=4)
    assert a.metrics == b.metrics
    assert a.metrics != run(_scenario(), seed=4).metrics
    assert a.metrics.arrived_fraction == 1.0


# ------------------------------------------------------------------------------------- clock drift
def test_clock_drift_scales_each_period_within_the_bound() -> None:
    periods = np.array(clock_periods(1.0, 1000, 200.0, np.random.default_rng(5)))
    assert np.abs(periods - 1.0).max() <= 200e-6
    assert np.unique(periods).shape[0] == 1000
    assert clock_periods(1.0, 3, 0.0, np.random.default_rng(5)) == [1.0, 1.0, 1.0]


# ------------------------------------------------------------------------------------------ failures
def _scenario(**tables: dict[str, Any]):
    data: dict[str, Any] = {"name": "faults", "seed": 1, "swarm": {"n_robots": 6},
                            "path": {"kind": "line", "length_m": 2000.0}}
    data.update(tables)
    return parse_scenario(data)


class _Log:
    """Recorder keeping every transmission and every run event, plus per-step true positions."""

    def __init__(self) -> None:
        self.sent: list[tuple[float, int]] = []
        self.heard: list[tuple[float, int]] = []
        self.events: list[tuple[float, str, dict[str, Any]]] = []
        self.positions: list[tuple[float, np.ndarray]] = []
        log = self

        class Obs(MediumObserver):
            def on_transmit(self, t_s: float, hello: Hello, receivers: np.ndarray, distance_m: np.ndarray,
                            latency_s: np.ndarray) -> None:
                log.sent.append((t_s, hello.sender))
                log.heard.extend((t_s, int(r)) for r in receivers)

        self._obs = Obs()

    def medium_observer(self) -> MediumObserver:
        return self._obs

    def on_run_event(self, t_s: float, kind: str, data: dict[str, Any]) -> None:
        self.events.append((t_s, kind, data))

    def on_table_changes(self, t_s: float, changes: Any) -> None:
        return None

    def on_step(self, snap: Any) -> None:
        self.positions.append((snap.t_s, snap.true_position.copy()))

    def wants_steps(self) -> bool:
        return True

    def time_of(self, kind: str) -> float:
        return next(t for t, k, _ in self.events if k == kind)


def test_failed_robot_neither_sends_hears_nor_moves_after_its_failure_time() -> None:
    log = _Log()
    result = run(_scenario(faults={"failures": [{"at_s": 20.25, "robots": [2]}]}), recorder=log)
    t_fail = log.time_of("travel_start") + 20.25
    assert log.time_of("failed") == pytest.approx(t_fail)
    assert any(s == 2 for t, s in log.sent if t < t_fail)  # it was beaconing before
    assert not [t for t, s in log.sent if s == 2 and t > t_fail]
    assert not [t for t, r in log.heard if r == 2 and t > t_fail]
    after = [p[2] for t, p in log.positions if t > t_fail]
    assert len(after) > 10
    np.testing.assert_array_equal(after[0], after[-1])
    assert result.metrics.arrived_fraction == 1.0  # the live robots still arrive ...
    np.testing.assert_array_equal(result.final_positions[2], after[-1])  # ... the dead one stays put


def test_random_failures_pick_distinct_live_robots_reproducibly() -> None:
    sc = _scenario(faults={"failures": [{"at_s": 10.0, "count": 2}, {"at_s": 30.0, "count": 1}]})
    picks = []
    for _ in range(2):
        log = _Log()
        run(sc, seed=3, recorder=log)
        picks.append([d["robot"] for _, k, d in log.events if k == "failed"])
    assert picks[0] == picks[1]
    assert len(set(picks[0])) == 3


def test_random_failures_spare_the_leader() -> None:
    sc = _scenario(leader={"strategy": "hierarchical", "leader_id": 0},
                   faults={"failures": [{"at_s": 5.0, "count": 5}]})
    log = _Log()
    run(sc, seed=1, recorder=log)
    victims = {d["robot"] for _, k, d in log.events if k == "failed"}
    assert victims == {1, 2, 3, 4, 5}


@pytest.mark.parametrize(("faults", "field"), [
    ({"failures": [{"at_s": 1.0, "robots": [6]}]}, "faults.failures.0.robots"),
    ({"failures": [{"at_s": 1.0}]}, "faults.failures.0.robots"),
    ({"failures": [{"at_s": 1.0, "robots": [1], "count": 1}]}, "faults.failures.0.robots"),
    ({"loss_bursts": [{"start_s": 10.0, "end_s": 5.0}]}, "faults.loss_bursts.0.end_s"),
    ({"jammed": [{"centre": [0, 0, 0], "radius_m": -1.0}]}, "faults.jammed.0.radius_m"),
    ({"gps": {"kind": "uniform", "max_m": -1.0}}, "faults.gps"),
    ({"clock_drift_ppm": -5.0}, "faults.clock_drift_ppm"),
])
def test_malformed_faults_are_rejected_naming_the_field(faults: dict[str, Any], field: str) -> None:
    with pytest.raises(ScenarioError) as err:
        _scenario(faults=faults)
    assert str(err.value).startswith(field)
    assert "\n" not in str(err.value)


# --------------------------------------------------------------------------------------- loss bursts
def test_loss_burst_destroys_receptions_inside_its_window_only() -> None:
    now = [0.0]
    model = WindowedLossModel([(10.0, 20.0, 1.0)], lambda: now[0], np.random.default_rng(0))
    receivers = np.arange(50, dtype=np.int64)
    for t, expect_kept in [(5.0, 50), (10.0, 0), (19.9, 0), (20.0, 50), (float("nan"), 50)]:
        now[0] = t
        assert int(model.keep(0, receivers, np.zeros(0)).sum()) == expect_kept, t


def test_loss_burst_in_a_run_lowers_delivery_during_the_window() -> None:
    sc = _scenario(faults={"loss_bursts": [{"start_s": 10.0, "end_s": 40.0, "p": 1.0}]})
    log = _Log()
    result = run(sc, recorder=log)
    t0 = log.time_of("travel_start")
    assert not [t for t, _ in log.heard if t0 + 10.0 <= t < t0 + 40.0]
    assert [t for t, _ in log.heard if t0 + 40.0 <= t]
    assert result.metrics.packet_delivery_ratio < 1.0


# ------------------------------------------------------------------------------------------- jamming
class _Deliveries:
    def __init__(self) -> None:
        self.to: list[int] = []

    def __call__(self, t: float, hello: Hello, receivers: np.ndarray) -> None:
        self.to.extend(int(r) for r in receivers)


def test_jammed_region_delivers_nothing_to_robots_inside_it_while_active() -> None:
    clock = [float("nan")]
    jam = JammedRegions([JammedRegionConfig(centre=(100.0, 0.0, 0.0), radius_m=30.0, start_s=5.0,
                                            end_s=50.0)], dims=3, clock=lambda: clock[0])
    env = simpy.Environment()
    got = _Deliveries()
    medium = Medium(env, range_m=300.0, max_speed_mps=20.0, period_s=1.0, loss=LossChain([]),
                    delay=ConstantDelay(0.0), deliver=got, jam=jam)
    pos = np.array([[0.0, 0, 0], [100.0, 0, 0], [110.0, 10.0, 0], [200.0, 0, 0]])
    medium.refresh(pos, np.zeros((4, 3)), np.ones(4, dtype=bool), 0.0)
    cases = [(float("nan"), [1, 2, 3]), (4.0, [1, 2, 3]), (5.0, [3]), (49.0, [3]), (50.0, [1, 2, 3])]
    for t, expect in cases:
        clock[0] = t
        got.to.clear()
        medium.transmit(Hello(0, 0, 0.0, 0.0, 0.0, 0.0))
        assert got.to == expect, t
    ctr = medium.counters
    assert ctr.lost_jammed == 4
    assert ctr.delivered + ctr.lost_channel + ctr.lost_receiver_failed + ctr.lost_jammed == ctr.in_range


def test_planar_jammed_region_is_a_vertical_cylinder() -> None:
    jam = JammedRegions([JammedRegionConfig(centre=(0.0, 0.0, 0.0), radius_m=10.0)], dims=2,
                        clock=lambda: 1.0)
    inside = jam.jammed(np.array([[0.0, 5.0, 500.0], [0.0, 11.0, 0.0]]))
    assert inside.tolist() == [True, False]


def test_jammed_region_in_a_run_silences_robots_inside_it() -> None:
    # The swarm deploys around the origin: a wide region over the source jams everyone at the start.
    sc = _scenario(faults={"jammed": [{"centre": [0.0, 0.0, 0.0], "radius_m": 5000.0, "end_s": 8.0}]})
    log = _Log()
    result = run(sc, recorder=log)
    t0 = log.time_of("travel_start")
    assert not [t for t, _ in log.heard if t0 <= t < t0 + 8.0]
    assert [t for t, _ in log.heard if t < t0] and [t for t, _ in log.heard if t >= t0 + 8.0]
    assert result.counters.lost_jammed > 0
