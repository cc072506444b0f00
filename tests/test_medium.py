"""The shared medium of netswarm.radio.medium: range at send time, failures, latency, counters."""

from __future__ import annotations

import math

import numpy as np
import pytest
import simpy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from netswarm.radio.delay import ConstantDelay, UniformDelay
from netswarm.radio.loss import BernoulliLossModel, LossChain
from netswarm.radio.medium import Medium
from netswarm.radio.packets import Hello
from netswarm.radio.pairs import candidate_pairs

RANGE_M = 100.0
VMAX = 20.0
PERIOD_S = 1.0


class Recorder:
    """A ``deliver`` callback that records every arrival as (t, hello, receivers)."""

    def __init__(self) -> None:
        self.calls: list[tuple[float, Hello, list[int]]] = []

    def __call__(self, t: float, hello: Hello, receivers: np.ndarray) -> None:
        self.calls.append((t, hello, [int(r) for r in receivers]))

    def receivers_of(self, sender: int) -> set[int]:
        return {r for _, h, rs in self.calls if h.sender == sender for r in rs}


def _hello(sender: int, seq: int = 0, t: float = 0.0) -> Hello:
    return Hello(sender, seq, t, 0.0, 0.0, 0.0)


def _medium(env: simpy.Environment, deliver: Recorder, *, delay_s: float = 0.0,
            loss: LossChain | None = None, delay=None) -> Medium:
    return Medium(env, range_m=RANGE_M, max_speed_mps=VMAX, period_s=PERIOD_S,
                  loss=loss if loss is not None else LossChain([]),
                  delay=delay if delay is not None else ConstantDelay(delay_s), deliver=deliver)


def _distances_from(pos: np.ndarray, s: int) -> np.ndarray:
    return np.linalg.norm(pos - pos[s], axis=1)


# --------------------------------------------------------------------------------- static geometry
def test_receivers_are_exactly_robots_within_range_at_rest() -> None:
    pos = np.array([[0, 0, 0], [50, 0, 0], [99.9, 0, 0], [100.1, 0, 0], [0, 70, 70], [0, 71, 71],
                    [-60, -79.9, 0], [500, 0, 0]], dtype=float)
    n = pos.shape[0]
    env = simpy.Environment()
    rec = Recorder()
    medium = _medium(env, rec)
    medium.refresh(pos, np.zeros((n, 3)), np.ones(n, dtype=bool), 0.0)
    for s in range(n):
        medium.transmit(_hello(s))
        d = _distances_from(pos, s)
        expected = {j for j in range(n) if j != s and d[j] <= RANGE_M}
        assert rec.receivers_of(s) == expected
    assert rec.receivers_of(0) == {1, 2, 4, 6}


def test_sender_never_receives_its_own_hello() -> None:
    pos = np.zeros((3, 3))
    env = simpy.Environment()
    rec = Recorder()
    medium = _medium(env, rec)
    medium.refresh(pos, np.zeros((3, 3)), np.ones(3, dtype=bool), 0.0)
    medium.transmit(_hello(1))
    assert rec.receivers_of(1) == {0, 2}


def test_isolated_sender_delivers_nothing_but_counts_as_sent() -> None:
    pos = np.array([[0, 0, 0], [1000, 0, 0]], dtype=float)
    env = simpy.Environment()
    rec = Recorder()
    medium = _medium(env, rec)
    medium.refresh(pos, np.zeros((2, 3)), np.ones(2, dtype=bool), 0.0)
    medium.transmit(_hello(0))
    assert rec.calls == []
    assert medium.counters.sent == 1
    assert medium.counters.in_range == 0


def test_single_robot_medium_transmits_to_nobody() -> None:
    env = simpy.Environment()
    rec = Recorder()
    medium = _medium(env, rec)
    medium.refresh(np.zeros((1, 3)), np.zeros((1, 3)), np.ones(1, dtype=bool), 0.0)
    medium.transmit(_hello(0))
    assert rec.calls == []
    assert medium.counters.sent == 1


def test_transmit_before_refresh_is_refused() -> None:
    medium = _medium(simpy.Environment(), Recorder())
    with pytest.raises(AssertionError, match="refresh"):
        medium.transmit(_hello(0))


# ---------------------------------------------------------------------------------- moving robots
def test_receivers_follow_robots_moving_during_the_period() -> None:
    # Robot 1 approaches robot 0 head-on at 2 x 20 m/s from 120 m: it enters range at tau = 0.5 s.
    # Robot 2 starts in range (95 m) and leaves at 10 m/s: out of range after tau = 0.5 s.
    pos = np.array([[0, 0, 0], [120, 0, 0], [0, 95, 0]], dtype=float)
    vel = np.array([[VMAX, 0, 0], [-VMAX, 0, 0], [0, 10, 0]], dtype=float)
    t0 = 10.0
    for tau, expected in [(0.0, {2}), (0.4, {2}), (0.6, {1}), (0.99, {1})]:
        env = simpy.Environment(initial_time=t0 + tau)
        rec = Recorder()
        medium = _medium(env, rec)
        medium.refresh(pos, vel, np.ones(3, dtype=bool), t0)
        medium.transmit(_hello(0, t=t0 + tau))
        assert rec.receivers_of(0) == expected, f"tau={tau}"


def test_pair_closing_from_beyond_range_is_a_candidate_and_is_heard_once_in_range() -> None:
    # 139 m apart at t0, closing at 2*Vmax = 40 m/s: within 100 m for tau >= 0.975 s. Such a pair must
    # be in the candidate list built at t0 even though it is out of range then.
    pos = np.array([[0, 0, 0], [139, 0, 0]], dtype=float)
    vel = np.array([[VMAX, 0, 0], [-VMAX, 0, 0]], dtype=float)
    env = simpy.Environment(initial_time=0.99)
    rec = Recorder()
    medium = _medium(env, rec)
    pairs = medium.refresh(pos, vel, np.ones(2, dtype=bool), 0.0)
    assert pairs.dst.tolist() == [1, 0]
    medium.transmit(_hello(0))
    medium.transmit(_hello(1))
    assert rec.receivers_of(0) == {1}
    assert rec.receivers_of(1) == {0}
    assert medium.counters.near_out_of_range == 0


@st.composite
def _swarm(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, float, float]:
    n = draw(st.integers(min_value=2, max_value=12))
    dims = draw(st.sampled_from([2, 3]))
    coords = st.floats(min_value=-250.0, max_value=250.0, allow_nan=False)
    pos = draw(arrays(np.float64, (n, 3), elements=coords))
    # Tiny components flushed to zero: squaring them underflows and the normalised vector is inexact.
    component = st.floats(-1.0, 1.0, allow_nan=False).map(lambda v: v if abs(v) > 1e-9 else 0.0)
    raw_vel = draw(arrays(np.float64, (n, 3), elements=component))
    speed_frac = draw(arrays(np.float64, (n,), elements=st.floats(0.0, 1.0, allow_nan=False)))
    if dims == 2:
        pos[:, 2] = 0.0
        raw_vel[:, 2] = 0.0
    norms = np.linalg.norm(raw_vel, axis=1)
    unit = np.divide(raw_vel, norms[:, None], out=np.zeros_like(raw_vel), where=norms[:, None] > 0)
    vel = unit * (VMAX * speed_frac)[:, None]
    t0 = draw(st.floats(min_value=0.0, max_value=1000.0, allow_nan=False))
    tau = draw(st.floats(min_value=0.0, max_value=PERIOD_S, allow_nan=False))
    return pos, vel, t0, tau


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_swarm())
def test_property_receivers_are_robots_in_range_at_exact_send_time_positions(swarm) -> None:
    pos, vel, t0, tau = swarm
    n = pos.shape[0]
    assert np.all(np.linalg.norm(vel, axis=1) <= VMAX * (1 + 1e-12))
    env = simpy.Environment(initial_time=t0 + tau)
    rec = Recorder()
    medium = _medium(env, rec)
    medium.refresh(pos, vel, np.ones(n, dtype=bool), t0)
    actual_tau = env.now - t0  # t0 + tau - t0 may round
    now_pos = pos + vel * actual_tau
    for s in range(n):
        before = len(rec.calls)
        medium.transmit(_hello(s, t=env.now))
        got = {r for _, _, rs in rec.calls[before:] for r in rs}
        d = _distances_from(now_pos, s)
        tol = 1e-6
        # Nothing is ever delivered beyond range...
        beyond = {j for j in got if d[j] > RANGE_M + tol}
        assert not beyond, f"sender {s} delivered to {beyond} at distances {d[list(beyond)]}"
        # ... and every robot clearly within range hears it.
        must = {j for j in range(n) if j != s and d[j] <= RANGE_M - tol}
        assert must <= got
        assert s not in got
    ctr = medium.counters
    assert ctr.delivered == sum(len(rs) for _, _, rs in rec.calls)
    assert ctr.delivered + ctr.lost_channel + ctr.lost_receiver_failed == ctr.in_range


# ------------------------------------------------------------------------------- receiver failure
def test_failed_receivers_hear_nothing_and_are_counted() -> None:
    pos = np.array([[0, 0, 0], [10, 0, 0], [20, 0, 0], [30, 0, 0], [500, 0, 0]], dtype=float)
    alive = np.array([True, False, True, False, False])
    env = simpy.Environment()
    rec = Recorder()
    medium = _medium(env, rec)
    medium.refresh(pos, np.zeros((5, 3)), alive, 0.0)
    medium.transmit(_hello(0))
    assert rec.receivers_of(0) == {2}
    ctr = medium.counters
    assert ctr.in_range == 3
    assert ctr.lost_receiver_failed == 2  # robot 4 is failed but out of range: not counted
    assert ctr.delivered == 1


def test_all_receivers_failed_means_no_delivery_call() -> None:
    pos = np.array([[0, 0, 0], [10, 0, 0]], dtype=float)
    env = simpy.Environment()
    rec = Recorder()
    medium = _medium(env, rec)
    medium.refresh(pos, np.zeros((2, 3)), np.array([True, False]), 0.0)
    medium.transmit(_hello(0))
    assert rec.calls == []
    assert medium.counters.lost_receiver_failed == 1


# ----------------------------------------------------------------------------------------- latency
def _transmit_at(env: simpy.Environment, medium: Medium, t: float, hello: Hello):
    yield env.timeout(t - env.now)
    medium.transmit(hello._replace(sent_at_s=env.now))


def test_zero_delay_delivers_at_send_time() -> None:
    pos = np.array([[0, 0, 0], [10, 0, 0], [20, 0, 0]], dtype=float)
    env = simpy.Environment()
    rec = Recorder()
    medium = _medium(env, rec, delay_s=0.0)
    medium.refresh(pos, np.zeros((3, 3)), np.ones(3, dtype=bool), 0.0)
    env.process(_transmit_at(env, medium, 0.3, _hello(0)))
    env.run()
    assert len(rec.calls) == 1
    t, hello, receivers = rec.calls[0]
    assert t == pytest.approx(0.3)
    assert hello.sent_at_s == pytest.approx(0.3)
    assert receivers == [1, 2]
    assert medium.counters.latency_max_s == 0.0


def test_constant_delay_delivers_whole_broadcast_at_send_time_plus_delay() -> None:
    pos = np.array([[0, 0, 0], [10, 0, 0], [20, 0, 0]], dtype=float)
    env = simpy.Environment()
    rec = Recorder()
    medium = _medium(env, rec, delay_s=0.05)
    medium.refresh(pos, np.zeros((3, 3)), np.ones(3, dtype=bool), 0.0)
    env.process(_transmit_at(env, medium, 0.3, _hello(0)))
    env.process(_transmit_at(env, medium, 0.7, _hello(2, seq=4)))
    env.run(until=0.34)
    assert rec.calls == []  # nothing arrives before its latency has passed
    env.run()
    assert [(round(t, 9), h.sender, rs) for t, h, rs in rec.calls] == [(0.35, 0, [1, 2]), (0.75, 2, [0, 1])]
    ctr = medium.counters
    assert ctr.delivered == 4
    assert ctr.mean_latency_s == pytest.approx(0.05)
    assert ctr.latency_max_s == pytest.approx(0.05)


def test_random_delay_schedules_each_reception_at_its_own_time() -> None:
    n = 8
    pos = np.zeros((n, 3))
    pos[:, 0] = np.arange(n) * 5.0
    env = simpy.Environment()
    rec = Recorder()
    medium = _medium(env, rec, delay=UniformDelay(0.1, 0.3, np.random.default_rng(4)))
    medium.refresh(pos, np.zeros((n, 3)), np.ones(n, dtype=bool), 0.0)
    env.process(_transmit_at(env, medium, 1.0, _hello(0)))
    env.run()
    assert sorted(r for _, _, rs in rec.calls for r in rs) == list(range(1, n))
    assert all(len(rs) == 1 for _, _, rs in rec.calls)
    times = np.array([t for t, _, _ in rec.calls])
    assert np.all(times >= 1.1 - 1e-12)
    assert np.all(times <= 1.3 + 1e-12)
    assert np.all(np.diff(times) >= 0.0)  # delivered in time order
    ctr = medium.counters
    assert ctr.latency_max_s == pytest.approx(times.max() - 1.0)
    assert ctr.mean_latency_s == pytest.approx(times.mean() - 1.0)


# ---------------------------------------------------------------------------------------- counters
def test_counters_are_consistent_under_loss_and_failures() -> None:
    rng = np.random.default_rng(0)
    n = 30
    pos = np.column_stack((rng.uniform(0, 300, n), rng.uniform(0, 300, n), np.zeros(n)))
    alive = rng.random(n) > 0.2
    env = simpy.Environment()
    rec = Recorder()
    medium = _medium(env, rec, loss=LossChain([BernoulliLossModel(0.3, np.random.default_rng(1))]))
    medium.refresh(pos, np.zeros((n, 3)), alive, 0.0)
    expected_in_range = 0
    expected_failed = 0
    for s in range(n):
        for _ in range(5):
            medium.transmit(_hello(s))
        d = _distances_from(pos, s)
        nbrs = [j for j in range(n) if j != s and d[j] <= RANGE_M]
        expected_in_range += 5 * len(nbrs)
        expected_failed += 5 * sum(not alive[j] for j in nbrs)
    ctr = medium.counters
    assert ctr.sent == 5 * n
    assert ctr.in_range == expected_in_range
    assert ctr.lost_receiver_failed == expected_failed
    assert ctr.lost_channel > 0
    assert ctr.delivered == sum(len(rs) for _, _, rs in rec.calls)
    assert ctr.delivered + ctr.lost_channel + ctr.lost_receiver_failed == ctr.in_range
    assert ctr.delivery_ratio == pytest.approx(ctr.delivered / ctr.in_range)
    heard_by_dead = {r for _, _, rs in rec.calls for r in rs if not alive[r]}
    assert heard_by_dead == set()


def test_delivery_ratio_and_latencies_are_undefined_when_nothing_was_in_range() -> None:
    medium = _medium(simpy.Environment(), Recorder())
    assert math.isnan(medium.counters.delivery_ratio)
    assert math.isnan(medium.counters.mean_latency_s)
    assert math.isnan(medium.counters.max_latency_s)


# ---------------------------------------------------------------------------------- candidate pairs
def test_candidate_pairs_are_symmetric_sorted_by_sender_and_match_brute_force() -> None:
    rng = np.random.default_rng(42)
    n = 40
    pos = rng.uniform(-400, 400, (n, 3))
    vel = rng.uniform(-5, 5, (n, 3))
    radius = 150.0
    pairs = candidate_pairs(pos, vel, 3.0, radius)
    assert pairs.t0_s == 3.0
    got = list(zip(pairs.src.tolist(), pairs.dst.tolist(), strict=True))
    assert set(got) == {(d, s) for s, d in got}
    assert got == sorted(got)  # by sender, then receiver
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=2)
    brute = [(i, j) for i in range(n) for j in range(n) if i != j and d[i, j] <= radius]
    assert got == brute
    # CSR layout: indptr slices each sender's receivers.
    assert pairs.indptr.shape == (n + 1,)
    for s in range(n):
        lo, hi = pairs.indptr[s], pairs.indptr[s + 1]
        assert set(pairs.src[lo:hi].tolist()) <= {s}
        assert pairs.dst[lo:hi].tolist() == [j for i, j in brute if i == s]
    # Squared-distance coefficients of |dp + dv tau|^2.
    dp = pos[pairs.dst] - pos[pairs.src]
    dv = vel[pairs.dst] - vel[pairs.src]
    np.testing.assert_allclose(pairs.a, (dp * dp).sum(1))
    np.testing.assert_allclose(pairs.b, (dp * dv).sum(1))
    np.testing.assert_allclose(pairs.c, (dv * dv).sum(1))


def test_candidate_pairs_true_pairs_are_those_within_range_at_t0() -> None:
    pos = np.array([[0, 0, 0], [90, 0, 0], [130, 0, 0]], dtype=float)
    pairs = candidate_pairs(pos, np.zeros((3, 3)), 0.0, 200.0)
    src, dst, dist = pairs.true_pairs(100.0)
    assert list(zip(src.tolist(), dst.tolist(), strict=True)) == [(0, 1), (1, 0), (1, 2), (2, 1)]
    np.testing.assert_allclose(dist, [90.0, 90.0, 40.0, 40.0])


def test_candidate_pairs_of_fewer_than_two_robots_are_empty() -> None:
    pairs = candidate_pairs(np.zeros((1, 3)), np.zeros((1, 3)), 0.0, 100.0)
    assert pairs.src.shape == (0,)
    assert pairs.indptr.tolist() == [0, 0]


def test_kd_tree_and_all_pairs_searches_give_identical_candidate_pairs() -> None:
    from netswarm.radio.pairs import _BRUTE_FORCE_MAX_N, _candidate_pairs_all

    rng = np.random.default_rng(7)
    n = 3 * _BRUTE_FORCE_MAX_N  # large enough that candidate_pairs takes the k-d tree
    pos = rng.uniform(-1000, 1000, (n, 3))
    pos[:, 2] *= 0.05
    vel = rng.uniform(-20, 20, (n, 3))
    tree, every = candidate_pairs(pos, vel, 2.0, 321.0), _candidate_pairs_all(pos, vel, 2.0, 321.0)
    assert tree.src.shape[0] > n  # the comparison is not vacuous
    for name in ("indptr", "src", "dst", "a", "b", "c"):
        np.testing.assert_array_equal(getattr(tree, name), getattr(every, name), err_msg=name)


# ------------------------------------------------------------------------ fast path == exact path
@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_swarm(), st.lists(st.booleans(), min_size=12, max_size=12), st.floats(0.0, 0.9), st.booleans())
def test_property_precomputed_receivers_equal_the_per_packet_range_test(swarm, alive_bits, p,
                                                                        perfect) -> None:
    """The medium reuses a per-period receiver list for senders whose candidates are all clearly in or
    out of range; ``exact=True`` range-tests every packet. Both must deliver the same packets to the
    same robots at the same times, report the same losses and count alike, observed or not."""
    from netswarm.radio.medium import MediumObserver

    class Seen(MediumObserver):
        def __init__(self) -> None:
            self.events: list[tuple] = []

        def on_transmit(self, t_s, hello, receivers, distance_m, latency_s) -> None:
            self.events.append(("tx", t_s, hello.sender, receivers.tolist(), distance_m.tolist(),
                                np.asarray(latency_s).tolist()))

        def on_loss(self, t_s, hello, receivers, reason) -> None:
            self.events.append(("loss", t_s, hello.sender, receivers.tolist(), reason))

    pos, vel, t0, _ = swarm
    n = pos.shape[0]
    alive = np.array(alive_bits[:n])
    outcomes = []
    for exact, observer in ((False, None), (True, None), (False, Seen()), (True, Seen())):
        env = simpy.Environment(initial_time=t0)
        rec = Recorder()
        # A perfect network (no loss model, one constant latency) has its own shortcut; test it too.
        loss = LossChain([] if perfect else [BernoulliLossModel(p, np.random.default_rng(5))])
        delay = ConstantDelay(0.05) if perfect else UniformDelay(0.0, 0.2, np.random.default_rng(6))
        medium = Medium(env, range_m=RANGE_M, max_speed_mps=VMAX, period_s=PERIOD_S, loss=loss,
                        delay=delay, deliver=rec, exact=exact)
        medium.observer = observer
        medium.refresh(pos, vel, alive, t0)
        for k, tau in enumerate(np.linspace(0.0, PERIOD_S, 5)):
            if t0 + float(tau) > env.now:
                env.run(until=t0 + float(tau))
            for s in range(n):
                medium.transmit(_hello(s, seq=k, t=env.now))
        env.run()
        outcomes.append((rec.calls, medium.counters, observer.events if observer else None))
    assert outcomes[0][:2] == outcomes[1][:2] == outcomes[2][:2] == outcomes[3][:2]
    assert outcomes[2][2] == outcomes[3][2]
