"""The paper's figures (Figs. 8-13) and the message-loss study's, drawn from sweep stores.

Reads the SQLite stores written by ``netswarm sweep`` (one per sweep file, named ``<sweep name>.sqlite``)
from a directory and writes PNGs with 95 % confidence intervals (mean +- t standard errors over the n seeds
of a point, t the 97.5 % quantile of Student's t with n - 1 degrees of freedom: 2.776 at n = 5, 1.984 at
n = 100) plus ``summary.md``, the numbers behind every plotted point::

    netswarm figures out/figs --out docs/figures
    python analysis/figures.py out/figs --out docs/figures

Stores and the sweep files that fill them:

=====================  ==================================================
fig8.sqlite            scenarios/paper/sweep_fig8.toml
fig9.sqlite            scenarios/paper/sweep_fig9.toml
fig9_loss10.sqlite     scenarios/paper/sweep_fig9_loss10.toml (optional: Fig. 9 at 10 % loss)
fig10b.sqlite          scenarios/paper/sweep_fig10b.toml
fig11.sqlite           scenarios/paper/sweep_fig11.toml
fig12.sqlite           scenarios/paper/sweep_fig12.toml (plus one recorded re-run, analysis/fig12_failure.py)
fig13.sqlite           scenarios/paper/sweep_fig13.toml
loss_bernoulli.sqlite  scenarios/sweeps/loss_bernoulli.toml (and loss_bursty, latency, hello_period,
                       hello_period_obstacle, timeout: scenarios/sweeps/<name>.toml)
=====================  ==================================================

A figure whose store is missing is skipped (and named); no store at all is an error (exit 2).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

Row = dict[str, Any]
PATHS = ("line", "sine", "circle")
PATH_COLOURS = {"line": "tab:blue", "sine": "tab:orange", "circle": "tab:green"}


class FiguresError(Exception):
    """A problem with the input stores; ``str()`` is one line."""


# --------------------------------------------------------------------------------------------- stats
@dataclass(frozen=True)
class Estimate:
    """Mean of one metric over the seeds of one point, with the half-width of its 95 % CI."""

    mean: float
    ci: float
    n: int

    def fmt(self, digits: int = 3) -> str:
        if self.n == 0 or math.isnan(self.mean):
            return "—"
        if math.isnan(self.ci):
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} ± {self.ci:.{digits}f}"


def t95(dof: float) -> float:
    """The two-sided 95 % quantile of Student's t with ``dof`` degrees of freedom (1.96 as dof -> inf)."""
    return float(stats.t.ppf(0.975, dof))


def mean_ci(values: Iterable[Any]) -> Estimate:
    """Mean and t95(n - 1) * standard error (sample std, ddof = 1) of the n finite values; NaN/None skipped.

    One value has no spread estimate: its CI is NaN. No values: mean NaN, n = 0.
    """
    x = np.array([float(v) for v in values if v is not None and not _isnan(v)], dtype=float)
    x = x[np.isfinite(x)]
    n = int(x.shape[0])
    if n == 0:
        return Estimate(math.nan, math.nan, 0)
    if n == 1:
        return Estimate(float(x[0]), math.nan, 1)
    return Estimate(float(x.mean()), t95(n - 1) * float(x.std(ddof=1)) / math.sqrt(n), n)


def _isnan(v: Any) -> bool:
    return isinstance(v, float) and math.isnan(v)


def group(rows: Iterable[Row], key: Callable[[Row], Any],
          metric: str | Callable[[Row], Any]) -> dict[Any, Estimate]:
    """Rows grouped by ``key(row)``, each group's ``metric`` (a column name or a function) as an Estimate."""
    buckets: dict[Any, list[Any]] = defaultdict(list)
    get = (lambda r: r.get(metric)) if isinstance(metric, str) else metric
    for r in rows:
        buckets[key(r)].append(get(r))
    return {k: mean_ci(v) for k, v in buckets.items()}


def diff_ci(a: Estimate, b: Estimate) -> Estimate:
    """a - b for independent samples (two :func:`mean_ci` estimates): Welch's t interval. The standard
    errors (each CI over its t95(n - 1)) add in quadrature; the degrees of freedom are Welch-Satterthwaite's.
    """
    if math.isnan(a.ci) or math.isnan(b.ci):
        return Estimate(a.mean - b.mean, math.nan, min(a.n, b.n))
    va, vb = (a.ci / t95(a.n - 1)) ** 2, (b.ci / t95(b.n - 1)) ** 2
    if va + vb == 0.0:
        return Estimate(a.mean - b.mean, 0.0, min(a.n, b.n))
    dof = (va + vb) ** 2 / (va**2 / (a.n - 1) + vb**2 / (b.n - 1))
    return Estimate(a.mean - b.mean, t95(dof) * math.sqrt(va + vb), min(a.n, b.n))


# --------------------------------------------------------------------------------------------- input
def load_store(path: Path) -> list[Row]:
    """Finished rows of one store (``netswarm.experiments.store.results``)."""
    from netswarm.experiments.store import StoreError, results

    try:
        return results(path)
    except StoreError as err:
        raise FiguresError(str(err)) from None


def table_main(argv: list[str] | None, doc: str, prog: str,
               tables: Sequence[tuple[str, Callable[[list[Row]], str]]]) -> int:
    """The main of the table scripts (``fidelity.py``, ``robustness.py``): read a directory of stores
    and print each ``(name, table)``'s Markdown from ``<dir>/<name>.sqlite`` under a heading, skipping
    (with a note on stderr) the stores that are missing; exit status 2 if none was found."""
    ap = argparse.ArgumentParser(prog=prog, description=doc.splitlines()[0])
    ap.add_argument("stores", type=Path, help="directory holding the .sqlite stores")
    stores = ap.parse_args(argv).stores
    found = False
    for name, table in tables:
        path = stores / f"{name}.sqlite"
        if not path.is_file():
            print(f"({name}: no store at {path})", file=sys.stderr)
            continue
        found = True
        print(f"### {name} ({path})\n")
        print(table(load_store(path)))
        print()
    if not found:
        print(f"{prog}: error: no store in {stores}", file=sys.stderr)
        return 2
    return 0


def p(row: Row, key: str, default: Any = None) -> Any:
    """A run's override for dotted ``key`` (its sweep point's parameters)."""
    return row["params"].get(key, default)


def case_of(row: Row) -> str:
    """Message-loss sweeps: "leaderless", "leader" (hierarchical, the paper's rules), "leader, robust"
    (the robust variant of docs/message-loss.md, depth-paced), "leader, robust (stretch)" (the same,
    stretch-paced) or "obstacle" (leaderless + obstacle)."""
    strategy = row.get("strategy") or p(row, "leader.strategy", "leaderless")
    has_obstacle = not math.isnan(row.get("obstacle_clearance_min_m") or math.nan) or bool(
        p(row, "obstacles.shapes", None))
    if strategy == "hierarchical":
        if p(row, "leader.lost_follower", "stop") == "heading":
            stretch = p(row, "leader.leader_wait") == "stretch"
            return "leader, robust (stretch)" if stretch else "leader, robust"
        return "leader + obstacle" if has_obstacle else "leader"
    return "obstacle" if has_obstacle else "leaderless"


# --------------------------------------------------------------------------------------------- drawing
def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _series(ax: Any, est: dict[Any, Estimate], xs: Sequence[Any], label: str, **kw: Any) -> None:
    pts = [(x, est[x]) for x in xs if x in est and est[x].n > 0]
    if not pts:
        return
    x = [float(a) for a, _ in pts]
    y = [e.mean for _, e in pts]
    err = [0.0 if math.isnan(e.ci) else e.ci for _, e in pts]
    ax.errorbar(x, y, yerr=err, capsize=3, marker=kw.pop("marker", "o"), ms=4, lw=1.2, label=label, **kw)


def _save(fig: Any, out: Path, name: str) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    path = out / name
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


class Summary:
    """Markdown tables of every plotted estimate, written next to the figures."""

    def __init__(self) -> None:
        self.parts: list[str] = []

    def table(self, title: str, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
        lines = [f"### {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for r in rows:
            lines.append("| " + " | ".join(c.fmt() if isinstance(c, Estimate) else str(c) for c in r) + " |")
        self.parts.append("\n".join(lines) + "\n")

    def text(self) -> str:
        return ("# Numbers behind docs/figures (generated by `netswarm figures`; mean ± 95 % CI "
                "half-width over seeds)\n\n" + "\n".join(self.parts))


MOTION = (("travel_time_s", "travel time (s)"), ("travel_distance_m", "travel distance (m)"),
          ("travel_efficiency", "travel efficiency"), ("travel_variance_index", "travel variance index"))


def _n_of(r: Row) -> int:
    return int(r["n_robots"])


def _channel(r: Row) -> str:
    return str(p(r, "radio.channel", "hello"))


def _channels(rows: list[Row]) -> list[str]:
    """The channels present in ``rows``, ideal information first."""
    return [c for c in ("ideal", "hello") if any(_channel(r) == c for r in rows)]


def _line_style(channel: str) -> str:
    """Ideal information solid, the 1 Hz channel dashed, in every figure that shows both."""
    return "-" if channel == "ideal" else "--"


def _motion_panels(axes_row: Any, ests: dict[str, dict[Any, Estimate]], ns: Sequence[int], label: str,
                   path: str, channel: str, colour: str) -> None:
    """One series per MOTION metric along a row of panels (Figs. 9 and 11)."""
    for ax, (m, title) in zip(axes_row, MOTION, strict=True):
        _series(ax, ests[m], ns, f"{label} ({channel})", color=colour, ls=_line_style(channel))
        ax.set_title(f"{path}: {title}")
        ax.set_xlabel("N")


def _by_path(rows: list[Row], channel: str) -> Iterator[tuple[int, str, list[Row], list[int]]]:
    """(row index, path, that channel's rows on the path, their N values) for each path of the figure."""
    for i, path in enumerate(PATHS):
        sel = [r for r in rows if p(r, "path.kind") == path and _channel(r) == channel]
        yield i, path, sel, sorted({_n_of(r) for r in sel})


# Fig. 8's extra panels: what the swarm did along P, beside the paper's distance-based metrics.
PROGRESS = (("travel_efficiency_progress", "E_ff on progress along P"),
            ("travel_distance_to_t_m", "distance travelled + left to T (m)"))


def fig8(rows: list[Row], out: Path, summary: Summary) -> Path:
    """Fig. 8 per path, one line style per channel (ideal information solid, the 1 Hz channel dashed)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 6, figsize=(24, 3.8))
    ns = sorted({_n_of(r) for r in rows})
    channels = _channels(rows)
    table: list[list[Any]] = []
    for channel in channels:
        for path in PATHS:
            sel = [r for r in rows if p(r, "path.kind") == path and _channel(r) == channel]
            ests = {m: group(sel, _n_of, m) for m, _ in (*MOTION, *PROGRESS, ("topology_stability", ""))}
            for ax, (m, label) in zip(axes, (*MOTION, *PROGRESS), strict=True):
                _series(ax, ests[m], ns, f"{path} ({channel})", color=PATH_COLOURS[path],
                        ls=_line_style(channel))
                ax.set_xlabel("N")
                ax.set_title(label)
            nan = Estimate(math.nan, math.nan, 0)
            for n in ns:
                at_n = [r for r in sel if _n_of(r) == n]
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
    return _save(fig, out, "fig8.png")


STRATEGIES = ("hierarchical", "egalitarian")


def fig9(rows: list[Row], out: Path, summary: Summary, *, name: str = "fig9",
         network: str = "no loss") -> Path:
    """Fig. 9 per path, one colour per strategy, one line style per channel (ideal solid, 1 Hz dashed)."""
    plt = _plt()
    fig, axes = plt.subplots(3, 4, figsize=(16, 10))
    table: list[list[Any]] = []
    channels = _channels(rows)
    for channel in channels:
        for i, path, sel, ns in _by_path(rows, channel):
            per: dict[str, dict[str, dict[Any, Estimate]]] = {}
            of: dict[str, list[Row]] = {}
            for k, strategy in enumerate(("hierarchical", "egalitarian")):
                s_rows = of[strategy] = [r for r in sel if p(r, "leader.strategy") == strategy]
                # Motion metrics over the runs in which every robot arrived: a swarm that never reached T
                # has no travel time, and its E_ff = length / L is meaningless (a jammed run that moved 1 km
                # in 40 000 s has E_ff = 10). The "all arrived" column counts the rest.
                done = [r for r in s_rows if r["arrived_fraction"] == 1.0]
                per[strategy] = {m: group(done, _n_of, m) for m, _ in MOTION}
                per[strategy]["arrived"] = group(s_rows, _n_of, lambda r: float(r["arrived_fraction"] == 1.0))
                _motion_panels(axes[i], per[strategy], ns, strategy, path, channel, f"C{k}")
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
    return _save(fig, out, f"{name}.png")


def _worst(rows: list[Row], n: int, key: str, pick: Callable[..., Any]) -> str:
    """The worst (``pick``) value of ``key`` over the runs of ``rows`` with ``n`` robots, or a dash."""
    vals = [float(r[key]) for r in rows if _n_of(r) == n and not _isnan(r[key])]
    if not vals:
        return "—"
    v = pick(vals)
    return f"{v:.0f}" if key == "member_loss" else f"{v:.4f}"


def fig10b(rows: list[Row], out: Path, summary: Summary) -> Path:
    """E_oa against N per D, both readings; ideal information in the left panel, the 1 Hz channel in the
    middle one (when the store has it)."""
    plt = _plt()
    channels = _channels(rows)
    fig, axes = plt.subplots(1, len(channels) + 1, figsize=(5.5 * (len(channels) + 1), 4), squeeze=False)
    ns = sorted({_n_of(r) for r in rows})
    ds = sorted({float(p(r, "obstacles.detection_range_m")) for r in rows})
    table: list[list[Any]] = []
    nan = Estimate(math.nan, math.nan, 0)
    for c, channel in enumerate(channels):
        ax = axes[0][c]
        for k, d in enumerate(ds):
            sel = [r for r in rows
                   if float(p(r, "obstacles.detection_range_m")) == d and _channel(r) == channel]
            eoa = group(sel, _n_of, "obstacle_efficiency")
            swarm = group(sel, _n_of, "obstacle_efficiency_swarm")
            inside = group(sel, _n_of, "robots_inside_obstacle")
            _series(ax, eoa, ns, f"D = {d:.0f} m, walker", color=f"C{k}")
            _series(ax, swarm, ns, f"D = {d:.0f} m, whole swarm", ls="--", marker="s", color=f"C{k}")
            _series(axes[0][-1], group(sel, _n_of, "member_loss"), ns, f"D = {d:.0f} m ({channel})",
                    color=f"C{k}", ls=_line_style(channel))
            for n in ns:
                nsel = [r for r in sel if _n_of(r) == n]
                table.append([channel, f"{d:.0f}", n, eoa.get(n, nan), swarm.get(n, nan),
                              sum(1 for r in nsel if not _isnan(r["obstacle_efficiency"])), len(nsel),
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
    return _save(fig, out, "fig10b.png")


def _gps(r: Row) -> str:
    g = p(r, "faults.gps") or {}
    return "GPS error 0-5 m" if g.get("kind", "none") != "none" else "no GPS error"


def fig11(rows: list[Row], out: Path, summary: Summary) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(3, 4, figsize=(16, 10))
    table: list[list[Any]] = []
    nan = Estimate(math.nan, math.nan, 0)
    channels = _channels(rows)
    for channel in channels:
        for i, path, sel, ns in _by_path(rows, channel):
            per: dict[str, dict[str, dict[Any, Estimate]]] = {}
            for k, g in enumerate(("no GPS error", "GPS error 0-5 m")):
                g_rows = [r for r in sel if _gps(r) == g]
                per[g] = {m: group(g_rows, _n_of, m) for m, _ in MOTION}
                _motion_panels(axes[i], per[g], ns, g, path, channel, f"C{k}")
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
    return _save(fig, out, "fig11.png")


def _adaptive(r: Row) -> bool:
    return bool(p(r, "adaptive.enabled", True))


def _obstacle13(r: Row) -> bool:
    """A run with an obstacle: its clearance metric is defined (the point's parameters may not say so when
    the obstacle comes from the base scenario, as in sweep_fig13a.toml)."""
    clearance = r.get("obstacle_clearance_min_m")
    return clearance is not None and not math.isnan(clearance)


def fig13(rows: list[Row], out: Path, summary: Summary) -> Path:
    """(a) S_ta with the obstacle, (b) time saved without it; per channel (ideal solid, 1 Hz dashed)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.2))
    nan = Estimate(math.nan, math.nan, 0)
    ns = sorted({_n_of(r) for r in rows})
    channels = _channels(rows)
    table_a: list[list[Any]] = []
    table_b: list[list[Any]] = []
    for channel in channels:
        ls = _line_style(channel)
        obs = [r for r in rows if _obstacle13(r) and _channel(r) == channel]
        st = {a: group([r for r in obs if _adaptive(r) == a], _n_of, "topology_stability")
              for a in (True, False)}
        _series(axes[0], st[True], ns, f"self-adaptive ({channel})", color="C0", ls=ls)
        _series(axes[0], st[False], ns, f"fixed ratios = 1 ({channel})", color="C1", ls=ls)
        for n in ns:
            a, f = st[True].get(n, nan), st[False].get(n, nan)
            if not (a.n or f.n):
                continue
            rel = 100.0 * (a.mean - f.mean) / f.mean if a.n and f.n else math.nan
            o_sel = [r for r in obs if _n_of(r) == n]
            table_a.append([channel, n, a, f, f"{rel:+.1f} %",
                            mean_ci(r.get("topology_stability_bypass") for r in o_sel if _adaptive(r)),
                            mean_ci(r.get("topology_stability_bypass") for r in o_sel if not _adaptive(r)),
                            mean_ci(r["obstacle_efficiency"] for r in o_sel if _adaptive(r)),
                            mean_ci(r["obstacle_efficiency"] for r in o_sel if not _adaptive(r)),
                            max((int(r["member_loss"]) for r in o_sel), default="—")])
        free = [r for r in rows if not _obstacle13(r) and _channel(r) == channel]
        for path in PATHS:
            sel = [r for r in free if p(r, "path.kind") == path]
            tt = {a: group([r for r in sel if _adaptive(r) == a], _n_of, "travel_time_s")
                  for a in (True, False)}
            saved = {}
            for n in ns:
                a, f = tt[True].get(n, nan), tt[False].get(n, nan)
                if a.n and f.n:
                    d = diff_ci(f, a)
                    saved[n] = Estimate(100.0 * d.mean / f.mean, 100.0 * d.ci / f.mean, d.n)
                    table_b.append([channel, path, n, a, f, saved[n]])
            colour = PATH_COLOURS[path]
            _series(axes[1], saved, ns, f"{path} ({channel})", color=colour, ls=ls)
            if channel == "ideal":
                _series(axes[2], tt[True], ns, f"{path}, adaptive", color=colour)
                _series(axes[2], tt[False], ns, f"{path}, fixed", ls=":", marker="s", color=colour)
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
    return _save(fig, out, "fig13.png")


# --------------------------------------------------------------------------------------------- message loss
LOSS_METRICS: tuple[tuple[str, str, Callable[[Row], Any]], ...] = (
    ("connected", "connected fraction of control steps", lambda r: r["connected_fraction"]),
    ("member_loss", "member loss at the end (robots)", lambda r: r["member_loss"]),
    ("arrived", "fraction of robots arrived", lambda r: r["arrived_fraction"]),
    ("travel_time", "travel time (s; arrived robots)", lambda r: r["travel_time_s"]),
    ("stability", "topology stability S_ta", lambda r: r["topology_stability"]),
    ("hop", "hop index correct (leader case)", lambda r: r["hop_correct_fraction"]),
    ("election", "election convergence (s, obstacle case)", lambda r: r["election_converge_s"]),
    ("missing", "true neighbours missing from tables", lambda r: r["table_missing_fraction"]),
)
CASES = ("leaderless", "leader", "leader, robust", "leader, robust (stretch)", "obstacle")


def _loss_p(r: Row) -> float:
    loss = p(r, "radio.loss") or []
    if not loss:
        return 0.0
    m = loss[0]
    if m["kind"] == "bernoulli":
        return float(m["p"])
    if m["kind"] == "gilbert_elliott":
        from netswarm.config import GilbertElliottLoss

        return round(GilbertElliottLoss.model_validate(m).stationary_loss, 3)
    raise FiguresError(f"loss kind {m['kind']!r} not plotted")


def _delay(r: Row) -> float:
    return float((p(r, "radio.latency") or {}).get("delay_s", 0.0))


def _period(r: Row) -> float:
    return float(p(r, "radio.hello_period_s", 1.0))


def _timeout(r: Row) -> float:
    return float(p(r, "radio.neighbour_timeout_s", 3.5))


def loss_figure(studies: Sequence[tuple[str, list[Row], Callable[[Row], float]]], xlabel: str, title: str,
                out: Path, name: str, summary: Summary, log_x: bool = False) -> Path:
    """One 2x4 panel figure: each metric against the study's x, a line per (case, study)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 4, figsize=(17, 7.5))
    styles = ("-", "--", ":")
    colours = {"leaderless": "tab:blue", "leader": "tab:orange", "obstacle": "tab:green",
               "leader + obstacle": "tab:red", "leader, robust": "tab:purple",
               "leader, robust (stretch)": "tab:brown"}
    table: list[list[Any]] = []
    for k, (label, rows, xfn) in enumerate(studies):
        xs = sorted({xfn(r) for r in rows})
        for case in sorted({case_of(r) for r in rows}, key=lambda c: (c not in CASES, c)):
            sel = [r for r in rows if case_of(r) == case]
            ests = {key: group(sel, xfn, fn) for key, _, fn in LOSS_METRICS}
            for ax, (key, mlabel, _) in zip(axes.flat, LOSS_METRICS, strict=True):
                lab = f"{case}" + (f" ({label})" if label else "")
                _series(ax, ests[key], xs, lab, ls=styles[k % 3], color=colours.get(case))
                ax.set_title(mlabel, fontsize=10)
                ax.set_xlabel(xlabel)
                if log_x:
                    ax.set_xscale("log", base=2)
            nan = Estimate(math.nan, math.nan, 0)
            for x in xs:
                xsel = [r for r in sel if xfn(r) == x]
                timed = sum(1 for r in xsel if r["timed_out"])
                table.append([label or "—", case, x, len(xsel), timed,
                              *(ests[key].get(x, nan) for key, _, _ in LOSS_METRICS)])
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(title + " (10 km line, N = 10; 95 % CI over seeds)")
    summary.table(title, ["study", "case", xlabel, "runs", "timed out",
                          *(m for _, m, _ in LOSS_METRICS)], table)
    return _save(fig, out, name)


# --------------------------------------------------------------------------------------------- driver
def _stores(store_dir: Path) -> dict[str, Path]:
    if not store_dir.exists():
        raise FiguresError(f"{store_dir}: no such directory")
    if store_dir.is_file():
        return {store_dir.stem: store_dir}
    found = {f.stem: f for f in sorted(store_dir.glob("*.sqlite"))}
    if not found:
        raise FiguresError(f"{store_dir}: no sweep stores (*.sqlite) in it")
    return found


def draw_all(store_dir: Path, out: Path, *, fig12_rerun: bool = True) -> tuple[list[Path], list[str]]:
    """Draw every figure whose store is present; returns (written paths, notes on skipped figures)."""
    stores = _stores(store_dir)
    rows: dict[str, list[Row]] = {}
    for name, path in stores.items():
        rows[name] = load_store(path)
    if not any(rows.values()):
        raise FiguresError(f"{store_dir}: the stores hold no finished runs")
    written: list[Path] = []
    skipped: list[str] = []
    summary = Summary()
    if not rows.get("fig13") and (rows.get("fig13a") or rows.get("fig13b")):
        # The fidelity runs split Fig. 13 into (a) and (b) stores; the figure shows ideal information.
        rows["fig13"] = [r for r in (rows.get("fig13a") or []) + (rows.get("fig13b") or [])
                         if _channel(r) == "ideal"]
    paper = (("fig8", fig8), ("fig9", fig9), ("fig10b", fig10b), ("fig11", fig11), ("fig13", fig13))
    for name, fn in paper:
        if rows.get(name):
            written.append(fn(rows[name], out, summary))
        else:
            skipped.append(f"{name}: no {name}.sqlite with finished runs")
    if rows.get("fig9_loss10"):
        written.append(fig9(rows["fig9_loss10"], out, summary, name="fig9_loss10",
                            network="10 % Bernoulli loss, 50 ms latency"))
    if rows.get("fig12") and fig12_rerun:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import fig12_failure

        log, _ = fig12_failure.record(1)
        written.append(fig12_failure.draw(log, out, fig12_failure._store_summary(stores["fig12"])))
        h = fig12_failure.healing_numbers(log)
        summary.table("Fig. 12 (seed 1, robot 14 fails at 200 s)", list(h),
                      [[f"{v:.2f}" for v in h.values()]])
        def key(r: Row) -> tuple[str, bool]:
            return _channel(r), bool(p(r, "faults.failures"))

        by = group(rows["fig12"], key, "connected_fraction")
        ml = group(rows["fig12"], key, "member_loss")
        tt = group(rows["fig12"], key, "travel_time_s")
        summary.table("Fig. 12 (all seeds)", ["channel", "failure", "seeds", "connected fraction",
                                               "member loss", "travel time (s)"],
                      [[*k, by[k].n, by[k], ml[k], tt[k]] for k in sorted(by)])
    elif not rows.get("fig12"):
        skipped.append("fig12: no fig12.sqlite with finished runs")
    loss_studies = [(label, rows[key], _loss_p) for label, key in
                    (("Bernoulli", "loss_bernoulli"), ("Gilbert-Elliott", "loss_bursty")) if rows.get(key)]
    if loss_studies:
        written.append(loss_figure(loss_studies, "loss rate (long-run mean)", "Message loss: Bernoulli "
                                   "(solid) vs bursty Gilbert-Elliott (dashed)", out, "loss.png", summary))
    else:
        skipped.append("loss.png: no loss_bernoulli / loss_bursty store")
    single: tuple[tuple[str, Callable[[Row], float], str, str, bool], ...] = (
        ("latency", _delay, "latency (s)", "Constant latency", False),
        ("timeout", _timeout, "neighbour timeout (s)", "Neighbour timeout at 30 % Bernoulli loss", False),
    )
    for name, xfn, xlabel, title, logx in single:
        if rows.get(name):
            written.append(loss_figure([("", rows[name], xfn)], xlabel, title, out, f"{name}.png", summary,
                                       log_x=logx))
        else:
            skipped.append(f"{name}.png: no {name}.sqlite")
    hello = (rows.get("hello_period") or []) + (rows.get("hello_period_obstacle") or [])
    if hello:
        written.append(loss_figure([("", hello, _period)], "HELLO period (s; timeout = 3.5 periods)",
                                   "HELLO period", out, "hello_period.png", summary, log_x=True))
    else:
        skipped.append("hello_period.png: no hello_period store")
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.md").write_text(summary.text(), encoding="utf-8")
    written.append(out / "summary.md")
    return written, skipped


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="netswarm figures", description=__doc__.splitlines()[0])
    add_arguments(ap)
    return run_command(ap.parse_args(argv))


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("stores", type=Path, metavar="STORE_DIR",
                    help="directory of sweep stores (<sweep name>.sqlite), or one store")
    ap.add_argument("--out", type=Path, default=Path("docs/figures"), help="output directory (default: "
                    "docs/figures)")
    ap.add_argument("--no-fig12-rerun", action="store_true",
                    help="skip the recorded re-run that draws fig12.png")


def run_command(args: argparse.Namespace) -> int:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("netswarm: error: figures need matplotlib (pip install matplotlib)", file=sys.stderr)
        return 2
    try:
        written, skipped = draw_all(args.stores, args.out, fig12_rerun=not args.no_fig12_rerun)
    except FiguresError as err:
        print(f"netswarm: error: {err}", file=sys.stderr)
        return 2
    for w in written:
        print(f"wrote {w}")
    for s in skipped:
        print(f"skipped {s}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
