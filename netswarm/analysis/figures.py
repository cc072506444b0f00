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
fig12.sqlite           scenarios/paper/sweep_fig12.toml (plus one recorded re-run, netswarm.analysis.failure)
fig13.sqlite           scenarios/paper/sweep_fig13.toml
loss_bernoulli.sqlite  scenarios/sweeps/loss_bernoulli.toml (and loss_bursty, latency, hello_period,
                       hello_period_obstacle, timeout: scenarios/sweeps/<name>.toml)
density.sqlite         scenarios/sweeps/density.toml, density_large.toml, density_leader.toml,
                       density_leader_large.toml (docs/channel.md)
=====================  ==================================================

A figure whose store is missing is skipped (and named); no store at all is an error (exit 2).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from netswarm.analysis import density, failure
from netswarm.analysis.paper_figures import fig8, fig9, fig10b, fig11, fig13
from netswarm.analysis.plotting import Summary, channel_of, pyplot, save, series
from netswarm.analysis.stats import Estimate, FiguresError, Row, case_of, group, load_store, p

__all__ = ["CASES", "add_arguments", "draw_all", "loss_figure", "main", "run_command"]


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


CASES = ("leaderless", "leader", "leader, robust", "leader, robust (stretch)",
         "leader, robust + rejoin + patience", "leader, robust (stretch) + rejoin", "obstacle")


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
    plt = pyplot()
    fig, axes = plt.subplots(2, 4, figsize=(17, 7.5))
    styles = ("-", "--", ":")
    colours = {"leaderless": "tab:blue", "leader": "tab:orange", "obstacle": "tab:green",
               "leader + obstacle": "tab:red", "leader, robust": "tab:purple",
               "leader, robust (stretch)": "tab:brown", "leader, robust + rejoin + patience": "tab:pink",
               "leader, robust (stretch) + rejoin": "tab:olive"}
    table: list[list[Any]] = []
    for k, (label, rows, xfn) in enumerate(studies):
        xs = sorted({xfn(r) for r in rows})
        for case in sorted({case_of(r) for r in rows}, key=lambda c: (c not in CASES, c)):
            sel = [r for r in rows if case_of(r) == case]
            ests = {key: group(sel, xfn, fn) for key, _, fn in LOSS_METRICS}
            for ax, (key, mlabel, _) in zip(axes.flat, LOSS_METRICS, strict=True):
                lab = f"{case}" + (f" ({label})" if label else "")
                series(ax, ests[key], xs, lab, ls=styles[k % 3], color=colours.get(case))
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
    handles, labels = axes.flat[0].get_legend_handles_labels()
    if len(labels) > 6:
        # Many cases: one legend beside the panels, not over the first one's data.
        fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
    else:
        axes.flat[0].legend(fontsize=7)
    fig.suptitle(title + " (10 km line, N = 10; 95 % CI over seeds)")
    summary.table(title, ["study", "case", xlabel, "runs", "timed out",
                          *(m for _, m, _ in LOSS_METRICS)], table)
    return save(fig, out, name)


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
                         if channel_of(r) == "ideal"]
    paper = (("fig8", fig8), ("fig9", fig9), ("fig10b", fig10b), ("fig11", fig11), ("fig13", fig13))
    for name, fn in paper:
        if rows.get(name):
            written.append(fn(rows[name], out, summary))
        else:
            skipped.append(f"{name}: no {name}.sqlite with finished runs")
    if rows.get("fig9_loss10"):
        written.append(fig9(rows["fig9_loss10"], out, summary, name="fig9_loss10",
                            network="10 % Bernoulli loss, 50 ms latency"))
    if rows.get("fig12") and fig12_rerun and failure.sweep_file() is None:
        skipped.append(f"fig12.png: {failure.SWEEP_RELATIVE} not found (run from the repository's root)")
    elif rows.get("fig12") and fig12_rerun:
        log, _ = failure.record(1)
        written.append(failure.draw(log, out, failure.store_summary(stores["fig12"])))
        h = failure.healing_numbers(log)
        summary.table("Fig. 12 (seed 1, robot 14 fails at 200 s)", list(h),
                      [[f"{v:.2f}" for v in h.values()]])
        def key(r: Row) -> tuple[str, bool]:
            return channel_of(r), bool(p(r, "faults.failures"))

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
    if rows.get("density"):
        written.append(density.density_figure(rows["density"], out, summary))
        cases = {case_of(r) for r in rows["density"]}
        for case, name in (("leader, robust", "density_leader_robust.png"), ("leader", "density_leader.png")):
            if case in cases:
                written.append(density.density_figure(rows["density"], out, summary, case=case, name=name))
    else:
        skipped.append("density.png: no density.sqlite")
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
