"""netswarm.analysis.density: the density table, one line per swarm size, HELLO rate and physical layer."""

from __future__ import annotations

from typing import Any

from netswarm.analysis import density


def _row(n: int, period_s: float, phy: str | None, collided: float, arrived: float = 1.0) -> dict[str, Any]:
    params: dict[str, Any] = {"swarm.n_robots": n, "radio.hello_period_s": period_s}
    if phy is not None:
        params["radio.phy"] = {"kind": phy}
    return {"params": params, "n_robots": n, "lost_collision_fraction": collided,
            "lost_half_duplex_fraction": collided / 4, "packet_delivery_ratio": 1.0 - collided,
            "table_age_mean_s": period_s / 2, "travel_time_s": 800.0, "connected_fraction": 1.0,
            "velocity_change_mean_mps": 0.5, "arrived_fraction": arrived}


def test_each_size_rate_and_physical_layer_is_a_line_of_means_over_its_seeds():
    rows = [_row(20, 0.1, "protocol", 0.05), _row(20, 0.1, "protocol", 0.07, arrived=0.9),
            _row(20, 0.1, None, 0.0), _row(100, 1.0, "protocol", 0.01)]
    lines = density.density(rows).splitlines()[2:]
    assert len(lines) == 3
    cells = {tuple(c.strip() for c in line.split("|")[1:4]): [c.strip() for c in line.split("|")[4:-1]]
             for line in lines}
    fast = cells[("20", "10", "protocol")]
    assert fast[0] == "2" and fast[1].startswith("0.0600") and fast[-1] == "1"  # 2 runs, mean 0.06, 1 arrived
    assert cells[("20", "10", "range")][1].startswith("0.0000")  # no radio.phy: the paper's disc
    assert ("100", "1", "protocol") in cells
