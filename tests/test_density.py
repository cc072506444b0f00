"""netswarm.analysis.density: the density tables, one line per algorithm, swarm size, channel and HELLO
rate, and where each algorithm breaks."""

from __future__ import annotations

from typing import Any

from netswarm.analysis import density


def _row(n: int, period_s: float, phy: dict[str, Any] | None, collided: float, arrived: float = 1.0,
         *, leader: str | None = None, member_loss: int = 0, connected: float = 1.0,
         below_sinr: float | None = None) -> dict[str, Any]:
    params: dict[str, Any] = {"swarm.n_robots": n, "radio.hello_period_s": period_s}
    if phy is not None:
        params["radio.phy"] = phy
    if leader is not None:
        params["leader.lost_follower"] = leader
    return {"params": params, "n_robots": n, "strategy": "hierarchical" if leader else None,
            "lost_collision_fraction": collided, "lost_below_sinr_fraction": below_sinr,
            "lost_half_duplex_fraction": collided / 4, "packet_delivery_ratio": 1.0 - collided,
            "table_age_mean_s": period_s / 2, "table_missing_fraction": 0.01, "travel_time_s": 800.0,
            "connected_fraction": connected, "velocity_change_mean_mps": 0.5, "arrived_fraction": arrived,
            "member_loss": member_loss}


def _cells(table: str, width: int) -> dict[tuple[str, ...], list[str]]:
    lines = table.splitlines()[2:]
    return {tuple(c.strip() for c in line.split("|")[1:1 + width]):
            [c.strip() for c in line.split("|")[1 + width:-1]] for line in lines}


PROTOCOL = {"kind": "protocol"}


def test_each_size_channel_and_rate_is_a_line_of_means_over_its_seeds() -> None:
    rows = [_row(20, 0.1, PROTOCOL, 0.05), _row(20, 0.1, PROTOCOL, 0.07, arrived=0.9),
            _row(20, 0.1, None, 0.0), _row(100, 1.0, PROTOCOL, 0.01)]
    cells = _cells(density.density_leaderless(rows), 3)
    assert len(cells) == 3
    fast = cells[("20", "protocol 1 Mb/s", "10")]
    assert fast[0] == "2" and fast[1].startswith("0.0600") and fast[-1] == "1"  # 2 runs, mean 0.06, 1 arrived
    assert cells[("20", "disc", "10")][1].startswith("0.0000")  # no radio.phy: the paper's disc
    assert ("100", "protocol 1 Mb/s", "1") in cells


def test_sinr_losses_count_as_lost_on_the_air_and_the_channel_names_its_rate_and_shadowing() -> None:
    sinr = {"kind": "sinr", "bit_rate_bps": 250000.0, "shadowing_sigma_db": 4.0}
    cells = _cells(density.density_leaderless([_row(20, 1.0, sinr, 0.0, below_sinr=0.3)]), 3)
    assert cells[("20", "SINR 250 kb/s, 4 dB shadowing", "1")][1] == "0.3000"


def test_the_leader_table_keeps_the_papers_rules_and_the_robust_variant_apart() -> None:
    rows = [_row(20, 1.0, None, 0.0, leader="stop"), _row(20, 1.0, None, 0.0, leader="heading"),
            _row(20, 1.0, None, 0.0)]  # the leaderless row is not in this table
    cells = _cells(density.density_leader(rows), 4)
    assert set(cells) == {("leader", "20", "disc", "1"), ("leader, robust", "20", "disc", "1")}


def test_breaks_lists_the_rates_at_which_a_run_lost_a_member_split_or_did_not_arrive() -> None:
    rows = [_row(20, 1.0, PROTOCOL, 0.01), _row(20, 0.5, PROTOCOL, 0.02, member_loss=2, arrived=0.9),
            _row(20, 0.1, PROTOCOL, 0.06, connected=0.95), _row(20, 1.0, None, 0.0)]
    cells = _cells(density.breaks(rows), 3)
    assert cells[("leaderless", "20", "protocol 1 Mb/s")] == ["2", "10", "2"]
    assert cells[("leaderless", "20", "disc")] == ["none", "none", "none"]


def test_the_figure_draws_a_line_per_size_and_channel_and_tabulates_every_point(tmp_path) -> None:
    from netswarm.analysis.plotting import Summary

    rows = [_row(20, 1.0, PROTOCOL, 0.01), _row(20, 0.1, PROTOCOL, 0.06), _row(20, 1.0, None, 0.0),
            _row(20, 1.0, None, 0.0, leader="stop")]  # a leader run: not in the leaderless figure
    summary = Summary()
    path = density.density_figure(rows, tmp_path, summary)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = [ln for ln in summary.text().splitlines() if ln.startswith("| 20 |")]
    assert sorted(ln.split("|")[2].strip() + "@" + ln.split("|")[3].strip() for ln in lines) == \
        ["disc@1.0", "protocol 1 Mb/s@1.0", "protocol 1 Mb/s@10.0"]  # rates in Hz


def test_the_fade_margin_table_lines_up_the_margin_sweeps_runs_by_rules_and_transmit_power() -> None:
    sinr = {"kind": "sinr", "bit_rate_bps": 250000.0, "shadowing_sigma_db": 4.0}
    rows = [{**_row(20, 1.0, {**sinr, "tx_power_dbm": 28.0}, 0.0, leader="stop"), "sweep": "density_margin"},
            {**_row(20, 1.0, sinr, 0.0, leader="heading"), "sweep": "density_margin"},
            {**_row(20, 1.0, sinr, 0.0, leader="heading"), "sweep": "density_leader"}]
    cells = _cells(density.fade_margin(rows), 4)
    assert set(cells) == {("leader", "28", "SINR 250 kb/s, 4 dB shadowing", "1"),
                          ("leader, robust", "20", "SINR 250 kb/s, 4 dB shadowing", "1")}
    # ... and the margin sweep's runs stay out of the density tables.
    assert len(_cells(density.density_leader(rows), 4)) == 1
