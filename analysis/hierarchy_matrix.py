"""Fig. 9 matrix: hierarchical vs egalitarian on line / sine / circle x N = 5, 10, 20, 30 x seeds.

Usage: ``python analysis/hierarchy_matrix.py [OVERRIDES_JSON] [--seeds 1 2] [--jsonl FILE]`` prints one
line per run, then a markdown table of per-point means and the hierarchical saving, e.g.
``python analysis/hierarchy_matrix.py '{"radio.loss": [{"kind": "bernoulli", "p": 0.1}]}'``.
The scenarios are ``scenarios/paper/fig9_*`` (leader at the front) with the overrides applied; the
centre-leader comparison of docs/hierarchy-results.md is ``'{"leader.choice": "centre"}'``. Runs two at a
time (one per core). The committed Fig. 9 numbers come from ``scenarios/paper/sweep_fig9.toml`` instead.
"""

from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from netswarm.config import load_scenario
from netswarm.sim import run

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios" / "paper"
KINDS = ("line", "sine", "circle")
SIZES = (5, 10, 20, 30)
STRATEGIES = ("hierarchical", "egalitarian")
FIELDS = ("travel_time_s", "travel_distance_m", "travel_efficiency", "travel_variance_index",
          "member_loss", "arrived_fraction", "connected_fraction", "hop_correct_fraction",
          "hop_settle_s", "lost_leader_max", "hop_phantom_steps", "timed_out")


def one(job: tuple[str, int, str, dict[str, Any], int]) -> dict[str, Any]:
    kind, n, strategy, extra, seed = job
    sc = load_scenario(SCENARIOS / f"fig9_{kind}_{strategy}_n{n}.toml").with_overrides(extra)
    res = run(sc, seed=seed)
    m = res.metrics.as_dict()
    return {"kind": kind, "n": n, "strategy": strategy, "seed": seed, "wall_s": res.wall_time_s,
            **{k: m[k] for k in FIELDS}}


def _fmt(row: dict[str, Any]) -> str:
    return (f"{row['kind']:6s} N={row['n']:2d} {row['strategy']:12s} s={row['seed']} "
            f"T={row['travel_time_s']:7.0f} L={row['travel_distance_m']:6.0f} "
            f"eff={row['travel_efficiency']:.3f} var={row['travel_variance_index']:.4f} "
            f"loss={row['member_loss']} arr={row['arrived_fraction']:.2f} "
            f"conn={row['connected_fraction']:.3f} hop_ok={row['hop_correct_fraction']:.3f} "
            f"settle={row['hop_settle_s']:.1f} lost={row['lost_leader_max']} "
            f"phantom={row['hop_phantom_steps']} wall={row['wall_s']:.1f}s")


def _mean(rows: list[dict[str, Any]], key: str) -> float:
    vals = [float(r[key]) for r in rows if not math.isnan(float(r[key]))]
    return sum(vals) / len(vals) if vals else math.nan


def summary(rows: list[dict[str, Any]]) -> str:
    """Markdown: per (path, N) the two strategies' means and hierarchical minus egalitarian."""
    groups: dict[tuple[str, int, str], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[(r["kind"], r["n"], r["strategy"])].append(r)
    out = ["| path | N | runs arrived h/e | T hier (s) | T egal (s) | saved (s) | L hier (m) | L egal (m) | "
           "saved (m) | E_ff hier | E_ff egal | L_var hier | L_var egal | member loss (max) | hop ok |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for kind in KINDS:
        for n in SIZES:
            h, e = groups.get((kind, n, "hierarchical")), groups.get((kind, n, "egalitarian"))
            if not h or not e:
                continue
            th, te = _mean(h, "travel_time_s"), _mean(e, "travel_time_s")
            lh, le = _mean(h, "travel_distance_m"), _mean(e, "travel_distance_m")
            loss = max(int(r["member_loss"]) for r in h + e)
            # T is the mean over runs in which every robot arrived (a timed-out run has no travel time);
            # L, E_ff and L_var are over all runs, measured to the end of each.
            done_h = sum(1 for r in h if not r["timed_out"])
            done_e = sum(1 for r in e if not r["timed_out"])
            out.append(f"| {kind} | {n} | {done_h}/{len(h)} {done_e}/{len(e)} | {th:.0f} | {te:.0f} | "
                       f"{te - th:.0f} | {lh:.0f} | {le:.0f} | "
                       f"{le - lh:.0f} | {_mean(h, 'travel_efficiency'):.3f} | "
                       f"{_mean(e, 'travel_efficiency'):.3f} | {_mean(h, 'travel_variance_index'):.4f} | "
                       f"{_mean(e, 'travel_variance_index'):.4f} | {loss} | "
                       f"{_mean(h, 'hop_correct_fraction'):.3f} |")
    return "\n".join(out)


def rule_summary(robust: list[dict[str, Any]], paper: list[dict[str, Any]]) -> str:
    """Markdown: hierarchical runs under the robust and the paper hop rule, side by side."""
    out = ["| path | N | T robust (s) | T paper (s) | L robust (m) | L paper (m) | hop ok robust | "
           "hop ok paper | lost / phantom (paper) | member loss |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for kind in KINDS:
        for n in SIZES:
            r = [x for x in robust if (x["kind"], x["n"], x["strategy"]) == (kind, n, "hierarchical")]
            p = [x for x in paper if (x["kind"], x["n"], x["strategy"]) == (kind, n, "hierarchical")]
            if not r or not p:
                continue
            lost = max(int(x["lost_leader_max"]) for x in p)
            phantom = max(int(x["hop_phantom_steps"]) for x in p)
            out.append(f"| {kind} | {n} | {_mean(r, 'travel_time_s'):.0f} | "
                       f"{_mean(p, 'travel_time_s'):.0f} | "
                       f"{_mean(r, 'travel_distance_m'):.0f} | {_mean(p, 'travel_distance_m'):.0f} | "
                       f"{_mean(r, 'hop_correct_fraction'):.4f} | {_mean(p, 'hop_correct_fraction'):.4f} | "
                       f"{lost} / {phantom} | {max(int(x['member_loss']) for x in r + p)} |")
    return "\n".join(out)


def _read(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("overrides", nargs="?", default="{}")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--jsonl", type=Path, default=None, help="also append every run's record here")
    ap.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    ap.add_argument("--strategies", nargs="+", default=list(STRATEGIES), choices=STRATEGIES)
    ap.add_argument("--summary-only", type=Path, nargs="+", default=None, metavar="JSONL",
                    help="print the table for the records in JSONL (one or more files) and exit")
    ap.add_argument("--compare-rules", type=Path, nargs=2, default=None, metavar=("ROBUST", "PAPER"),
                    help="print hierarchical runs of two JSONL files (robust, paper hop rule) and exit")
    args = ap.parse_args()
    if args.summary_only is not None:
        print(summary([row for f in args.summary_only for row in _read(f)]))
        return
    if args.compare_rules is not None:
        print(rule_summary(_read(args.compare_rules[0]), _read(args.compare_rules[1])))
        return
    extra = json.loads(args.overrides)
    # Longest runs first, so the two workers finish together.
    strategies = [s for s in reversed(STRATEGIES) if s in args.strategies]
    jobs = [(k, n, s, extra, seed) for n in reversed(SIZES) for s in strategies for k in args.kinds
            for seed in args.seeds]
    rows = []
    with ProcessPoolExecutor(2) as ex:
        for row in ex.map(one, jobs):
            rows.append(row)
            print(_fmt(row), flush=True)
            if args.jsonl is not None:
                with args.jsonl.open("a", encoding="utf-8") as fh:
                    fh.write(json.dumps(row) + "\n")
    print(summary(rows))


if __name__ == "__main__":
    main()
