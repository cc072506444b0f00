"""The collision channel against pure ALOHA (netswarm.analysis.channel_checks)."""

from __future__ import annotations

import pytest

from netswarm.analysis.channel_checks import aloha_throughput, csma_throughput, nonpersistent_csma, pure_aloha


@pytest.mark.parametrize("offered_load", [0.1, 0.5, 1.0])
def test_pure_aloha_throughput_is_g_exp_minus_2g(offered_load: float) -> None:
    """Poisson senders all in range of a sink: the share of airtime the sink receives intact is
    Abramson's S = G exp(-2G), within 2 % or three binomial standard errors of the run's length."""
    r = pure_aloha(offered_load, duration_s=400.0)
    tolerance = max(0.02 * r.expected, 3.0 * r.standard_error)
    assert abs(r.throughput - aloha_throughput(offered_load)) <= tolerance


def test_pure_aloha_throughput_peaks_at_half_a_packet_per_airtime() -> None:
    assert aloha_throughput(0.5) == pytest.approx(1.0 / (2.0 * 2.718281828459045))
    assert aloha_throughput(0.5) > max(aloha_throughput(0.4), aloha_throughput(0.6))


@pytest.mark.parametrize("new_load", [0.3, 0.7])
def test_nonpersistent_csma_throughput_is_kleinrock_tobagis(new_load: float) -> None:
    """With carrier sense (sensing delay a = 0.01 airtimes) the throughput at the attempt load the senders
    made is Kleinrock and Tobagi's S = G exp(-aG) / (G (1 + 2a) + exp(-aG)), within 2 % or 3 SE."""
    r = nonpersistent_csma(new_load, duration_s=300.0)
    assert r.offered_load > new_load  # busy attempts count too
    tolerance = max(0.02 * r.expected, 3.0 * r.standard_error)
    assert abs(r.throughput - csma_throughput(r.offered_load, 0.01)) <= tolerance
