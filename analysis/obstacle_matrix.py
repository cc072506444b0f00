"""Obstacle acceptance matrix (issue #5): a 600 m circular obstacle on the 10 km line, N = 5 ... 30.

Usage: ``python analysis/obstacle_matrix.py [--seeds 1 2] [--strategy leaderless] [--loss 0.1]
[--detection 260]`` prints one line per run, then a markdown table (mean over seeds of E_oa, travel time,
election convergence and return times; the worst seed for member loss, robots inside, arrival). Runs two
at a time (one per core).
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from netswarm.config import parse_scenario
from netswarm.metrics import RunMetrics
from netswarm.sim import run

SIZES = (5, 10, 20, 30)


def scenario(n: int, strategy: str, loss: float, detection_m: float) -> dict[str, Any]:
    data: dict[str, Any] = {
        "name": f"obstacle_n{n}", "swarm": {"n_robots": n}, "path": {"kind": "line"},
        "leader": {"strategy": strategy},
        "obstacles": {"detection_range_m": detection_m,
                      "shapes": [{"kind": "cylinder", "centre": [5000.0, 0.0, 0.0], "radius_m": 300.0}]},
    }
    if loss > 0.0:
        data["radio"] = {"loss": [{"kind": "bernoulli", "p": loss}],
                         "latency": {"kind": "constant", "delay_s": 0.05}}
    return data


def one(job: tuple[int, str, float, float, int]) -> tuple[int, int, RunMetrics]:
    n, strategy, loss, detection_m, seed = job
    return n, seed, run(parse_scenario(scenario(n, strategy, loss, detection_m)), seed=seed).metrics


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--strategy", default="leaderless")
    ap.add_argument("--loss", type=float, default=0.0)
    ap.add_argument("--detection", type=float, default=260.0)
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    args = ap.parse_args()
    jobs = [(n, args.strategy, args.loss, args.detection, s) for n in args.sizes for s in args.seeds]
    results: dict[int, list[RunMetrics]] = {}
    with ProcessPoolExecutor(2) as ex:
        for n, seed, m in ex.map(one, jobs):
            print(f"N={n:2d} s={seed} T={m.travel_time_s:6.0f} Eoa={m.obstacle_efficiency:.3f} "
                  f"inside={m.robots_inside_obstacle} clear={m.obstacle_clearance_min_m:.0f} "
                  f"loss={m.member_loss} arr={m.arrived_fraction:.2f} claims={m.election_claims} "
                  f"leaders={m.election_competing_max} conv={m.election_converge_s:.1f} "
                  f"ret={m.election_return_s:.1f} timeout={m.timed_out}", flush=True)
            results.setdefault(n, []).append(m)
    print()
    print("| N | E_oa | travel time (s) | member loss (max) | robots inside (max) | arrived (min) "
          "| claims | competing leaders (max) | election converge (s) | return to leaderless (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n in args.sizes:
        ms = results[n]

        def mean(f: str, ms: list[RunMetrics] = ms) -> float:
            return float(np.nanmean([getattr(m, f) for m in ms]))

        print(f"| {n} | {mean('obstacle_efficiency'):.3f} | {mean('travel_time_s'):.0f} | "
              f"{max(m.member_loss for m in ms)} | {max(m.robots_inside_obstacle for m in ms)} | "
              f"{min(m.arrived_fraction for m in ms):.2f} | {mean('election_claims'):.1f} | "
              f"{max(m.election_competing_max for m in ms)} | {mean('election_converge_s'):.1f} | "
              f"{mean('election_return_s'):.1f} |")


if __name__ == "__main__":
    main()
