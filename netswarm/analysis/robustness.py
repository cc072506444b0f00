"""The protocol-robustness tables (issue #13): travel start, staleness, and the leader case under loss.

Reads ``start.sqlite`` (``scenarios/sweeps/start.toml``), ``staleness.sqlite`` (``staleness.toml``) and
``robust_leader.sqlite`` (``robust_leader.toml``), each optional, from a directory and prints the Markdown
tables ``docs/paper-notes.md`` ("Travel start") and ``docs/message-loss.md`` quote; each cell is a mean
with its t-based 95 % CI over the seeds (:func:`netswarm.analysis.stats.mean_ci`)::

    python analysis/robustness.py out/figs > /tmp/robustness.md
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from netswarm.analysis.stats import mean_ci, rejoin_suffix, rows_by
from netswarm.analysis.stats import p as _p  # a row's scenario parameter
from netswarm.config import GilbertElliottLoss

Row = dict[str, Any]

__all__ = ["TABLES", "leader", "staleness", "start"]


def _loss(r: Row) -> str:
    """The channel a row ran over, as the tables name it."""
    if _p(r, "radio.channel", "hello") == "ideal":
        return "ideal"
    loss = _p(r, "radio.loss") or []
    if not loss:
        return "1 Hz"
    parts = []
    for m in loss:
        if m["kind"] == "bernoulli":
            parts.append(f"Bernoulli {m['p']:.0%}")
        elif m["kind"] == "gilbert_elliott":
            parts.append(f"bursty {GilbertElliottLoss.model_validate(m).stationary_loss:.0%}")
        else:
            parts.append(json.dumps(m))
    return "1 Hz, " + " + ".join(parts)


def _count(rows: list[Row], pred: Callable[[Row], bool]) -> int:
    return sum(1 for r in rows if pred(r))


def start(rows: list[Row]) -> str:
    """Distributed start against the oracle: when travel starts, how often from a non-biconnected swarm,
    how often only at the deadline, and the spread of the robots' start times."""
    out = ["| channel | N | start | runs | init time (s) | at the 120 s deadline | not biconnected at start "
           "| start skew, max (s) |", "|---|---|---|---|---|---|---|---|"]
    order = {"ideal": 0, "1 Hz": 1}
    cells = rows_by(rows, _loss, lambda r: int(_p(r, "swarm.n_robots")), lambda r: _p(r, "run.start"))
    for (ch, n, rule), rs in sorted(cells.items(), key=lambda kv: (order.get(kv[0][0], 2), kv[0][0],
                                                                    kv[0][1], kv[0][2] != "oracle")):
        deadline = _count(rs, lambda r: r["init_time_s"] is not None and r["init_time_s"] >= 120.0 - 1e-9)
        not_bic = _count(rs, lambda r: not r["init_biconnected"])
        skews = [r["start_skew_s"] for r in rs if r.get("start_skew_s") is not None]
        skew = f"{max(skews):.1f}" if skews else "—"
        out.append(f"| {ch} | {n} | {rule} | {len(rs)} | {mean_ci(r['init_time_s'] for r in rs).fmt(1)} | "
                   f"{deadline} | {not_bic} | {skew} |")
    return "\n".join(out)


def _stale_point(r: Row) -> tuple[int, float, str]:
    """(order, value, label) of a staleness row's point: period, loss or latency."""
    if _p(r, "radio.channel", "hello") == "ideal":
        return (0, 0.0, "ideal information")
    if _p(r, "radio.loss"):
        p = float(_p(r, "radio.loss")[0]["p"])
        return (2, p, f"1 Hz, Bernoulli {p:.0%}")
    lat = _p(r, "radio.latency")
    if lat:
        d = float(lat["delay_s"])
        return (3, d, f"1 Hz, latency {d:g} s")
    period = float(_p(r, "radio.hello_period_s", 1.0))
    return (1, period, f"HELLO every {period:g} s")


def staleness(rows: list[Row]) -> str:
    """Last-heard against dead-reckoned neighbours: T, E_ff on progress, chatter, per point."""
    out = ["| condition | neighbours | runs | T (s) | E_ff (progress) | chatter, mean abs(dv) per round "
           "(m/s) | all arrived | member loss |", "|---|---|---|---|---|---|---|---|"]
    cells = rows_by(rows, _stale_point, lambda r: _p(r, "motion.neighbour_estimate"))
    for (point, est), rs in sorted(cells.items(), key=lambda kv: (kv[0][0][:2], kv[0][1])):
        out.append(f"| {point[2]} | {est} | {len(rs)} | {mean_ci(r['travel_time_s'] for r in rs).fmt(1)} | "
                   f"{mean_ci(r['travel_efficiency_progress'] for r in rs).fmt(4)} | "
                   f"{mean_ci(r['velocity_change_mean_mps'] for r in rs).fmt(3)} | "
                   f"{_count(rs, lambda r: r['arrived_fraction'] == 1.0)} | "
                   f"{_count(rs, lambda r: (r['member_loss'] or 0) > 0)} |")
    return "\n".join(out)


def _variant(r: Row) -> str:
    if _p(r, "variant", ""):
        return str(_p(r, "variant"))
    if _p(r, "motion.neighbour_estimate") != "dead_reckoning":
        return "paper"
    return f"robust, {_p(r, 'leader.leader_wait', 'none')}-paced{rejoin_suffix(r)}"


def _holds(r: Row) -> bool:
    """The issue's target for one run: nobody lost at the end, and connected in at least 99 % of steps."""
    return (r["member_loss"] or 0) == 0 and (r["connected_fraction"] or 0.0) >= 0.99


def leader(rows: list[Row]) -> str:
    """The leader case under loss, the paper's rules beside the robust variant on the same seeds."""
    out = ["| path | channel | rules | runs | no member loss | connected (mean of steps) | runs connected "
           ">= 99 % | holds (both) | ever split | all arrived | T (s) |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    cells = rows_by(rows, lambda r: _p(r, "path.kind"), _loss, _variant)
    for (path, ch, var), rs in sorted(cells.items()):
        out.append(
            f"| {path} | {ch} | {var} | {len(rs)} | {_count(rs, lambda r: (r['member_loss'] or 0) == 0)} | "
            f"{mean_ci(r['connected_fraction'] for r in rs).fmt(4)} | "
            f"{_count(rs, lambda r: (r['connected_fraction'] or 0.0) >= 0.99)} | "
            f"{_count(rs, _holds)} | "
            f"{_count(rs, lambda r: bool(r['ever_split']))} | "
            f"{_count(rs, lambda r: r['arrived_fraction'] == 1.0)} | "
            f"{mean_ci(r['travel_time_s'] for r in rs).fmt(1)} |")
    return "\n".join(out)


TABLES = (("start", start), ("staleness", staleness), ("robust_leader", leader))
