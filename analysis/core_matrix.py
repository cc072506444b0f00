"""Leaderless acceptance matrix: line / sine / circle x N = 5, 10, 20, 30 x seeds, one network setting.

Usage: ``python analysis/core_matrix.py [OVERRIDES_JSON] [--seeds 1 2]`` prints one line per run and then
the markdown table of ``docs/core-results.md`` (mean over seeds for travel time, E_ff, S_ta and PDR; the
worst seed for L_var, connected fraction, member loss and arrived fraction), e.g.
``python analysis/core_matrix.py '{"radio.loss": [{"kind": "bernoulli", "p": 0.1}],
"radio.latency": {"kind": "constant", "delay_s": 0.05}}'``. Runs two at a time (one per core).
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from netswarm.config import parse_scenario
from netswarm.metrics import RunMetrics
from netswarm.sim import run

KINDS = ("line", "sine", "circle")
SIZES = (5, 10, 20, 30)


def one(job: tuple[str, int, dict[str, Any], int]) -> tuple[str, int, int, RunMetrics]:
    kind, n, extra, seed = job
    sc = parse_scenario({"swarm": {"n_robots": n}, "path": {"kind": kind}}).with_overrides(extra)
    return kind, n, seed, run(sc, seed=seed).metrics


def line(kind: str, n: int, seed: int, m: RunMetrics) -> str:
    return (f"{kind:6s} N={n:2d} s={seed} T={m.travel_time_s:6.0f} eff={m.travel_efficiency:.3f} "
            f"var={m.travel_variance_index:.4f} conn={m.connected_fraction:.3f} loss={m.member_loss} "
            f"arr={m.arrived_fraction:.2f} sta={m.topology_stability:.3f} "
            f"dev={m.neighbour_deviation_mean_m:.0f} close={m.closest_approach_m:.0f} "
            f"pdr={m.packet_delivery_ratio:.3f}")


def table(results: dict[tuple[str, int], list[RunMetrics]]) -> str:
    rows = ["| path | N | travel time (s) | E_ff | L_var (min) | connected | member loss | arrived | S_ta "
            "| PDR |", "|---|---|---|---|---|---|---|---|---|---|"]
    for kind in KINDS:
        for n in SIZES:
            ms = results[(kind, n)]

            def mean(f: str, ms: list[RunMetrics] = ms) -> float:
                return float(np.mean([getattr(m, f) for m in ms]))

            rows.append(
                f"| {kind} | {n} | {mean('travel_time_s'):.0f} | {mean('travel_efficiency'):.3f} | "
                f"{min(m.travel_variance_index for m in ms):.4f} | "
                f"{min(m.connected_fraction for m in ms):.3f} | {max(m.member_loss for m in ms)} | "
                f"{min(m.arrived_fraction for m in ms):.2f} | {mean('topology_stability'):.3f} | "
                f"{mean('packet_delivery_ratio'):.3f} |")
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("overrides", nargs="?", default="{}")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    extra = json.loads(args.overrides)
    jobs = [(k, n, extra, s) for k in KINDS for n in SIZES for s in args.seeds]
    results: dict[tuple[str, int], list[RunMetrics]] = {}
    with ProcessPoolExecutor(2) as ex:
        for kind, n, seed, m in ex.map(one, jobs):
            print(line(kind, n, seed, m), flush=True)
            results.setdefault((kind, n), []).append(m)
    print()
    print(table(results))


if __name__ == "__main__":
    main()
