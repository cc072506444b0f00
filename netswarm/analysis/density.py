"""The density table (issue #17): HELLO loss to collisions and half-duplex, table staleness and the paper's
metrics against swarm size and HELLO rate, on the paper's disc and over the protocol model.

Reads ``density.sqlite`` (``scenarios/sweeps/density.toml``) from a directory and prints the Markdown
table ``docs/channel.md`` ("Density") quotes; each cell is a mean with its t-based 95 % CI over the seeds
(:func:`netswarm.analysis.stats.mean_ci`)::

    python analysis/density.py out/figs
"""

from __future__ import annotations

from typing import Any

from netswarm.analysis.stats import mean_ci, rows_by
from netswarm.analysis.stats import p as _p  # a row's scenario parameter

Row = dict[str, Any]

__all__ = ["TABLES", "density"]


def density(rows: list[Row]) -> str:
    """One line per (N, HELLO rate, physical layer)."""
    lines = rows_by(rows, lambda r: int(r["n_robots"]),
                    lambda r: 1.0 / float(_p(r, "radio.hello_period_s", 1.0)),
                    lambda r: (_p(r, "radio.phy") or {"kind": "range"})["kind"])
    out = ["| N | HELLO rate (Hz) | radio.phy | runs | lost to collisions | lost to half-duplex "
           "| delivery ratio | entry age (s) | T (s) | connected (of steps) | chatter (m/s) | all arrived |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (n, rate, phy), rs in sorted(lines.items()):
        out.append(f"| {n} | {rate:g} | {phy} | {len(rs)} | "
                   f"{mean_ci(r['lost_collision_fraction'] for r in rs).fmt(4)} | "
                   f"{mean_ci(r['lost_half_duplex_fraction'] for r in rs).fmt(4)} | "
                   f"{mean_ci(r['packet_delivery_ratio'] for r in rs).fmt(4)} | "
                   f"{mean_ci(r['table_age_mean_s'] for r in rs).fmt(2)} | "
                   f"{mean_ci(r['travel_time_s'] for r in rs).fmt(1)} | "
                   f"{mean_ci(r['connected_fraction'] for r in rs).fmt(4)} | "
                   f"{mean_ci(r['velocity_change_mean_mps'] for r in rs).fmt(3)} | "
                   f"{sum(1 for r in rs if r['arrived_fraction'] == 1.0)} |")
    return "\n".join(out)


TABLES = (("density", density),)
