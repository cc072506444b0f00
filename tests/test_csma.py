"""Carrier sense before sending (netswarm.radio.csma): listen, back off when busy, give up at the limit."""

from __future__ import annotations

import numpy as np

from netswarm.radio.csma import CarrierSense

T = 0.01  # airtime
TAU = 0.001  # sensing delay


def _cs(max_attempts: int = 100) -> CarrierSense:
    return CarrierSense(airtime_s=T, sense_delay_s=TAU, backoff_mean_s=0.05, max_attempts=max_attempts,
                        rng=np.random.default_rng(3))


def _send(cs: CarrierSense, times: list[float], senders: list[int], hears=lambda s, g, t: True):
    cs.offer(np.array(times), np.array(senders), np.zeros((len(times), 2)))
    return cs.send_due(10.0, hears)


def test_a_robot_that_hears_the_channel_busy_sends_later_once_it_is_idle() -> None:
    out = _send(_cs(), [0.0, 0.005], [1, 2])
    assert out.senders.tolist() == [1, 2]
    assert out.t_s[0] == 0.0 and out.t_s[1] >= T + TAU  # deferred past the first transmission (as heard)


def test_two_robots_starting_within_the_sensing_delay_both_send() -> None:
    out = _send(_cs(), [0.0, 0.0005], [1, 2])
    assert out.t_s.tolist() == [0.0, 0.0005]  # neither hears the other in time: they will collide


def test_a_robot_out_of_hearing_range_sends_at_once() -> None:
    out = _send(_cs(), [0.0, 0.005], [1, 2], hears=lambda s, g, t: False)
    assert out.t_s.tolist() == [0.0, 0.005]


def test_a_robot_never_sends_over_its_own_transmission() -> None:
    out = _send(_cs(), [0.0, 0.0005], [1, 1], hears=lambda s, g, t: False)
    assert out.t_s[1] >= T


def test_a_hello_is_given_up_after_max_attempts_busy_attempts() -> None:
    cs = _cs(max_attempts=1)
    out = _send(cs, [0.0, 0.005], [1, 2])
    assert out.senders.tolist() == [1] and out.given_up_t_s.tolist() == [0.005] and cs.attempts == 2


def test_attempts_not_yet_due_wait_for_the_next_call() -> None:
    cs = _cs()
    cs.offer(np.array([0.0, 0.005]), np.array([1, 2]), np.zeros((2, 2)))
    first = cs.send_due(0.008, lambda s, g, t: True)
    assert first.senders.tolist() == [1] and cs.pending == 1
    assert cs.send_due(10.0, lambda s, g, t: True).senders.tolist() == [2]
