"""The density tables (issue #17): HELLO loss on the air, table staleness and the paper's metrics against
swarm size and HELLO rate, for each channel and each algorithm (leaderless, the leader case with the
paper's rules, the leader case's robust variant).

Reads ``density.sqlite`` (``scenarios/sweeps/density.toml``, ``density_large.toml``,
``density_leader.toml``) from a directory and prints the Markdown tables ``docs/channel.md`` ("Density")
quotes; each cell is a mean with its t-based 95 % CI over the seeds
(:func:`netswarm.analysis.stats.mean_ci`)::

    python analysis/density.py out/figs
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from netswarm.analysis.plotting import Summary, pyplot, save, series
from netswarm.analysis.stats import case_of, group, mean_ci, rows_by
from netswarm.analysis.stats import p as _p  # a row's scenario parameter

Row = dict[str, Any]

__all__ = ["TABLES", "breaks", "channel_label", "density_figure", "density_leader", "density_leaderless",
           "fade_margin"]

# The order the tables list the channels in: the paper's disc, then more and more loss on the air.
_CHANNEL_ORDER = {"disc": 0, "protocol 1 Mb/s": 1, "protocol 250 kb/s": 2}


def channel_label(phy: Mapping[str, Any] | None) -> str:
    """A short name for a run's ``radio.phy``: "disc", "protocol 1 Mb/s", "SINR 250 kb/s, 4 dB shadowing"."""
    phy = phy or {"kind": "range"}
    if phy["kind"] == "range":
        return "disc"
    rate = float(phy.get("bit_rate_bps", 1e6))
    label = f"{'protocol' if phy['kind'] == 'protocol' else 'SINR'} " + \
        (f"{rate / 1e6:g} Mb/s" if rate >= 1e6 else f"{rate / 1e3:g} kb/s")
    sigma = float(phy.get("shadowing_sigma_db", 0.0))
    return label + (f", {sigma:g} dB shadowing" if sigma > 0 else "")


def _channel(r: Row) -> str:
    return channel_label(_p(r, "radio.phy"))


def _rate_hz(r: Row) -> float:
    return 1.0 / float(_p(r, "radio.hello_period_s", 1.0))


def _on_air(r: Row) -> float | None:
    """The share of in-range receptions lost on the air: collisions or below SINR (either model's)."""
    parts = [r.get("lost_collision_fraction"), r.get("lost_below_sinr_fraction")]
    known = [float(v) for v in parts if v is not None]
    return sum(known) if known else None


_MARGIN_SWEEP = "density_margin"  # its own table (fade_margin); the density tables and figures leave it out


def _density_runs(rows: list[Row], case: str | None = None) -> list[Row]:
    """The density study's runs (not the fade-margin sweep's), of one algorithm if ``case`` is given."""
    return [r for r in rows if r.get("sweep") != _MARGIN_SWEEP and (case is None or case_of(r) == case)]


def _sort_key(cell: tuple[Any, ...]) -> tuple[Any, ...]:
    *head, channel, rate = cell
    return (*head, _CHANNEL_ORDER.get(channel, 9), channel, rate)


def _table(rows: list[Row], keys: tuple[Callable[[Row], Any], ...], head: list[str]) -> str:
    out = ["| " + " | ".join([*head, "runs", "lost on the air", "lost to half-duplex", "delivery ratio",
                              "entry age (s)", "in-range missing", "T (s)", "connected (of steps)",
                              "chatter (m/s)", "no member loss", "all arrived"]) + " |",
           "|" + "---|" * (len(head) + 11)]
    for cell, rs in sorted(rows_by(rows, *keys).items(), key=lambda kv: _sort_key(kv[0])):
        out.append("| " + " | ".join(str(c) if not isinstance(c, float) else f"{c:g}" for c in cell) + " | "
                   f"{len(rs)} | "
                   f"{mean_ci(_on_air(r) for r in rs).fmt(4)} | "
                   f"{mean_ci(r['lost_half_duplex_fraction'] for r in rs).fmt(4)} | "
                   f"{mean_ci(r['packet_delivery_ratio'] for r in rs).fmt(4)} | "
                   f"{mean_ci(r['table_age_mean_s'] for r in rs).fmt(2)} | "
                   f"{mean_ci(r['table_missing_fraction'] for r in rs).fmt(4)} | "
                   f"{mean_ci(r['travel_time_s'] for r in rs).fmt(0)} | "
                   f"{mean_ci(r['connected_fraction'] for r in rs).fmt(4)} | "
                   f"{mean_ci(r['velocity_change_mean_mps'] for r in rs).fmt(2)} | "
                   f"{sum(1 for r in rs if r['member_loss'] == 0)} | "
                   f"{sum(1 for r in rs if r['arrived_fraction'] == 1.0)} |")
    return "\n".join(out)


def density_leaderless(rows: list[Row]) -> str:
    """Fig. 4's leaderless swarm: one line per (N, channel, HELLO rate)."""
    mine = _density_runs(rows, "leaderless")
    return _table(mine, (lambda r: int(r["n_robots"]), _channel, _rate_hz),
                  ["N", "channel", "HELLO rate (Hz)"])


def density_leader(rows: list[Row]) -> str:
    """The leader case, the paper's rules and the robust variant: one line per (rules, N, channel, rate)."""
    mine = [r for r in _density_runs(rows) if case_of(r).startswith("leader") and case_of(r) != "leaderless"]
    return _table(mine, (case_of, lambda r: int(r["n_robots"]), _channel, _rate_hz),
                  ["rules", "N", "channel", "HELLO rate (Hz)"])


def fade_margin(rows: list[Row]) -> str:
    """density_margin.toml: the leader case over SINR with shadowing, one line per (rules, transmit
    power); the power buys a fade margin at Rd (5.9 dB at 24 dBm, 9.9 dB at 28 dBm)."""
    mine = [r for r in rows if r.get("sweep") == _MARGIN_SWEEP]
    return _table(mine, (case_of, lambda r: float((_p(r, "radio.phy") or {}).get("tx_power_dbm", 20.0)),
                         _channel, _rate_hz), ["rules", "transmit power (dBm)", "channel", "HELLO rate (Hz)"])


def breaks(rows: list[Row]) -> str:
    """Where each algorithm breaks: per (rules, N, channel), the HELLO rates at which some run lost a
    member, split (connected in under 99 % of its steps) or did not arrive."""
    out = ["| rules | N | channel | rates with member loss (Hz) | rates with a run connected < 99 % (Hz) "
           "| rates with a run not all arrived (Hz) |", "|---|---|---|---|---|---|"]
    cells = rows_by(_density_runs(rows), case_of,
                    lambda r: int(r["n_robots"]), _channel)
    for (case, n, channel), rs in sorted(cells.items(), key=lambda kv: (kv[0][0], kv[0][1],
                                                                          _CHANNEL_ORDER.get(kv[0][2], 9),
                                                                          kv[0][2])):
        def where(bad: Callable[[Row], bool], rs: list[Row] = rs) -> str:
            rates = sorted({_rate_hz(r) for r in rs if bad(r)})
            return ", ".join(f"{x:g}" for x in rates) or "none"

        out.append(f"| {case} | {n} | {channel} | {where(lambda r: r['member_loss'] != 0)} | "
                   f"{where(lambda r: (r['connected_fraction'] or 0.0) < 0.99)} | "
                   f"{where(lambda r: r['arrived_fraction'] != 1.0)} |")
    return "\n".join(out)


TABLES = (("density", density_leaderless), ("density", density_leader), ("density", breaks),
          ("density", fade_margin))


# The figure's panels: what the channel does (loss, staleness), then what the swarm does.
_PANELS: tuple[tuple[str, Callable[[Row], Any]], ...] = (
    ("HELLO receptions lost on the air (of in range)", _on_air),
    ("mean table entry age (s)", lambda r: r["table_age_mean_s"]),
    ("in-range neighbours missing from tables", lambda r: r["table_missing_fraction"]),
    ("travel time T (s; arrived robots)", lambda r: r["travel_time_s"]),
    ("chatter: mean |dv| per control round (m/s)", lambda r: r["velocity_change_mean_mps"]),
    ("connected fraction of control steps", lambda r: r["connected_fraction"]),
)
_CHANNEL_COLOURS = {"disc": "black", "protocol 1 Mb/s": "tab:blue", "protocol 250 kb/s": "tab:orange"}
_N_STYLES = {20: "-", 100: "--", 1000: ":"}


def density_figure(rows: list[Row], out: Path, summary: Summary, *, case: str = "leaderless",
                   name: str = "density.png") -> Path:
    """Each panel against the HELLO rate (log scale): a line per (N, channel) for one algorithm
    (``case``, as :func:`netswarm.analysis.stats.case_of` names it), 95 % t-based CIs over the seeds."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(15, 8))
    mine = _density_runs(rows, case)
    cells = rows_by(mine, lambda r: int(r["n_robots"]), _channel)
    table: list[list[Any]] = []
    for (n, channel), rs in sorted(cells.items(), key=lambda kv: (kv[0][0], _CHANNEL_ORDER.get(kv[0][1], 9))):
        xs = sorted({_rate_hz(r) for r in rs})
        ests = [group(rs, _rate_hz, fn) for _, fn in _PANELS]
        for ax, (title, _), est in zip(axes.flat, _PANELS, ests, strict=True):
            series(ax, est, xs, f"N = {n}, {channel}", ls=_N_STYLES.get(n, "-."),
                   color=_CHANNEL_COLOURS.get(channel, "tab:green"))
            ax.set_title(title, fontsize=10)
            ax.set_xlabel("HELLO rate (Hz)")
            ax.set_xscale("log")
        for x in xs:
            table.append([n, channel, x, sum(1 for r in rs if _rate_hz(r) == x), *(e[x] for e in ests)])
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"Density and HELLO rate over four channels: {case} (95 % CI over seeds)")
    summary.table(f"Density and HELLO rate: {case}", ["N", "channel", "HELLO rate (Hz)", "runs",
                                                      *(t for t, _ in _PANELS)], table)
    return save(fig, out, name)
