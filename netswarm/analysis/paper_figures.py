"""The paper's figures (Figs. 8-11 and 13) from the sweep stores, each beside its ideal-information twin.

One function per figure: it takes the finished rows of the figure's store, draws the paper's panels
(one series per path or strategy, ideal information solid and the 1 Hz channel dashed) and adds its
numbers to the summary. ``docs/reproduction.md`` sets each against the paper's claim.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from netswarm.analysis.plotting import (
    MOTION,
    PATH_COLOURS,
    PATHS,
    Summary,
    by_path,
    channel_of,
    channels_of,
    line_style,
    motion_panels,
    n_of,
    pyplot,
    save,
    series,
)
from netswarm.analysis.stats import Estimate, Row, diff_ci, group, isnan_value, mean_ci, p

__all__ = ["fig8", "fig9", "fig10b", "fig11", "fig13"]


# Fig. 8's extra panels: what the swarm did along P, beside the paper's distance-based metrics.
PROGRESS = (("travel_efficiency_progress", "E_ff on progress along P"),
            ("travel_distance_to_t_m", "distance travelled + left to T (m)"))


def fig8(rows: list[Row], out: Path, summary: Summary) -> Path:
    """Fig. 8 per path, one line style per channel (ideal information solid, the 1 Hz channel dashed)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 6, figsize=(24, 3.8))
    ns = sorted({n_of(r) for r in rows})
    channels = channels_of(rows)
    table: list[list[Any]] = []
    for channel in channels:
        for path in PATHS:
            sel = [r for r in rows if p(r, "path.kind") == path and channel_of(r) == channel]
            ests = {m: group(sel, n_of, m) for m, _ in (*MOTION, *PROGRESS, ("topology_stability", ""))}
            for ax, (m, label) in zip(axes, (*MOTION, *PROGRESS), strict=True):
                series(ax, ests[m], ns, f"{path} ({channel})", color=PATH_COLOURS[path],
                        ls=line_style(channel))
                ax.set_xlabel("N")
                ax.set_title(label)
            nan = Estimate(math.nan, math.nan, 0)
            for n in ns:
                at_n = [r for r in sel if n_of(r) == n]
                table.append([channel, path, n, ests["travel_time_s"].get(n, nan).n,
                              *(ests[m].get(n, nan) for m, _ in (*MOTION, *PROGRESS)),
                              ests["topology_stability"].get(n, nan),
                              max((int(r["member_loss"]) for r in at_n), default="—"),
                              sum(1 for r in at_n if r["arrived_fraction"] == 1.0),
                              _worst(at_n, n, "connected_fraction", min),
                              sum(1 for r in at_n if not r["init_biconnected"])])
    axes[2].axhline(0.9, color="0.5", ls=":", lw=1)
    axes[3].axhline(0.99, color="0.5", ls=":", lw=1)
    axes[0].legend(fontsize=7)
    fig.suptitle("Fig. 8: collective motion without a leader (95 % CI over seeds; solid: ideal information, "
                 "dashed: 1 Hz HELLOs; dotted: the paper's bounds 0.90 and 0.99)")
    axes[4].axhline(0.9, color="0.5", ls=":", lw=1)
    summary.table("Fig. 8 (leaderless)", ["channel", "path", "N", "seeds", "T (s)", "L (m)", "E_ff", "L_var",
                                          "E_ff progress", "L + left (m)", "S_ta", "member loss (max)",
                                          "runs all arrived", "connected (min)", "init not biconnected"],
                  table)
    return save(fig, out, "fig8.png")


STRATEGIES = ("hierarchical", "egalitarian")


def fig9(rows: list[Row], out: Path, summary: Summary, *, name: str = "fig9",
         network: str = "no loss") -> Path:
    """Fig. 9 per path, one colour per strategy, one line style per channel (ideal solid, 1 Hz dashed)."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 4, figsize=(16, 10))
    table: list[list[Any]] = []
    channels = channels_of(rows)
    for channel in channels:
        for i, path, sel, ns in by_path(rows, channel):
            per: dict[str, dict[str, dict[Any, Estimate]]] = {}
            of: dict[str, list[Row]] = {}
            for k, strategy in enumerate(("hierarchical", "egalitarian")):
                s_rows = of[strategy] = [r for r in sel if p(r, "leader.strategy") == strategy]
                # Motion metrics over the runs in which every robot arrived: a swarm that never reached T
                # has no travel time, and its E_ff = length / L is meaningless (a jammed run that moved 1 km
                # in 40 000 s has E_ff = 10). The "all arrived" column counts the rest.
                done = [r for r in s_rows if r["arrived_fraction"] == 1.0]
                per[strategy] = {m: group(done, n_of, m) for m, _ in MOTION}
                per[strategy]["arrived"] = group(s_rows, n_of, lambda r: float(r["arrived_fraction"] == 1.0))
                motion_panels(axes[i], per[strategy], ns, strategy, path, channel, f"C{k}")
            axes[i][0].legend(fontsize=7)
            for ax in axes[i][:2]:
                # Egalitarian times and distances run from ~1x to ~50x the hierarchical ones.
                ax.set_yscale("log", nonpositive="clip")
            nan = Estimate(math.nan, math.nan, 0)
            for n in ns:
                h, e = per["hierarchical"], per["egalitarian"]
                table.append([channel, path, n,
                              f"{h['arrived'].get(n, nan).fmt(2)} / {e['arrived'].get(n, nan).fmt(2)}",
                              h["travel_time_s"].get(n, nan), e["travel_time_s"].get(n, nan),
                              diff_ci(e["travel_time_s"].get(n, nan), h["travel_time_s"].get(n, nan)),
                              h["travel_distance_m"].get(n, nan), e["travel_distance_m"].get(n, nan),
                              diff_ci(e["travel_distance_m"].get(n, nan), h["travel_distance_m"].get(n, nan)),
                              h["travel_efficiency"].get(n, nan), e["travel_efficiency"].get(n, nan),
                              h["travel_variance_index"].get(n, nan), e["travel_variance_index"].get(n, nan),
                              *(" / ".join(_worst(of[st], n, key, pick) for st in STRATEGIES)
                                for key, pick in (("member_loss", max), ("connected_fraction", min))),
                              _worst(of["hierarchical"], n, "hop_correct_fraction", min)])
    fig.suptitle(f"Fig. 9: collective motion with a leader, hierarchical vs egalitarian, {network} "
                 "(95 % CI over seeds; solid: ideal information, dashed: 1 Hz HELLOs)")
    summary.table(f"Fig. 9, {network} (with a leader; saved = egalitarian - hierarchical; T, L, E_ff "
                  "and L_var over the runs in which every robot arrived)",
                  ["channel", "path", "N", "all arrived h / e", "T hier", "T egal", "T saved", "L hier",
                   "L egal", "L saved", "E_ff hier", "E_ff egal", "L_var hier", "L_var egal",
                   "member loss (max) h / e", "connected (min) h / e", "hop ok hier (min)"], table)
    return save(fig, out, f"{name}.png")


def _worst(rows: list[Row], n: int, key: str, pick: Callable[..., Any]) -> str:
    """The worst (``pick``) value of ``key`` over the runs of ``rows`` with ``n`` robots, or a dash."""
    vals = [float(r[key]) for r in rows if n_of(r) == n and not isnan_value(r[key])]
    if not vals:
        return "—"
    v = pick(vals)
    return f"{v:.0f}" if key == "member_loss" else f"{v:.4f}"


def fig10b(rows: list[Row], out: Path, summary: Summary) -> Path:
    """E_oa against N per D, both readings; ideal information in the left panel, the 1 Hz channel in the
    middle one (when the store has it)."""
    plt = pyplot()
    channels = channels_of(rows)
    fig, axes = plt.subplots(1, len(channels) + 1, figsize=(5.5 * (len(channels) + 1), 4), squeeze=False)
    ns = sorted({n_of(r) for r in rows})
    ds = sorted({float(p(r, "obstacles.detection_range_m")) for r in rows})
    table: list[list[Any]] = []
    nan = Estimate(math.nan, math.nan, 0)
    for c, channel in enumerate(channels):
        ax = axes[0][c]
        for k, d in enumerate(ds):
            sel = [r for r in rows
                   if float(p(r, "obstacles.detection_range_m")) == d and channel_of(r) == channel]
            eoa = group(sel, n_of, "obstacle_efficiency")
            swarm = group(sel, n_of, "obstacle_efficiency_swarm")
            inside = group(sel, n_of, "robots_inside_obstacle")
            series(ax, eoa, ns, f"D = {d:.0f} m, walker", color=f"C{k}")
            series(ax, swarm, ns, f"D = {d:.0f} m, whole swarm", ls="--", marker="s", color=f"C{k}")
            series(axes[0][-1], group(sel, n_of, "member_loss"), ns, f"D = {d:.0f} m ({channel})",
                    color=f"C{k}", ls=line_style(channel))
            for n in ns:
                nsel = [r for r in sel if n_of(r) == n]
                table.append([channel, f"{d:.0f}", n, eoa.get(n, nan), swarm.get(n, nan),
                              sum(1 for r in nsel if not isnan_value(r["obstacle_efficiency"])), len(nsel),
                              inside.get(n, nan), max((int(r["member_loss"]) for r in nsel), default="—"),
                              mean_ci(r["travel_efficiency"] for r in nsel)])
        ax.axhline(0.85, color="0.5", ls=":", lw=1)
        ax.set_title(f"E_oa (eq. 11), {channel}: walker (solid), whole swarm (dashed)", fontsize=9)
    axes[0][-1].set_title("member loss at the end")
    for ax in axes[0]:
        ax.set_xlabel("N")
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 10(b): obstacle avoidance, 600 m obstacle, leaderless (dotted: the paper's 0.85)")
    summary.table("Fig. 10(b) (E_oa; Rd = 260 m)", ["channel", "D (m)", "N", "E_oa walker", "E_oa swarm",
                                                   "runs with E_oa", "runs",
                                                   "robots inside obstacle", "member loss (max)", "E_ff"],
                  table)
    return save(fig, out, "fig10b.png")


def _gps(r: Row) -> str:
    g = p(r, "faults.gps") or {}
    return "GPS error 0-5 m" if g.get("kind", "none") != "none" else "no GPS error"


def fig11(rows: list[Row], out: Path, summary: Summary) -> Path:
    plt = pyplot()
    fig, axes = plt.subplots(3, 4, figsize=(16, 10))
    table: list[list[Any]] = []
    nan = Estimate(math.nan, math.nan, 0)
    channels = channels_of(rows)
    for channel in channels:
        for i, path, sel, ns in by_path(rows, channel):
            per: dict[str, dict[str, dict[Any, Estimate]]] = {}
            for k, g in enumerate(("no GPS error", "GPS error 0-5 m")):
                g_rows = [r for r in sel if _gps(r) == g]
                per[g] = {m: group(g_rows, n_of, m) for m, _ in MOTION}
                motion_panels(axes[i], per[g], ns, g, path, channel, f"C{k}")
            axes[i][0].legend(fontsize=7)
            for n in ns:
                row: list[Any] = [channel, path, n]
                for m, _ in MOTION:
                    a, b = per["no GPS error"][m].get(n, nan), per["GPS error 0-5 m"][m].get(n, nan)
                    rel = 100.0 * (b.mean - a.mean) / a.mean if a.n and b.n else math.nan
                    row += [a, b, f"{rel:+.2f} %"]
                table.append(row)
    fig.suptitle("Fig. 11: resistance to GPS error (uniform 0-5 m each control step), leaderless, 95 % CI "
                 "(solid: ideal information, dashed: 1 Hz HELLOs)")
    summary.table("Fig. 11 (GPS error; change = with - without, relative)",
                  ["channel", "path", "N", "T no err", "T err", "ΔT", "L no err", "L err", "ΔL",
                   "E_ff no err", "E_ff err", "ΔE_ff", "L_var no err", "L_var err", "ΔL_var"], table)
    return save(fig, out, "fig11.png")


def _adaptive(r: Row) -> bool:
    return bool(p(r, "adaptive.enabled", True))


def _obstacle13(r: Row) -> bool:
    """A run with an obstacle: its clearance metric is defined (the point's parameters may not say so when
    the obstacle comes from the base scenario, as in sweep_fig13a.toml)."""
    clearance = r.get("obstacle_clearance_min_m")
    return clearance is not None and not math.isnan(clearance)


def fig13(rows: list[Row], out: Path, summary: Summary) -> Path:
    """(a) S_ta with the obstacle, (b) time saved without it; per channel (ideal solid, 1 Hz dashed)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.2))
    nan = Estimate(math.nan, math.nan, 0)
    ns = sorted({n_of(r) for r in rows})
    channels = channels_of(rows)
    table_a: list[list[Any]] = []
    table_b: list[list[Any]] = []
    for channel in channels:
        ls = line_style(channel)
        obs = [r for r in rows if _obstacle13(r) and channel_of(r) == channel]
        st = {a: group([r for r in obs if _adaptive(r) == a], n_of, "topology_stability")
              for a in (True, False)}
        series(axes[0], st[True], ns, f"self-adaptive ({channel})", color="C0", ls=ls)
        series(axes[0], st[False], ns, f"fixed ratios = 1 ({channel})", color="C1", ls=ls)
        for n in ns:
            a, f = st[True].get(n, nan), st[False].get(n, nan)
            if not (a.n or f.n):
                continue
            rel = 100.0 * (a.mean - f.mean) / f.mean if a.n and f.n else math.nan
            o_sel = [r for r in obs if n_of(r) == n]
            table_a.append([channel, n, a, f, f"{rel:+.1f} %",
                            mean_ci(r.get("topology_stability_bypass") for r in o_sel if _adaptive(r)),
                            mean_ci(r.get("topology_stability_bypass") for r in o_sel if not _adaptive(r)),
                            mean_ci(r["obstacle_efficiency"] for r in o_sel if _adaptive(r)),
                            mean_ci(r["obstacle_efficiency"] for r in o_sel if not _adaptive(r)),
                            max((int(r["member_loss"]) for r in o_sel), default="—")])
        free = [r for r in rows if not _obstacle13(r) and channel_of(r) == channel]
        for path in PATHS:
            sel = [r for r in free if p(r, "path.kind") == path]
            tt = {a: group([r for r in sel if _adaptive(r) == a], n_of, "travel_time_s")
                  for a in (True, False)}
            saved = {}
            for n in ns:
                a, f = tt[True].get(n, nan), tt[False].get(n, nan)
                if a.n and f.n:
                    d = diff_ci(f, a)
                    saved[n] = Estimate(100.0 * d.mean / f.mean, 100.0 * d.ci / f.mean, d.n)
                    table_b.append([channel, path, n, a, f, saved[n]])
            colour = PATH_COLOURS[path]
            series(axes[1], saved, ns, f"{path} ({channel})", color=colour, ls=ls)
            if channel == "ideal":
                series(axes[2], tt[True], ns, f"{path}, adaptive", color=colour)
                series(axes[2], tt[False], ns, f"{path}, fixed", ls=":", marker="s", color=colour)
    axes[0].set_title("(a) topology stability S_ta, 600 m obstacle, line")
    axes[1].axhline(0.0, color="0.5", lw=0.8)
    axes[1].set_title("(b) travel time saved by self-adaptation (%), no obstacle")
    axes[2].set_title("travel time (s), no obstacle, ideal information")
    for ax in axes:
        ax.set_xlabel("N")
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 13: self-adaptive vs fixed ratios (alpha_A/alpha_R = beta_G/beta_T = 1), "
                 "leaderless, 95 % CI (solid: ideal information, dashed: 1 Hz HELLOs)")
    summary.table("Fig. 13(a) (stability with the obstacle)", ["channel", "N", "S_ta adaptive", "S_ta fixed",
                                                               "change", "S_ta bypass adaptive",
                                                               "S_ta bypass fixed", "E_oa adaptive",
                                                               "E_oa fixed", "member loss (max)"], table_a)
    summary.table("Fig. 13(b) (travel time without obstacle; saved = (fixed - adaptive) / fixed)",
                  ["channel", "path", "N", "T adaptive (s)", "T fixed (s)", "saved (%)"], table_b)
    return save(fig, out, "fig13.png")
