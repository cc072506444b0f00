"""Airtime, collisions and half-duplex (netswarm.radio.phy), and the protocol model in a run."""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

import numpy as np
import pytest

from netswarm.config import Scenario, ScenarioError, SinrPhy, parse_scenario
from netswarm.radio.phy import LinkBudget, Transmissions, below_sinr, interference_losses, overlapping
from netswarm.record.replay import LogMetrics
from netswarm.result import RunResult
from netswarm.sim import run


def _tx(t: list[float], sender: list[int], audible: list[list[int]],
        dist: list[list[float]]) -> Transmissions:
    ptr = np.concatenate(([0], np.cumsum([len(a) for a in audible]))).astype(np.int64)
    return Transmissions(np.array(t), np.array(sender), ptr,
                         np.array([r for a in audible for r in a], dtype=np.int64),
                         np.array([d for ds in dist for d in ds], dtype=float))


def test_airtimes_overlap_when_their_starts_are_less_than_one_airtime_apart() -> None:
    t = np.array([0.0, 0.5, 1.0, 1.4, 3.0])
    h, g = overlapping(t, np.arange(5), airtime_s=1.0)
    # 0 and 0.5, 0.5 and 1.0, 0.5 and 1.4, 1.0 and 1.4 overlap; 1.4 and 3.0 do not, nor 0 and 1.0.
    assert sorted(zip(h.tolist(), g.tolist(), strict=True)) == [
        (0, 1), (1, 0), (1, 2), (1, 3), (2, 1), (2, 3), (3, 1), (3, 2)]


def test_a_receiver_transmitting_during_a_hello_loses_it_to_half_duplex() -> None:
    # 0 -> {1, 2} at t=0; robot 1 transmits at t=0.5 (airtime 1): robot 1 cannot hear HELLO 0,
    # and robot 2 hears both, so HELLO 0 collides there.
    tx = _tx([0.0, 0.5], [0, 1], [[1, 2], [0, 2]], [[100.0, 100.0], [100.0, 50.0]])
    h, g = overlapping(tx.t_s, np.array([0]), 1.0)
    hd, col = interference_losses(tx, h, g, np.array([0, 0]), np.array([1, 2]), np.array([100.0, 100.0]),
                                  3, capture_db=None, path_loss_exponent=3.0)
    assert hd.tolist() == [True, False]
    assert col.tolist() == [False, True]


def test_an_interferer_out_of_the_receivers_range_does_not_collide() -> None:
    tx = _tx([0.0, 0.5], [0, 3], [[1, 2], [2]], [[100.0, 100.0], [120.0]])  # robot 1 cannot hear robot 3
    h, g = overlapping(tx.t_s, np.array([0]), 1.0)
    hd, col = interference_losses(tx, h, g, np.array([0, 0]), np.array([1, 2]), np.array([100.0, 100.0]),
                                  4, capture_db=None, path_loss_exponent=3.0)
    assert not hd.any() and col.tolist() == [False, True]


@pytest.mark.parametrize(("interferer_m", "survives"), [(200.0, True), (120.0, False)])
def test_capture_keeps_a_hello_enough_db_above_the_interferer(interferer_m: float, survives: bool) -> None:
    # Wanted sender at 100 m; path-loss exponent 3: an interferer at 200 m is 9.03 dB weaker, at 120 m
    # 2.4 dB; capture needs 6 dB.
    tx = _tx([0.0, 0.5], [0, 3], [[2], [2]], [[100.0], [interferer_m]])
    h, g = overlapping(tx.t_s, np.array([0]), 1.0)
    _, col = interference_losses(tx, h, g, np.array([0]), np.array([2]), np.array([100.0]), 4,
                                 capture_db=6.0, path_loss_exponent=3.0)
    assert col.tolist() == [not survives]


def _nan_safe(d: dict) -> dict:
    return {k: "nan" if isinstance(v, float) and v != v else v for k, v in d.items()}


def _dense(**phy: object) -> dict:
    return {"swarm": {"n_robots": 20}, "path": {"kind": "line"},
            "radio": {"phy": {"kind": "protocol", **phy}}, "run": {"max_time_s": 120.0}}


def test_a_run_with_long_hellos_loses_them_to_collisions_and_counts_every_reception() -> None:
    r = run(parse_scenario(_dense(hello_bytes=20_000)), 1)  # 160 ms airtime
    c = r.counters
    assert c.lost_collision > 0 and c.lost_half_duplex > 0
    assert c.in_range == (c.delivered + c.late + c.lost_channel + c.lost_receiver_failed + c.lost_jammed
                          + c.lost_half_duplex + c.lost_collision)
    # Latency is the airtime plus the latency model's (zero) delay.
    assert c.mean_latency_s == pytest.approx(20_000 * 8 / 1e6)
    # The run's metrics give the same losses as shares of the in-range receptions.
    assert r.metrics.lost_collision_fraction == c.lost_collision / c.in_range
    assert r.metrics.lost_half_duplex_fraction == c.lost_half_duplex / c.in_range
    assert r.metrics.lost_channel_fraction == 0.0


def test_the_paper_disc_has_no_airtime_and_loses_nothing_to_collisions() -> None:
    r = run(parse_scenario({**_dense(), "radio": {}}), 1)
    assert r.counters.lost_collision == r.counters.lost_half_duplex == 0
    assert r.metrics.lost_collision_fraction == r.metrics.lost_half_duplex_fraction == 0.0


def _logged_and_replayed(sc: Scenario, seed: int) -> tuple[RunResult, LogMetrics]:
    """The run with an MCAP log, and what the log's replay makes of it."""
    from netswarm.record.mcap_sink import McapRecorder
    from netswarm.record.replay import metrics_from_log

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        with McapRecorder(sc, seed, path=path, command=["test"]) as rec:
            logged = run(sc, seed, recorder=rec)
        return logged, metrics_from_log(path)


def test_a_logged_protocol_run_is_the_same_run_and_its_log_replays_to_the_same_counters() -> None:
    sc = parse_scenario(_dense(hello_bytes=20_000, capture_db=6.0))
    logged, replayed = _logged_and_replayed(sc, 2)
    plain = run(sc, 2)
    assert dataclasses.asdict(logged.counters) == dataclasses.asdict(plain.counters)
    assert _nan_safe(logged.metrics.as_dict()) == _nan_safe(plain.metrics.as_dict())
    assert dataclasses.asdict(replayed.counters) == dataclasses.asdict(plain.counters)


@pytest.mark.parametrize(("extra", "message"), [
    ({"radio": {"channel": "ideal", "phy": {"kind": "protocol"}}}, "radio.phy.kind: must be 'range'"),
    ({"radio": {"phy": {"kind": "protocol"}},
      "faults": {"loss_bursts": [{"start_s": 1.0, "end_s": 2.0, "p": 0.5}]}},
     "faults.loss_bursts: not available with radio.phy.kind = 'protocol'"),
    ({"radio": {"phy": {"kind": "protocol", "bit_rate_bps": 0}}}, "radio.phy.protocol.bit_rate_bps"),
    ({"radio": {"channel": "ideal", "phy": {"kind": "sinr"}}}, "radio.phy.kind: must be 'range'"),
])
def test_protocol_model_combinations_it_cannot_honour_are_refused_in_one_line(extra: dict,
                                                                               message: str) -> None:
    with pytest.raises(ScenarioError) as err:
        parse_scenario(extra)
    assert message in str(err.value) and "\n" not in str(err.value)


# ------------------------------------------------------------------------------------------ SINR
def _budget() -> LinkBudget:
    return LinkBudget(tx_power_dbm=20.0, noise_floor_dbm=-111.0, sinr_threshold_db=10.0,
                      path_loss_exponent=3.0, reference_loss_db=46.6777)


def test_received_power_is_ns3_log_distance_with_its_defaults() -> None:
    # ns-3 LogDistancePropagationLossModel: L = 46.6777 dB + 10 * 3 * log10(d / 1 m); 20 dBm sent.
    got = _budget().received_dbm(np.array([1.0, 10.0, 100.0, 300.0, 0.5]))
    np.testing.assert_allclose(got, [-26.6777, -56.6777, -86.6777, -100.9913, -26.6777], atol=1e-4)


def test_the_default_link_budget_reaches_the_papers_rc() -> None:
    assert SinrPhy().reach_m == pytest.approx(300.2, abs=0.05)
    # 6 dB less power: 10 ** (-6 / 30) of the reach.
    assert SinrPhy(tx_power_dbm=14.0).reach_m == pytest.approx(300.2 * 10 ** (-0.2), rel=1e-4)


def test_interference_adds_up_two_interferers_fail_a_hello_each_alone_spares() -> None:
    # The HELLO from 100 m (-86.68 dBm); each interferer 270 m from the receiver (-99.62 dBm): alone
    # the SINR is 12.6 dB, both together 9.8 dB, below the 10 dB threshold.
    one = _tx([0.0, 0.5], [0, 3], [[2], [2]], [[100.0], [270.0]])
    two = _tx([0.0, 0.5, 0.6], [0, 3, 4], [[2], [2], [2]], [[100.0], [270.0], [270.0]])
    for tx, lost in ((one, False), (two, True)):
        h, g = overlapping(tx.t_s, np.array([0]), 1.0)
        got = below_sinr(tx, h, g, np.array([0]), np.array([2]), np.array([100.0]), 5, _budget())
        assert got.tolist() == [lost]


def test_a_hello_beyond_the_link_budgets_reach_is_lost_below_sinr_without_any_interferer() -> None:
    tx = _tx([0.0], [0], [[1, 2]], [[150.0, 250.0]])
    h, g = overlapping(tx.t_s, np.array([0]), 1.0)
    weak = LinkBudget(14.0, -111.0, 10.0, 3.0, 46.6777)  # reaches 189 m
    got = below_sinr(tx, h, g, np.array([0, 0]), np.array([1, 2]), np.array([150.0, 250.0]), 3, weak)
    assert got.tolist() == [False, True]


def test_a_sinr_run_counts_its_losses_and_its_log_replays_to_the_same_counters() -> None:
    sc = parse_scenario({**_dense(), "radio": {"phy": {"kind": "sinr", "hello_bytes": 20_000,
                                                       "tx_power_dbm": 17.0}}})
    logged, replayed = _logged_and_replayed(sc, 3)
    c = logged.counters
    assert c.lost_below_sinr > 0 and c.lost_half_duplex > 0 and c.lost_collision == 0
    assert c.in_range == (c.delivered + c.late + c.lost_channel + c.lost_receiver_failed + c.lost_jammed
                          + c.lost_half_duplex + c.lost_collision + c.lost_below_sinr)
    assert logged.metrics.lost_below_sinr_fraction == c.lost_below_sinr / c.in_range
    plain = run(sc, 3)
    assert dataclasses.asdict(replayed.counters) == dataclasses.asdict(plain.counters)
    assert dataclasses.asdict(plain.counters) == dataclasses.asdict(c)


def test_a_carrier_sense_run_that_gives_hellos_up_logs_them_and_replays_to_the_same_counters() -> None:
    sc = parse_scenario({**_dense(), "radio": {"phy": {"kind": "protocol", "hello_bytes": 20_000,
                                                       "carrier_sense": {"max_attempts": 2}}}})
    logged, replayed = _logged_and_replayed(sc, 4)
    c = logged.counters
    assert c.deferred > 0  # 160 ms HELLOs from 20 robots: the channel is often busy
    assert dataclasses.asdict(replayed.counters) == dataclasses.asdict(c)
    assert dataclasses.asdict(run(sc, 4).counters) == dataclasses.asdict(c)
