"""Loss models of netswarm.radio.loss: rates, bursts and chaining."""

from __future__ import annotations

import numpy as np
import pytest

from netswarm.config import BernoulliLoss, DistanceLoss, GilbertElliottLoss, NoLoss
from netswarm.radio.loss import (
    BernoulliLossModel,
    DistanceLossModel,
    GilbertElliottLossModel,
    LossChain,
    build_loss_chain,
)

N_DRAWS = 20_000


def _binomial_tolerance(p: float, n: int, sigmas: float = 5.0) -> float:
    return sigmas * float(np.sqrt(p * (1.0 - p) / n))


def _keep_one_link(model, n_packets: int, sender: int = 0, receiver: int = 1) -> np.ndarray:
    """Step one directed link ``n_packets`` times; True where the reception survived."""
    receivers = np.array([receiver], dtype=np.int64)
    dist = np.array([10.0])
    return np.array([bool(model.keep(sender, receivers, dist)[0]) for _ in range(n_packets)])


def _loss_run_lengths(kept: np.ndarray) -> np.ndarray:
    """Lengths of the maximal runs of consecutive losses in a keep-sequence."""
    lost = np.concatenate(([0], (~kept).astype(np.int8), [0]))
    edges = np.diff(lost)
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    return ends - starts


# ------------------------------------------------------------------------------------------- bernoulli
@pytest.mark.parametrize("p", [0.05, 0.2, 0.5])
def test_bernoulli_loss_rate_matches_p(p: float) -> None:
    model = BernoulliLossModel(p, np.random.default_rng(1234))
    receivers = np.arange(N_DRAWS, dtype=np.int64)
    keep = model.keep(0, receivers, np.full(N_DRAWS, 50.0))
    assert keep.shape == (N_DRAWS,)
    assert keep.dtype == np.bool_
    loss_rate = 1.0 - keep.mean()
    assert loss_rate == pytest.approx(p, abs=_binomial_tolerance(p, N_DRAWS))


def test_bernoulli_with_p_zero_keeps_everything_and_p_one_loses_everything() -> None:
    receivers = np.arange(1000, dtype=np.int64)
    dist = np.full(1000, 1.0)
    assert BernoulliLossModel(0.0, np.random.default_rng(0)).keep(3, receivers, dist).all()
    assert not BernoulliLossModel(1.0, np.random.default_rng(0)).keep(3, receivers, dist).any()


def test_bernoulli_same_seed_gives_same_losses() -> None:
    receivers = np.arange(500, dtype=np.int64)
    dist = np.full(500, 1.0)
    a = BernoulliLossModel(0.3, np.random.default_rng(9)).keep(0, receivers, dist)
    b = BernoulliLossModel(0.3, np.random.default_rng(9)).keep(0, receivers, dist)
    np.testing.assert_array_equal(a, b)


# ------------------------------------------------------------------------------------------- distance
def test_distance_loss_probability_follows_power_law_of_distance_over_range() -> None:
    range_m, exponent, loss_at_range = 300.0, 2.5, 0.6
    model = DistanceLossModel(exponent, loss_at_range, range_m, np.random.default_rng(0))
    d = np.array([0.0, 30.0, 150.0, 240.0, 299.0, 300.0])
    expected = loss_at_range * (d / range_m) ** exponent
    np.testing.assert_allclose(model.loss_probability(d), expected, rtol=1e-12, atol=0.0)
    assert model.loss_probability(np.array([0.0]))[0] == 0.0
    assert model.loss_probability(np.array([range_m]))[0] == pytest.approx(loss_at_range)


def test_distance_loss_probability_is_monotone_in_distance() -> None:
    model = DistanceLossModel(4.0, 0.5, 300.0, np.random.default_rng(0))
    p = model.loss_probability(np.linspace(0.0, 300.0, 101))
    assert np.all(np.diff(p) >= 0.0)


@pytest.mark.parametrize("distance_m", [120.0, 200.0, 280.0])
def test_distance_loss_empirical_rate_at_fixed_distance_matches_formula(distance_m: float) -> None:
    range_m, exponent, loss_at_range = 300.0, 2.0, 0.8
    model = DistanceLossModel(exponent, loss_at_range, range_m, np.random.default_rng(77))
    p = loss_at_range * (distance_m / range_m) ** exponent
    keep = model.keep(0, np.arange(N_DRAWS, dtype=np.int64), np.full(N_DRAWS, distance_m))
    assert 1.0 - keep.mean() == pytest.approx(p, abs=_binomial_tolerance(p, N_DRAWS))


def test_distance_loss_differs_per_reception_by_its_own_distance() -> None:
    # Half the receptions close (no loss at d=0), half at the range limit (loss_at_range = 1).
    model = DistanceLossModel(1.0, 1.0, 300.0, np.random.default_rng(5))
    dist = np.concatenate((np.zeros(1000), np.full(1000, 300.0)))
    keep = model.keep(0, np.arange(2000, dtype=np.int64), dist)
    assert keep[:1000].all()
    assert not keep[1000:].any()


# ------------------------------------------------------------------------------------- gilbert-elliott
def test_gilbert_elliott_stationary_loss_formula() -> None:
    cfg = GilbertElliottLoss(p_good_to_bad=0.05, p_bad_to_good=0.3, loss_good=0.1, loss_bad=0.9)
    model = GilbertElliottLossModel(cfg, n_robots=4, rng=np.random.default_rng(0))
    pi_b = 0.05 / 0.35
    assert model.stationary_bad == pytest.approx(pi_b)
    assert model.stationary_loss == pytest.approx((1 - pi_b) * 0.1 + pi_b * 0.9)


@pytest.mark.parametrize(
    ("p_gb", "p_bg", "loss_good", "loss_bad"),
    [(0.05, 0.3, 0.0, 1.0), (0.1, 0.2, 0.05, 0.7)],
)
def test_gilbert_elliott_long_run_loss_rate_matches_stationary_loss(
    p_gb: float, p_bg: float, loss_good: float, loss_bad: float
) -> None:
    cfg = GilbertElliottLoss(p_good_to_bad=p_gb, p_bad_to_good=p_bg, loss_good=loss_good,
                             loss_bad=loss_bad)
    n_robots = 21
    model = GilbertElliottLossModel(cfg, n_robots=n_robots, rng=np.random.default_rng(2024))
    receivers = np.arange(1, n_robots, dtype=np.int64)  # 20 independent links from robot 0
    dist = np.full(receivers.shape[0], 10.0)
    kept = np.array([model.keep(0, receivers, dist) for _ in range(1000)])  # 20000 receptions
    # Each link is a Markov chain, so draws are correlated: widen the binomial bound by the
    # chain's variance inflation (1 + lambda) / (1 - lambda), lambda = 1 - p_gb - p_bg.
    lam = 1.0 - p_gb - p_bg
    tol = _binomial_tolerance(model.stationary_loss, kept.size) * np.sqrt((1 + lam) / (1 - lam))
    assert 1.0 - kept.mean() == pytest.approx(model.stationary_loss, abs=tol)


def test_gilbert_elliott_losses_come_in_bursts_of_mean_length_one_over_p_bad_to_good() -> None:
    p_bg = 0.25
    cfg = GilbertElliottLoss(p_good_to_bad=0.05, p_bad_to_good=p_bg, loss_good=0.0, loss_bad=1.0)
    model = GilbertElliottLossModel(cfg, n_robots=2, rng=np.random.default_rng(31))
    kept = _keep_one_link(model, N_DRAWS)
    runs = _loss_run_lengths(kept)
    assert runs.shape[0] > 300
    # Bad-state sojourns are geometric with mean 1/p_bg and sd sqrt(1 - p_bg)/p_bg.
    tol = 5.0 * np.sqrt(1 - p_bg) / p_bg / np.sqrt(runs.shape[0])
    assert runs.mean() == pytest.approx(1.0 / p_bg, abs=tol)
    # Independent loss at the same rate would give runs of mean 1 / (1 - rate), far shorter.
    rate = 1.0 - kept.mean()
    assert runs.mean() > 2.0 / (1.0 - rate)


def test_gilbert_elliott_each_directed_link_keeps_its_own_persistent_state() -> None:
    # Transitions so rare that a link's first (stationary, 50/50) state lasts the whole test: every
    # directed link is then either always lost or always kept, and i->j is independent of j->i.
    cfg = GilbertElliottLoss(p_good_to_bad=1e-12, p_bad_to_good=1e-12, loss_good=0.0, loss_bad=1.0)
    n = 30
    model = GilbertElliottLossModel(cfg, n_robots=n, rng=np.random.default_rng(8))
    kept = np.zeros((5, n, n), dtype=bool)
    for rep in range(5):
        for s in range(n):
            receivers = np.array([r for r in range(n) if r != s], dtype=np.int64)
            kept[rep, s, receivers] = model.keep(s, receivers, np.ones(n - 1))
    assert (kept == kept[0]).all(), "a link changed state although transitions are ~impossible"
    off_diag = ~np.eye(n, dtype=bool)
    bad_fraction = 1.0 - kept[0][off_diag].mean()
    assert bad_fraction == pytest.approx(0.5, abs=0.1)
    upper = np.triu(np.ones((n, n), dtype=bool), k=1)
    disagree = (kept[0] != kept[0].T)[upper].mean()
    assert disagree == pytest.approx(0.5, abs=0.1)


# ------------------------------------------------------------------------------------------- chain
class _FixedMask:
    """A stub model that keeps a fixed mask and records what it was asked about."""

    name = "fixed"
    uses_distance = True

    def __init__(self, mask: list[bool]) -> None:
        self.mask = np.array(mask, dtype=bool)
        self.calls: list[np.ndarray] = []

    def keep(self, sender: int, receivers: np.ndarray, distance_m: np.ndarray) -> np.ndarray:
        self.calls.append(receivers.copy())
        return self.mask.copy()


def test_loss_chain_keeps_a_reception_only_if_every_model_keeps_it() -> None:
    a = _FixedMask([True, True, False, False])
    b = _FixedMask([True, False, True, False])
    chain = LossChain([a, b])
    receivers = np.array([4, 5, 6, 7], dtype=np.int64)
    keep = chain.keep(0, receivers, np.ones(4))
    np.testing.assert_array_equal(keep, [True, False, False, False])


def test_loss_chain_asks_every_model_about_every_candidate() -> None:
    a = _FixedMask([False, False, False])
    b = _FixedMask([True, True, True])
    receivers = np.array([1, 2, 3], dtype=np.int64)
    assert not LossChain([a, b]).keep(0, receivers, np.ones(3)).any()
    np.testing.assert_array_equal(b.calls[0], receivers)


def test_empty_loss_chain_is_falsy_and_keeps_everything() -> None:
    chain = LossChain([])
    assert not chain
    assert chain.keep(0, np.arange(5, dtype=np.int64), np.ones(5)).all()
    assert LossChain([_FixedMask([True])])


def test_loss_chain_with_bernoulli_and_distance_composes_independent_rates() -> None:
    p_b = 0.2
    dist_model = DistanceLossModel(2.0, 0.5, 300.0, np.random.default_rng(2))
    chain = LossChain([BernoulliLossModel(p_b, np.random.default_rng(1)), dist_model])
    d = 240.0
    p_d = 0.5 * (d / 300.0) ** 2
    keep = chain.keep(0, np.arange(N_DRAWS, dtype=np.int64), np.full(N_DRAWS, d))
    expected_keep = (1 - p_b) * (1 - p_d)
    assert keep.mean() == pytest.approx(expected_keep, abs=_binomial_tolerance(expected_keep, N_DRAWS))


# ------------------------------------------------------------------------------------------- builder
def _rngs(k: int) -> dict[str, np.random.Generator]:
    return {f"radio.loss.{i}": np.random.default_rng(100 + i) for i in range(k)}


def test_build_loss_chain_skips_no_loss_and_keeps_order() -> None:
    configs = (NoLoss(), BernoulliLoss(p=0.1), NoLoss(), DistanceLoss(exponent=3.0, loss_at_range=0.4),
               GilbertElliottLoss())
    chain = build_loss_chain(configs, n_robots=6, range_m=250.0, rng_for=_rngs(len(configs)))
    assert [type(m) for m in chain.models] == [BernoulliLossModel, DistanceLossModel,
                                               GilbertElliottLossModel]
    bern, dist, _ = chain.models
    assert bern.p == 0.1
    assert (dist.exponent, dist.loss_at_range, dist.range_m) == (3.0, 0.4, 250.0)


def test_build_loss_chain_of_only_no_loss_is_empty_and_falsy() -> None:
    chain = build_loss_chain((NoLoss(), NoLoss()), n_robots=3, range_m=100.0, rng_for=_rngs(2))
    assert not chain
    assert chain.models == ()


def test_build_loss_chain_gives_each_model_the_stream_of_its_config_index() -> None:
    configs = (NoLoss(), BernoulliLoss(p=0.5))
    chain = build_loss_chain(configs, n_robots=3, range_m=100.0, rng_for=_rngs(2))
    receivers = np.arange(200, dtype=np.int64)
    got = chain.keep(0, receivers, np.ones(200))
    reference = BernoulliLossModel(0.5, np.random.default_rng(101)).keep(0, receivers, np.ones(200))
    np.testing.assert_array_equal(got, reference)


def test_uniform_stream_hands_out_exactly_the_generators_sequence_in_order() -> None:
    from netswarm.radio.loss import UniformStream

    sizes = [3, 0, 1, 4096, 7, 5000, 2]
    stream = UniformStream(np.random.default_rng(77), block=1000)
    got = np.concatenate([stream.take(k) for k in sizes])
    np.testing.assert_array_equal(got, np.random.default_rng(77).random(sum(sizes)))


def test_build_loss_chain_refuses_a_model_it_cannot_build_instead_of_dropping_it() -> None:
    class Unknown:  # e.g. a loss config from a plug-in the chain does not know
        kind = "shadowing"

    with pytest.raises(ValueError, match=r"radio\.loss\.1\.kind: unknown loss model .shadowing."):
        build_loss_chain((BernoulliLoss(p=0.1), Unknown()), n_robots=3, range_m=100.0,  # type: ignore[arg-type]
                         rng_for=_rngs(2))
