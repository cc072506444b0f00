"""Latency models of netswarm.radio.delay."""

from __future__ import annotations

import numpy as np
import pytest

from netswarm.config import ConstantLatency, ExponentialLatency, UniformLatency
from netswarm.radio.delay import ConstantDelay, ExponentialDelay, UniformDelay, build_delay_model

N = 20_000


@pytest.mark.parametrize("delay_s", [0.0, 0.05, 1.5])
def test_constant_delay_returns_one_scalar_float_for_any_count(delay_s: float) -> None:
    model = ConstantDelay(delay_s)
    assert model.constant is True
    for n in (1, 7, 1000):
        d = model.delays(n)
        assert isinstance(d, float)
        assert d == delay_s


def test_uniform_delay_lies_within_bounds_with_mean_at_midpoint() -> None:
    low, high = 0.02, 0.2
    model = UniformDelay(low, high, np.random.default_rng(3))
    assert model.constant is False
    d = model.delays(N)
    assert isinstance(d, np.ndarray)
    assert d.shape == (N,)
    assert d.min() >= low
    assert d.max() <= high
    sd = (high - low) / np.sqrt(12.0)
    assert d.mean() == pytest.approx((low + high) / 2, abs=5 * sd / np.sqrt(N))
    # Fills the interval, not a corner of it.
    assert d.min() < low + 0.01 * (high - low)
    assert d.max() > high - 0.01 * (high - low)


def test_uniform_delay_with_equal_bounds_is_that_value() -> None:
    d = UniformDelay(0.1, 0.1, np.random.default_rng(0)).delays(50)
    np.testing.assert_array_equal(d, np.full(50, 0.1))


def test_exponential_delay_is_at_least_base_with_mean_base_plus_mean() -> None:
    base, mean = 0.01, 0.04
    model = ExponentialDelay(base, mean, np.random.default_rng(11))
    assert model.constant is False
    d = model.delays(N)
    assert d.shape == (N,)
    assert d.min() >= base
    # Exponential: sd equals the mean.
    assert d.mean() == pytest.approx(base + mean, abs=5 * mean / np.sqrt(N))
    assert np.median(d - base) == pytest.approx(mean * np.log(2), rel=0.05)


def test_random_delay_models_are_reproducible_from_the_seed() -> None:
    a = UniformDelay(0.0, 1.0, np.random.default_rng(5)).delays(100)
    b = UniformDelay(0.0, 1.0, np.random.default_rng(5)).delays(100)
    np.testing.assert_array_equal(a, b)
    c = ExponentialDelay(0.0, 1.0, np.random.default_rng(5)).delays(100)
    e = ExponentialDelay(0.0, 1.0, np.random.default_rng(5)).delays(100)
    np.testing.assert_array_equal(c, e)


def test_build_delay_model_maps_each_latency_config_to_its_model() -> None:
    rng = np.random.default_rng(0)
    const = build_delay_model(ConstantLatency(delay_s=0.3), rng)
    assert isinstance(const, ConstantDelay)
    assert const.delays(4) == 0.3
    uni = build_delay_model(UniformLatency(low_s=0.1, high_s=0.2), rng)
    assert isinstance(uni, UniformDelay)
    assert (uni.low_s, uni.high_s) == (0.1, 0.2)
    exp = build_delay_model(ExponentialLatency(base_s=0.05, mean_s=0.5), rng)
    assert isinstance(exp, ExponentialDelay)
    assert (exp.base_s, exp.mean_s) == (0.05, 0.5)


def test_build_delay_model_rejects_an_unknown_config() -> None:
    with pytest.raises(ValueError, match=r"radio\.latency\.kind"):
        build_delay_model(object(), np.random.default_rng(0))  # type: ignore[arg-type]
