"""The HELLO broadcast process of netswarm.protocol.hello."""

from __future__ import annotations

import numpy as np
import pytest
import simpy

from netswarm.protocol.hello import broadcast_hello
from netswarm.radio.packets import Hello


class Beacon:
    """Runs one ``broadcast_hello`` process and records (time, seq) of every transmission."""

    def __init__(self, *, period_s: float = 1.0, jitter_s: float = 0.05, seed: int = 0, robot: int = 3,
                 alive_until_s: float = float("inf")) -> None:
        self.env = simpy.Environment()
        self.robot = robot
        self.alive_until_s = alive_until_s
        self.sent: list[tuple[float, Hello]] = []
        self.alive_checks: list[float] = []
        self.proc = self.env.process(broadcast_hello(
            self.env, robot, period_s=period_s, jitter_s=jitter_s, rng=np.random.default_rng(seed),
            send=self.send, is_alive=self.is_alive))

    def send(self, robot: int, seq: int) -> None:
        self.sent.append((self.env.now, Hello(robot, seq, self.env.now, 0.0, 0.0, 0.0)))

    def is_alive(self, robot: int) -> bool:
        assert robot == self.robot
        self.alive_checks.append(self.env.now)
        return self.env.now < self.alive_until_s

    def run(self, until: float) -> np.ndarray:
        self.env.run(until=until)
        return np.array([t for t, _ in self.sent])


def test_hello_rate_is_one_per_period_on_average() -> None:
    period = 0.5
    beacon = Beacon(period_s=period, jitter_s=0.1, seed=1)
    horizon = 1000 * period
    times = beacon.run(horizon)
    assert len(times) == pytest.approx(horizon / period, abs=2)
    intervals = np.diff(times)
    # Jitter is zero-mean: 999 intervals of sd 0.1/sqrt(3) give a mean within ~0.01 of the period.
    assert intervals.mean() == pytest.approx(period, abs=0.01)


def test_hello_intervals_stay_within_period_plus_minus_jitter() -> None:
    period, jitter = 1.0, 0.2
    times = Beacon(period_s=period, jitter_s=jitter, seed=2).run(2000.0)
    intervals = np.diff(times)
    assert intervals.min() >= period - jitter - 1e-9
    assert intervals.max() <= period + jitter + 1e-9
    # The jitter spreads over the whole allowed band rather than sitting at the nominal period.
    assert intervals.min() < period - 0.9 * jitter
    assert intervals.max() > period + 0.9 * jitter
    assert intervals.std() == pytest.approx(jitter / np.sqrt(3.0), rel=0.1)


def test_hello_jitter_does_not_repeat_across_draw_blocks() -> None:
    # Jitter is drawn in blocks of 256; every block must be fresh, or beacons would repeat a pattern.
    times = Beacon(period_s=1.0, jitter_s=0.1, seed=3).run(1200.0)
    intervals = np.diff(times)
    assert intervals.shape[0] > 3 * 256
    for k in (1, 2):
        same = np.isclose(intervals[: 256], intervals[256 * k: 256 * (k + 1)], rtol=0.0, atol=1e-12)
        assert same.mean() < 0.05


def test_hello_without_jitter_is_strictly_periodic() -> None:
    times = Beacon(period_s=0.25, jitter_s=0.0, seed=4).run(300.0)
    np.testing.assert_allclose(np.diff(times), 0.25, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_first_hello_is_sent_within_first_period(seed: int) -> None:
    period = 2.0
    times = Beacon(period_s=period, jitter_s=0.1, seed=seed).run(3 * period)
    assert 0.0 <= times[0] < period


def test_first_hello_phases_spread_over_the_period_across_robots() -> None:
    period = 1.0
    first = np.array([Beacon(period_s=period, seed=s).run(period)[0] for s in range(200)])
    assert np.all((first >= 0.0) & (first < period))
    assert first.mean() == pytest.approx(0.5, abs=0.1)
    assert first.min() < 0.05
    assert first.max() > 0.95


def test_hello_sequence_numbers_start_at_zero_and_increase_by_one() -> None:
    beacon = Beacon(period_s=1.0, jitter_s=0.3, seed=5, robot=7)
    beacon.run(600.0)
    seqs = [h.seq for _, h in beacon.sent]
    assert seqs == list(range(len(seqs)))
    assert len(seqs) > 256
    assert all(h.sender == 7 for _, h in beacon.sent)
    assert all(h.sent_at_s == t for t, h in beacon.sent)


def test_hello_stops_once_robot_is_no_longer_alive() -> None:
    beacon = Beacon(period_s=1.0, jitter_s=0.05, seed=6, alive_until_s=10.0)
    times = beacon.run(100.0)
    assert times.shape[0] >= 9
    assert times.max() < 10.0
    # The process checked liveness after the failure and then ended: no more wake-ups.
    assert beacon.alive_checks[-1] >= 10.0
    assert beacon.alive_checks[-1] < 10.0 + 1.05 + 1e-9
    assert sum(t >= 10.0 for t in beacon.alive_checks) == 1
    assert not beacon.proc.is_alive


def test_hello_never_sent_by_a_robot_dead_from_the_start() -> None:
    beacon = Beacon(alive_until_s=-1.0)
    assert beacon.run(50.0).shape == (0,)
    assert len(beacon.alive_checks) == 1
    assert not beacon.proc.is_alive


def test_hello_schedule_is_reproducible_from_the_seed() -> None:
    a = Beacon(seed=9, jitter_s=0.2).run(400.0)
    b = Beacon(seed=9, jitter_s=0.2).run(400.0)
    c = Beacon(seed=10, jitter_s=0.2).run(400.0)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


@pytest.mark.parametrize("block", [1, 7, 256])
def test_jitter_block_size_changes_no_send_time(monkeypatch: pytest.MonkeyPatch, block: int) -> None:
    # The block is a cost choice only: numpy draws a robot's uniforms one after another however many a
    # call asks for, so every block size sends at the same instants, bit for bit.
    reference = Beacon(jitter_s=0.05, seed=11).run(600.0)
    monkeypatch.setattr("netswarm.protocol.hello.JITTER_BLOCK", block)
    assert np.array_equal(Beacon(jitter_s=0.05, seed=11).run(600.0), reference)
