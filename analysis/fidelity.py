"""The paper-fidelity tables: Figs. 4, 5, 8, 9, 10(b), 11, 12 and 13 under ideal information and over the
1 Hz channel.

Reads the stores of ``sweep_fig8.toml``, ``sweep_fig5.toml``, ``sweep_fig13b.toml``, ``sweep_fig11.toml``,
``sweep_fig9.toml``, ``sweep_fig10b.toml``, ``sweep_fig12.toml`` and ``sweep_fig13a.toml`` (each
optional) from a directory and prints the Markdown tables ``docs/reproduction.md`` quotes, each cell a
mean with its t-based 95 % CI over the seeds (``figures.mean_ci``)::

    python analysis/fidelity.py out/figs > /tmp/fidelity.md

Columns: T (mean truly-arrived arrival time), E_ff (the paper's, path length / mean distance) and E_ff on
progress (progress along P / distance travelled), L (mean distance) and L + left (distance travelled plus
distance still to go along P), L_var, and per cell how many runs had every robot arrive, lost a member,
were ever split and started travel from a non-biconnected swarm.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable
from typing import Any

from netswarm.analysis.stats import Estimate, diff_ci, mean_ci, table_main

Row = dict[str, Any]
PATHS = ("line", "sine", "circle")
CHANNELS = ("ideal", "hello")


def _p(r: Row, key: str, default: Any = None) -> Any:
    return r["params"].get(key, default)


def _path(r: Row) -> str:
    return str(_p(r, "path.kind"))


def _n(r: Row) -> int:
    return int(_p(r, "swarm.n_robots"))


def _adaptive(r: Row) -> bool:
    return bool(_p(r, "adaptive.enabled", True))


def _cells(rows: list[Row], *keys: Callable[[Row], Any]) -> dict[tuple[Any, ...], list[Row]]:
    """The rows of each table cell: grouped by channel, then by each of ``keys`` in turn."""
    cells: dict[tuple[Any, ...], list[Row]] = defaultdict(list)
    for r in rows:
        cells[(_p(r, "radio.channel", "hello"), *(key(r) for key in keys))].append(r)
    return cells


def _count(rows: list[Row], pred: Any) -> int:
    return sum(1 for r in rows if pred(r))


def _est(rows: list[Row], metric: str) -> Estimate:
    return mean_ci(r.get(metric) for r in rows)


def _completed(rows: list[Row], path: str | None = None) -> list[Row]:
    """The runs (on ``path``, if given) in which every robot arrived: those T, L and E_ff are defined for."""
    return [r for r in rows if r["arrived_fraction"] == 1.0 and (path is None or _path(r) == path)]


def _ratio_ci(a: Estimate, b: Estimate) -> tuple[float, float]:
    """a / b - 1 and the half-width of its 95 % CI (first-order: the CI of a - b over b)."""
    d = diff_ci(a, b)
    return a.mean / b.mean - 1.0, d.ci / b.mean


def fig8(rows: list[Row]) -> str:
    out = ["| channel | path | N | T (s) | E_ff | E_ff progress | L (m) | L + left (m) | L_var | all arrived "
           "| member loss | ever split | init not biconn. |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    cells = _cells(rows, _path, _n)
    for ch in CHANNELS:
        for path in PATHS:
            for n in sorted({k[2] for k in cells if k[0] == ch and k[1] == path}):
                c = cells[(ch, path, n)]
                out.append(
                    f"| {ch} | {path} | {n} | {_est(c, 'travel_time_s').fmt(0)} "
                    f"| {_est(c, 'travel_efficiency').fmt(3)} "
                    f"| {_est(c, 'travel_efficiency_progress').fmt(4)} "
                    f"| {_est(c, 'travel_distance_m').fmt(0)} | {_est(c, 'travel_distance_to_t_m').fmt(0)} "
                    f"| {_est(c, 'travel_variance_index').fmt(4)} "
                    f"| {_count(c, lambda r: r['arrived_fraction'] == 1.0)}/{len(c)} "
                    f"| {_count(c, lambda r: r['member_loss'] > 0)} | {_count(c, lambda r: r['ever_split'])} "
                    f"| {_count(c, lambda r: not r['init_biconnected'])} |")
    out += ["", "Curved paths' time cost against the line (T_path / T_line - 1, same channel and N):", "",
            "| channel | N | sine | circle |", "|---|---|---|---|"]
    for ch in CHANNELS:
        for n in sorted({k[2] for k in cells if k[0] == ch}):
            line = _est(cells[(ch, "line", n)], "travel_time_s")
            parts = []
            for path in ("sine", "circle"):
                rel, ci = _ratio_ci(_est(cells[(ch, path, n)], "travel_time_s"), line)
                parts.append(f"{100 * rel:+.1f} % ± {100 * ci:.1f}")
            out.append(f"| {ch} | {n} | {parts[0]} | {parts[1]} |")
    return "\n".join(out)


def fig5(rows: list[Row]) -> str:
    out = ["| channel | runs | leader front (s) | front within 300 s | T (s) | E_ff | E_ff progress "
           "| all arrived | member loss | ever split |", "|---|---|---|---|---|---|---|---|---|---|"]
    for ch in CHANNELS:
        c = [r for r in rows if _p(r, "radio.channel", "hello") == ch]
        if not c:
            continue
        front = [r.get("leader_front_s") for r in c]
        within = sum(1 for f in front if f is not None and not math.isnan(f) and f <= 300.0)
        out.append(f"| {ch} | {len(c)} | {_est(c, 'leader_front_s').fmt(0)} | {within}/{len(c)} "
                   f"| {_est(c, 'travel_time_s').fmt(0)} | {_est(c, 'travel_efficiency').fmt(3)} "
                   f"| {_est(c, 'travel_efficiency_progress').fmt(4)} "
                   f"| {_count(c, lambda r: r['arrived_fraction'] == 1.0)}/{len(c)} "
                   f"| {_count(c, lambda r: r['member_loss'] > 0)} "
                   f"| {_count(c, lambda r: r['ever_split'])} |")
    return "\n".join(out)


def fig13b(rows: list[Row]) -> str:
    out = ["| channel | path | N | T adaptive (s) | T fixed (s) | time saved |", "|---|---|---|---|---|---|"]
    cells = _cells(rows, _path, _n, _adaptive)
    for ch in CHANNELS:
        for path in PATHS:
            for n in sorted({k[2] for k in cells if k[0] == ch and k[1] == path}):
                ad = _est(cells[(ch, path, n, True)], "travel_time_s")
                fixed = _est(cells[(ch, path, n, False)], "travel_time_s")
                _, ci = _ratio_ci(fixed, ad)
                saved = 1.0 - ad.mean / fixed.mean
                # CI of the saving 1 - a/f from that of f/a - 1 (same first-order interval, rescaled)
                out.append(f"| {ch} | {path} | {n} | {ad.fmt(0)} | {fixed.fmt(0)} "
                           f"| {100 * saved:.1f} % ± {100 * ci * ad.mean / fixed.mean:.1f} |")
    return "\n".join(out)


def fig11(rows: list[Row]) -> str:
    out = ["| channel | path | N | T no error (s) | T 0-5 m error (s) | T change | E_ff progress change |",
           "|---|---|---|---|---|---|---|"]
    cells = _cells(rows, _path, _n, lambda r: _p(r, "faults.gps", {"kind": "none"})["kind"])
    for ch in CHANNELS:
        for path in PATHS:
            for n in sorted({k[2] for k in cells if k[0] == ch and k[1] == path}):
                a, b = cells[(ch, path, n, "none")], cells[(ch, path, n, "uniform")]
                ta, tb = _est(a, "travel_time_s"), _est(b, "travel_time_s")
                rel, ci = _ratio_ci(tb, ta)
                ea, eb = _est(a, "travel_efficiency_progress"), _est(b, "travel_efficiency_progress")
                erel, eci = _ratio_ci(eb, ea)
                out.append(f"| {ch} | {path} | {n} | {ta.fmt(0)} | {tb.fmt(0)} | {100 * rel:+.1f} % ± "
                           f"{100 * ci:.1f} | {100 * erel:+.2f} % ± {100 * eci:.2f} |")
    return "\n".join(out)


def fig9(rows: list[Row]) -> str:
    out = ["| channel | path | N | runs h / e | all arrived h / e | leader front ≤ 300 s (h) "
           "| T hier (s) | T egal (s) | T saved (s) | L saved (m) | E_ff hier | E_ff egal | E_ff gain "
           "| member loss h / e |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    cells = _cells(rows, _path, _n, lambda r: _p(r, "leader.strategy"))
    for ch in CHANNELS:
        for path in PATHS:
            for n in sorted({k[2] for k in cells if k[0] == ch and k[1] == path}):
                h, e = cells[(ch, path, n, "hierarchical")], cells[(ch, path, n, "egalitarian")]
                # motion metrics over the runs in which every robot arrived (undefined otherwise)
                hd, ed = _completed(h), _completed(e)
                th, te = _est(hd, "travel_time_s"), _est(ed, "travel_time_s")
                lh, le = _est(hd, "travel_distance_m"), _est(ed, "travel_distance_m")
                fh, fe = _est(hd, "travel_efficiency"), _est(ed, "travel_efficiency")
                front = sum(1 for r in h if (f := r.get("leader_front_s")) is not None
                            and not math.isnan(f) and f <= 300.0)
                gain = f"{100 * (fh.mean / fe.mean - 1):+.0f} %" if fh.n and fe.n else "—"
                out.append(f"| {ch} | {path} | {n} | {len(h)} / {len(e)} | {len(hd)} / {len(ed)} "
                           f"| {front}/{len(h)} | {th.fmt(0)} | {te.fmt(0)} | {diff_ci(te, th).fmt(0)} "
                           f"| {diff_ci(le, lh).fmt(0)} | {fh.fmt(3)} | {fe.fmt(3)} | {gain} "
                           f"| {max((r['member_loss'] for r in h), default=0)} / "
                           f"{max((r['member_loss'] for r in e), default=0)} |")
    return "\n".join(out)


def _span(values: list[tuple[float, bool]], digits: int, unit: str = "") -> str:
    """``lo to hi | clear/cells`` of (cell mean, CI clear of zero) pairs."""
    if not values:
        return "— | —"
    means = [v for v, _ in values]
    clear = sum(1 for _, c in values if c)
    return f"{min(means):+.{digits}f}{unit} to {max(means):+.{digits}f}{unit} | {clear}/{len(values)}"


def _ended(h: list[Row], e: list[Row], pred: Callable[[Row], bool]) -> str:
    return f"{_count(h, pred)}/{len(h)} / {_count(e, pred)}/{len(e)}"


def fig9_claims(rows: list[Row]) -> str:
    """Fig. 9's claims by channel and N, over the three paths: the range of the cells' T saved, L saved
    (egalitarian minus hierarchical) and E_ff gain (hierarchical over egalitarian - 1), each over the
    runs in which every robot arrived, with the number of cells whose 95 % CI is clear of zero; and how
    the runs ended (every robot arrived, ``run.max_time_s`` reached, members lost)."""
    out = ["| channel | N | paths | T saved (s) | clear | L saved (m) | clear | E_ff gain | clear "
           "| all arrived h / e | time limit h / e | member loss h / e (runs) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    cells = _cells(rows, _n, lambda r: _p(r, "leader.strategy"))
    for ch in CHANNELS:
        for n in sorted({k[1] for k in cells if k[0] == ch}):
            h, e = cells[(ch, n, "hierarchical")], cells[(ch, n, "egalitarian")]
            saved: dict[str, list[tuple[float, bool]]] = defaultdict(list)
            for path in PATHS:
                hd, ed = _completed(h, path), _completed(e, path)
                if not hd or not ed:
                    continue
                for metric in ("travel_time_s", "travel_distance_m"):
                    d = diff_ci(_est(ed, metric), _est(hd, metric))
                    saved[metric].append((d.mean, abs(d.mean) > d.ci))
                rel, ci = _ratio_ci(_est(hd, "travel_efficiency"), _est(ed, "travel_efficiency"))
                saved["gain"].append((100 * rel, abs(rel) > ci))
            lost = " / ".join(str(_count(c, lambda r: r["member_loss"] > 0)) for c in (h, e))
            out.append(f"| {ch} | {n} | {len(saved['gain'])} | {_span(saved['travel_time_s'], 0)} "
                       f"| {_span(saved['travel_distance_m'], 0)} | {_span(saved['gain'], 0, ' %')} "
                       f"| {_ended(h, e, lambda r: r['arrived_fraction'] == 1.0)} "
                       f"| {_ended(h, e, lambda r: bool(r['timed_out']))} | {lost} |")
    return "\n".join(out)


def _failure(r: Row) -> str:
    faults = _p(r, "faults.failures", [])
    return "; ".join(f"robot{'s' if len(f['robots']) > 1 else ''} {', '.join(map(str, f['robots']))} "
                     f"at {f['at_s']:.0f} s" for f in faults) or "none"


def fig12(rows: list[Row]) -> str:
    """Fig. 12: a robot's failure against the same runs without one."""
    out = ["| channel | failure | runs | T (s) | connected fraction (min) | member loss (max) | ever split "
           "| all live arrived |", "|---|---|---|---|---|---|---|---|"]
    cells = _cells(rows, _failure)
    for ch in CHANNELS:
        for failure in sorted({k[1] for k in cells if k[0] == ch}, key=lambda f: (f != "none", f)):
            c = cells[(ch, failure)]
            out.append(f"| {ch} | {failure} | {len(c)} | {_est(c, 'travel_time_s').fmt(0)} "
                       f"| {min(r['connected_fraction'] for r in c):.4f} "
                       f"| {max(r['member_loss'] for r in c)} | {_count(c, lambda r: r['ever_split'])} "
                       f"| {_count(c, lambda r: r['arrived_fraction'] == 1.0)} |")
    return "\n".join(out)


def fig10b(rows: list[Row]) -> str:
    out = ["| channel | D (m) | N | runs | E_oa walker | E_oa whole swarm | runs with E_oa | inside (max) "
           "| member loss (max) | all arrived |", "|---|---|---|---|---|---|---|---|---|---|"]
    cells = _cells(rows, lambda r: float(_p(r, "obstacles.detection_range_m")), _n)
    for ch, d, n in sorted(cells, key=lambda k: (CHANNELS.index(k[0]), k[1], k[2])):
        c = cells[(ch, d, n)]
        with_eoa = _count(c, lambda r: r.get("obstacle_efficiency") is not None
                          and not math.isnan(r["obstacle_efficiency"]))
        out.append(f"| {ch} | {d:.0f} | {n} | {len(c)} | {_est(c, 'obstacle_efficiency').fmt(3)} "
                   f"| {_est(c, 'obstacle_efficiency_swarm').fmt(3)} | {with_eoa} "
                   f"| {max((r['robots_inside_obstacle'] for r in c), default=0)} "
                   f"| {max((r['member_loss'] for r in c), default=0)} "
                   f"| {_count(c, lambda r: r['arrived_fraction'] == 1.0)}/{len(c)} |")
    return "\n".join(out)


def fig13a(rows: list[Row]) -> str:
    out = ["| channel | N | runs a / f | S_ta adaptive | S_ta fixed | S_ta bypass adaptive "
           "| S_ta bypass fixed | E_oa walker adaptive | E_oa walker fixed | member loss (max) |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    cells = _cells(rows, _n, _adaptive)
    for ch in CHANNELS:
        for n in sorted({k[1] for k in cells if k[0] == ch}):
            a, f = cells[(ch, n, True)], cells[(ch, n, False)]
            out.append(f"| {ch} | {n} | {len(a)} / {len(f)} | {_est(a, 'topology_stability').fmt(4)} "
                       f"| {_est(f, 'topology_stability').fmt(4)} "
                       f"| {_est(a, 'topology_stability_bypass').fmt(4)} "
                       f"| {_est(f, 'topology_stability_bypass').fmt(4)} "
                       f"| {_est(a, 'obstacle_efficiency').fmt(3)} | {_est(f, 'obstacle_efficiency').fmt(3)} "
                       f"| {max((r['member_loss'] for r in a + f), default=0)} |")
    return "\n".join(out)


TABLES = (("fig8", fig8), ("fig5", fig5), ("fig13b", fig13b), ("fig11", fig11), ("fig9", fig9),
          ("fig9", fig9_claims), ("fig10b", fig10b), ("fig12", fig12), ("fig13a", fig13a))


def main(argv: list[str] | None = None) -> int:
    return table_main(argv, __doc__ or "", "fidelity", TABLES)


if __name__ == "__main__":
    raise SystemExit(main())
