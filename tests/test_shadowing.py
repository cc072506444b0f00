"""Log-normal shadowing (netswarm.radio.shadowing): per link, reciprocal, Gaussian in dB, correlated over
its coherence time, and in the SINR test and a run."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import stats

from netswarm.config import ScenarioError, parse_scenario
from netswarm.radio.phy import LinkBudget, Transmissions, below_sinr, overlapping
from netswarm.radio.shadowing import Shadowing, standard_normal_at
from netswarm.sim import run


@given(st.integers(0, 2 ** 64 - 1), st.integers(0, 10 ** 6), st.integers(0, 10 ** 6),
       st.floats(0.0, 1e6), st.one_of(st.none(), st.floats(0.01, 1e4)))
def test_a_links_shadow_is_reciprocal_and_a_pure_function_of_its_key_link_and_time(
        key: int, i: int, j: int, t: float, coherence: float | None) -> None:
    s = Shadowing(8.0, coherence, key)
    a, b = np.array([i]), np.array([j])
    x = s.loss_db(a, b, np.array([t]))
    assert np.isfinite(x).all()
    assert x.tolist() == s.loss_db(b, a, np.array([t])).tolist()
    assert x.tolist() == Shadowing(8.0, coherence, key).loss_db(a, b, np.array([t])).tolist()


def test_the_draws_are_standard_normal_and_independent_across_links() -> None:
    n = 200_000
    z = standard_normal_at(2024, np.arange(n) % 400, np.arange(n) // 400, 0)
    # Kolmogorov-Smirnov against N(0, 1): a biased or coarse hash fails it at this sample size.
    assert stats.kstest(z, "norm").pvalue > 1e-3
    # Neighbouring links (i and i + 1 at the same j) are uncorrelated.
    grid = z.reshape(-1, 400)
    assert abs(np.corrcoef(grid[:, :-1].ravel(), grid[:, 1:].ravel())[0, 1]) < 0.01


def test_a_shadow_keeps_its_variance_at_every_instant_and_forgets_itself_after_two_coherence_times() -> None:
    s = Shadowing(6.0, 2.0, 7)
    links = np.arange(50_000)
    for t in (0.0, 0.5, 1.0, 1.3):  # on and between the draws: the rescaling keeps sigma
        assert s.loss_db(links, links + 1, np.full(links.size, t)).std() == pytest.approx(6.0, rel=0.02)

    def corr(dt: float) -> float:
        t0 = np.full(links.size, 0.7)
        return float(np.corrcoef(s.loss_db(links, links + 1, t0),
                                 s.loss_db(links, links + 1, t0 + dt))[0, 1])

    assert corr(0.1) > 0.95
    assert 0.2 < corr(2.0) < 0.8
    assert abs(corr(4.5)) < 0.02  # no draw in common


def test_without_a_coherence_time_a_link_keeps_one_shadow_for_the_whole_run() -> None:
    s = Shadowing(4.0, None, 11)
    x = s.loss_db(np.full(5, 3), np.full(5, 9), np.array([0.0, 1.0, 10.0, 1e3, 1e5]))
    assert np.unique(x).size == 1 and x[0] != 0.0


def _budget(shadowing: Shadowing | None) -> LinkBudget:
    return LinkBudget(20.0, -111.0, 10.0, 3.0, 46.6777, shadowing)


def test_received_power_loses_the_links_shadow_on_top_of_the_path_loss() -> None:
    s = Shadowing(5.0, 1.0, 3)
    d, a, b, t = np.array([100.0, 250.0]), np.array([0, 4]), np.array([1, 2]), np.array([0.3, 7.9])
    plain = _budget(None).received_dbm(d)
    np.testing.assert_allclose(_budget(s).received_dbm(d, a, b, t), plain - s.loss_db(a, b, t))
    with pytest.raises(ValueError, match="shadowing needs"):
        _budget(s).received_dbm(d)


def test_a_lone_link_near_the_edge_fails_as_often_as_its_shadow_exceeds_the_margin() -> None:
    # Robot 1 hears robot 0 from 250 m: 2.38 dB above the threshold (reach 300.2 m). With 6 dB of
    # shadowing that changes every 0.5 s, a HELLO a second fails when X > 2.38 dB: P = 1 - Phi(0.40).
    n = 40_000
    t = np.arange(n, dtype=float)
    tx = Transmissions(t, np.zeros(n, dtype=np.int64), np.arange(n + 1, dtype=np.int64),
                       np.ones(n, dtype=np.int64), np.full(n, 250.0))
    h, g = overlapping(t, np.arange(n), 1e-3)
    lost = below_sinr(tx, h, g, np.arange(n), np.ones(n, dtype=np.int64), np.full(n, 250.0), 2,
                      _budget(Shadowing(6.0, 0.5, 5)))
    margin_db = 30.0 * np.log10(SINR_REACH_M / 250.0)
    assert lost.mean() == pytest.approx(1.0 - stats.norm.cdf(margin_db / 6.0), abs=0.01)
    assert not below_sinr(tx, h, g, np.arange(n), np.ones(n, dtype=np.int64), np.full(n, 250.0), 2,
                          _budget(None)).any()


SINR_REACH_M = 10.0 ** ((20.0 - 46.6777 + 111.0 - 10.0) / 30.0)


def _sinr(**phy: object) -> dict:
    return {"swarm": {"n_robots": 20}, "path": {"kind": "line"},
            "radio": {"phy": {"kind": "sinr", **phy}}, "run": {"max_time_s": 150.0}}


def test_a_shadowed_run_loses_more_below_sinr_and_repeats_itself_bit_for_bit() -> None:
    plain = run(parse_scenario(_sinr()), 2)
    shadowed_sc = parse_scenario(_sinr(shadowing_sigma_db=8.0, shadowing_coherence_s=2.0))
    shadowed = run(shadowed_sc, 2)
    assert shadowed.counters.lost_below_sinr > plain.counters.lost_below_sinr
    assert shadowed.metrics.packet_delivery_ratio < plain.metrics.packet_delivery_ratio
    again = run(shadowed_sc, 2)
    assert dataclasses.asdict(again.counters) == dataclasses.asdict(shadowed.counters)
    assert again.final_positions.tobytes() == shadowed.final_positions.tobytes()


def test_a_coherence_time_without_shadowing_is_refused_naming_the_field() -> None:
    with pytest.raises(ScenarioError, match="shadowing_coherence_s: needs shadowing_sigma_db > 0"):
        parse_scenario(_sinr(shadowing_coherence_s=2.0))
    with pytest.raises(ScenarioError, match="shadowing_sigma_db"):
        parse_scenario(_sinr(shadowing_sigma_db=-1.0))
