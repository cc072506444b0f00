"""The batched medium of netswarm.radio.batch: a period's HELLOs decided together, the same receptions."""

from __future__ import annotations

import dataclasses

import numpy as np
import simpy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from netswarm.config import GilbertElliottLoss
from netswarm.radio.batch import Arrivals, expand_candidates, split_due
from netswarm.radio.delay import ConstantDelay, ExponentialDelay, UniformDelay
from netswarm.radio.loss import (
    BernoulliLossModel,
    DistanceLossModel,
    GilbertElliottLossModel,
    LossChain,
    WindowedLossModel,
)
from netswarm.radio.medium import Medium, MediumObserver
from netswarm.radio.packets import HELLO_WIDTH, Hello
from tests.twins import twins

RANGE_M = 100.0
VMAX = 20.0
PERIOD_S = 1.0


def test_expand_candidates_lists_each_senders_pairs_in_order() -> None:
    indptr = np.array([0, 2, 2, 5, 6])  # robot 0: pairs 0-1, robot 1: none, robot 2: 2-4, robot 3: 5
    hello_of, pair = expand_candidates(indptr, np.array([2, 0, 1, 2, 3]))
    assert hello_of.tolist() == [0, 0, 0, 1, 1, 3, 3, 3, 4]
    assert pair.tolist() == [2, 3, 4, 0, 1, 2, 3, 4, 5]


def _block(arrival: list[float], delay: list[float], period: int) -> Arrivals:
    k = len(arrival)
    return Arrivals(np.array(arrival), np.array(delay), np.zeros((k, HELLO_WIDTH)),
                    np.ones(k, dtype=np.int64), np.arange(k, dtype=np.int64), period)


def test_a_reception_due_exactly_at_a_step_is_seen_only_if_sent_before_the_previous_step() -> None:
    # SimPy runs same-time events in creation order: an arrival scheduled before the step's own timeout
    # (sent in an earlier period) comes first; one scheduled after it (this period) comes after.
    now = 2.0
    due, later = split_due(_block([1.5, 2.0, 2.5], [0.5, 0.5, 0.5], period=3), now, period=3)
    assert due is not None and later is not None
    assert due.arrival_s.tolist() == [1.5] and later.arrival_s.tolist() == [2.0, 2.5]
    due, later = split_due(_block([2.0, 2.5], [1.5, 1.5], period=2), now, period=3)
    assert due is not None and later is not None
    assert due.arrival_s.tolist() == [2.0] and later.arrival_s.tolist() == [2.5]


def test_a_zero_latency_reception_sent_at_the_step_time_is_due_at_once() -> None:
    due, later = split_due(_block([2.0], [0.0], period=3), 2.0, period=3)
    assert later is None and due is not None and due.size == 1


# ------------------------------------------------------------------------ batched == per-packet
def _loss(kind: str) -> LossChain:
    if kind == "none":
        return LossChain([])
    if kind == "bernoulli":
        return LossChain([BernoulliLossModel(0.3, np.random.default_rng(5))])
    if kind == "distance":
        return LossChain([DistanceLossModel(2.0, 0.6, RANGE_M, np.random.default_rng(5))])
    ge = GilbertElliottLoss(p_good_to_bad=0.2, p_bad_to_good=0.4, loss_good=0.1, loss_bad=0.8)
    return LossChain([GilbertElliottLossModel(ge, 8, np.random.default_rng(5)),
                      BernoulliLossModel(0.1, np.random.default_rng(6))])


def _delay(kind: str):
    return {"zero": lambda: ConstantDelay(0.0), "half": lambda: ConstantDelay(0.5),
            "long": lambda: ConstantDelay(1.0),
            "uniform": lambda: UniformDelay(0.0, 0.6, np.random.default_rng(7)),
            "exponential": lambda: ExponentialDelay(0.01, 0.4, np.random.default_rng(7))}[kind]()


class Seen(MediumObserver):
    """Every transmission and loss as the per-packet hooks report them, in order; a batched medium's
    ``on_batch`` is unrolled into the same sequence (per HELLO: its losses by reason, then its
    transmission)."""

    batched = True

    def __init__(self) -> None:
        self.events: list[tuple] = []

    def on_transmit(self, t_s, hello, receivers, distance_m, latency_s) -> None:
        self.events.append(("tx", t_s, hello.sender, hello.seq, receivers.tolist(), distance_m.tolist(),
                            np.asarray(latency_s).tolist()))

    def on_loss(self, t_s, hello, receivers, reason) -> None:
        self.events.append(("loss", t_s, hello.sender, hello.seq, receivers.tolist(), reason))

    def on_batch(self, t_s, rows, counts, receivers, distance_m, latency_s, losses) -> None:
        starts = np.concatenate(([0], np.cumsum(losses.runs)))
        runs_of = losses.hello[starts[:-1]] if losses.runs.shape[0] else np.zeros(0, dtype=np.int64)
        at = np.concatenate(([0], np.cumsum(counts)))
        for k in range(t_s.shape[0]):
            sender, seq = int(rows[k, 0]), int(rows[k, 1])
            for j in np.flatnonzero(runs_of == k).tolist():
                self.events.append(("loss", float(t_s[k]), sender, seq,
                                    losses.receivers[starts[j]:starts[j + 1]].tolist(), losses.reason[j]))
            sl = slice(at[k], at[k + 1])
            self.events.append(("tx", float(t_s[k]), sender, seq, receivers[sl].tolist(),
                                distance_m[sl].tolist(), latency_s[sl].tolist()))


def _simulate(batched: bool, pos0: np.ndarray, vels: list[np.ndarray],
              senders: list[tuple[int, float, float, bool]], loss_kind: str, delay_kind: str,
              fail: tuple[int, float] | None, observed: bool = False) -> tuple:
    """Drive one medium through len(vels) control periods; every reception as (arrival time, sender,
    seq, receiver, how many steps had begun when it was handed over) and the final counters."""
    env = simpy.Environment()
    got: list[tuple[float, int, int, int, int]] = []
    steps_begun = [0]

    def deliver(t: float, hello: Hello, receivers: np.ndarray) -> None:
        got.extend((t, hello.sender, hello.seq, int(r), steps_begun[0]) for r in receivers)

    def deliver_rows(arrival: np.ndarray, rows: np.ndarray, counts: np.ndarray,
                     receivers: np.ndarray) -> None:
        k = np.repeat(np.arange(counts.shape[0]), counts)
        got.extend((float(arrival[i]), int(rows[i, 0]), int(rows[i, 1]), int(r), steps_begun[0])
                   for i, r in zip(k.tolist(), receivers.tolist(), strict=True))

    medium = Medium(env, range_m=RANGE_M, max_speed_mps=VMAX, period_s=PERIOD_S, loss=_loss(loss_kind),
                    delay=_delay(delay_kind), deliver=deliver, exact=not batched, deliver_rows=deliver_rows)
    defaults = list(Hello(0, 0, 0.0, 0.0, 0.0, 0.0)[6:])  # what the reference's HELLOs carry
    medium.hello_rows = lambda t, s, q: np.column_stack(
        [s, q, t, np.zeros((s.shape[0], 3)), np.array([defaults] * s.shape[0])])
    seen = Seen() if observed else None
    medium.observer = seen
    medium.batched = batched and medium.batchable
    assert medium.batched == batched
    n = pos0.shape[0]
    alive = np.ones(n, dtype=bool)
    end_s = (len(vels) - 1) * PERIOD_S

    def stepper():
        pos = pos0.copy()
        for k, vel in enumerate(vels):
            medium.catch_up()
            steps_begun[0] += 1
            medium.refresh(pos, vel, alive, env.now)
            pos = pos + vel * PERIOD_S
            if k < len(vels) - 1:
                yield env.timeout(PERIOD_S)
        medium.close(env.now)  # the run's last step, as SwarmRun closes it

    def beacon(robot: int, phase: float, period: float):
        yield env.timeout(phase)
        seq = 0
        while env.now <= end_s and alive[robot]:
            if batched:
                medium.post(robot, seq)
            else:
                medium.transmit(Hello(robot, seq, env.now, 0.0, 0.0, 0.0))
            seq += 1
            yield env.timeout(period)

    def failure(robot: int, at_s: float):
        yield env.timeout(at_s)
        medium.mark_failed(robot)
        alive[robot] = False

    # Some beacons are created before the integrator and some after: at a step's instant, SimPy runs
    # the first kind before the step and the second after it.
    for robot, phase, period, early in senders:
        if early:
            env.process(beacon(robot, phase, period))
    env.process(stepper())
    for robot, phase, period, early in senders:
        if not early:
            env.process(beacon(robot, phase, period))
    if fail is not None:
        env.process(failure(*fail))
    env.run()
    counters = dataclasses.asdict(medium.settle())
    # The batched path hands over at its next catch-up; what matters is what each step saw.
    return sorted(got), counters, seen.events if seen is not None else None


@st.composite
def _scenario(draw):
    n = draw(st.integers(2, 8))
    coord = st.floats(-120.0, 120.0, allow_nan=False)
    pos = np.array([[draw(coord), draw(coord), 0.0] for _ in range(n)])
    speed = st.floats(-VMAX / 2, VMAX / 2, allow_nan=False)
    vels = [np.array([[draw(speed), draw(speed), 0.0] for _ in range(n)]) for _ in range(3)]
    phase = st.sampled_from([0.0, 0.25, 0.5, 1.0]) | st.floats(0.0, 1.0)
    senders = [(i, draw(phase), draw(st.sampled_from([0.25, 0.5, 1.0, 0.7])), draw(st.booleans()))
               for i in range(n)]
    fail = draw(st.none() | st.tuples(st.integers(0, n - 1), st.sampled_from([0.5, 1.0, 1.3])))
    return pos, vels, senders, fail


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_scenario(), st.sampled_from(["none", "bernoulli", "distance", "gilbert_elliott"]),
       st.sampled_from(["zero", "half", "long", "uniform", "exponential"]))
def test_property_batched_medium_equals_the_per_packet_reference(scenario, loss_kind, delay_kind) -> None:
    """Deciding a period's HELLOs together gives the per-packet reference's receptions (time, sender,
    seq, receiver, and the control step that first sees each), its losses and its counters, with
    HELLOs and arrivals on step instants, robots moving and a robot failing mid-period."""
    pos, vels, senders, fail = scenario
    reference = _simulate(False, pos, vels, senders, loss_kind, delay_kind, fail)
    batched = _simulate(True, pos, vels, senders, loss_kind, delay_kind, fail)
    assert batched == reference


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_scenario(), st.sampled_from(["none", "bernoulli", "gilbert_elliott"]),
       st.sampled_from(["zero", "half", "uniform"]))
def test_property_batched_medium_on_compiled_twins_equals_the_per_packet_reference(
        scenario, loss_kind, delay_kind) -> None:
    """The batched path's compiled twins (netswarm.compiled) decide what the
    per-packet reference decides, reception for reception and counter for counter."""
    pos, vels, senders, fail = scenario
    reference = _simulate(False, pos, vels, senders, loss_kind, delay_kind, fail)
    with twins(True):
        batched = _simulate(True, pos, vels, senders, loss_kind, delay_kind, fail)
    assert batched == reference


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_scenario(), st.sampled_from(["none", "bernoulli", "distance", "gilbert_elliott"]),
       st.sampled_from(["zero", "half", "uniform"]))
def test_property_batched_medium_reports_to_a_log_what_the_per_packet_path_reports(
        scenario, loss_kind, delay_kind) -> None:
    """With an observer (the MCAP log), the batched medium reports every transmission and every loss,
    with its reason, distance and latency, in the order the per-packet reference reports them."""
    pos, vels, senders, fail = scenario
    reference = _simulate(False, pos, vels, senders, loss_kind, delay_kind, fail, observed=True)
    batched = _simulate(True, pos, vels, senders, loss_kind, delay_kind, fail, observed=True)
    assert batched == reference


def test_loss_models_that_read_the_clock_take_the_per_packet_path() -> None:
    env = simpy.Environment()
    chain = LossChain([WindowedLossModel([(0.0, 1.0, 0.5)], lambda: env.now, np.random.default_rng(1))])
    medium = Medium(env, range_m=RANGE_M, max_speed_mps=VMAX, period_s=PERIOD_S, loss=chain,
                    delay=ConstantDelay(0.0), deliver=lambda t, h, r: None,
                    deliver_rows=lambda a, rows, c, r: None)
    medium.hello_rows = lambda t, s, q: np.zeros((s.shape[0], HELLO_WIDTH))
    assert not medium.batchable


@given(st.integers(0, 2**32 - 1), st.integers(1, 12), st.integers(0, 25))
def test_batched_paths_compiled_twins_repeat_numpy_to_the_bit(seed, n, m) -> None:
    """HELLO rows, candidate distances and the latency sum: each twin (netswarm.compiled) against numpy."""
    from netswarm.radio import batch, packets

    rng = np.random.default_rng(seed)
    senders = rng.integers(0, n, m)
    t = np.sort(rng.uniform(10.0, 10.5, m))
    seqs = rng.integers(0, 50, m)
    believed, vel = rng.normal(0.0, 300.0, (n, 3)), rng.normal(0.0, 10.0, (n, 3))
    advertised = np.asfortranarray(rng.normal(0.0, 5.0, (n, HELLO_WIDTH - 7)))
    with twins(True):
        got = packets.hello_rows(t, senders, seqs, t0_s=10.0, believed_m=believed, velocity_mps=vel,
                                 advertised=advertised, advert_step=3)
    with twins(False):
        want = packets.hello_rows(t, senders, seqs, t0_s=10.0, believed_m=believed, velocity_mps=vel,
                                  advertised=advertised, advert_step=3)
    assert np.array_equal(got, want)

    counts = rng.integers(0, 5, n)
    indptr = np.concatenate(([0], np.cumsum(counts)))
    size = int(indptr[-1])
    a, b2, c = rng.uniform(0.0, 9e4, size), rng.normal(0.0, 300.0, size), rng.uniform(0.0, 400.0, size)
    dst = rng.integers(0, n, size)
    got_c = batch._candidate_distances(indptr, senders, t, 10.0, a, b2, c, dst)
    want_c = batch.candidate_distances_numpy(indptr, senders, t, 10.0, a, b2, c, dst)
    assert all(np.array_equal(x, y) for x, y in zip(got_c, want_c, strict=True))
    heard = rng.integers(1, 9, m)
    assert batch._add_latencies(0.1, 0.037, heard) == batch.add_latencies_numpy(0.1, 0.037, heard)
