"""Benchmark: simulated seconds, wall seconds, real-time factor and events processed, logging off.

Cases (issue #2's targets on a 2-core machine):
  paper   N = 30, 10 km line, perfect network                  target >= 1000x real time
  large   N = 1000 on a lattice at Rd, 10 % loss, 600 sim s    target >= 50x real time
  scaling N = 100 ... 3000, 10 % loss, 60 sim s each           wall per sim second ~ N^1.15 or better

Run: ``python analysis/bench.py [--quick]``. Prints numbers; asserts nothing.
"""

from __future__ import annotations

import argparse
import math
import time

from netswarm.config import Scenario, parse_scenario
from netswarm.sim import run


def paper_case() -> Scenario:
    return parse_scenario({"name": "bench_paper", "swarm": {"n_robots": 30}, "path": {"kind": "line"}})


def large_case(n: int, sim_s: float) -> Scenario:
    return parse_scenario({
        "name": f"bench_n{n}",
        "swarm": {"n_robots": n, "deployment": "lattice"},
        "path": {"kind": "line", "length_m": 50_000.0},
        "radio": {"loss": [{"kind": "bernoulli", "p": 0.1}]},
        "run": {"max_time_s": sim_s, "init_min_s": 1.0},
    })


def measure(sc: Scenario, seed: int = 1) -> tuple[float, float, int]:
    t0 = time.perf_counter()
    r = run(sc, seed)
    wall = time.perf_counter() - t0
    return r.metrics.sim_time_s, wall, r.events_processed


def row(label: str, sim_s: float, wall_s: float, events: int) -> None:
    print(f"{label:<34s} sim {sim_s:8.1f} s   wall {wall_s:7.2f} s   "
          f"RTF {sim_s / wall_s:8.0f}x   events {events:>10,d}   ({events / wall_s:,.0f} ev/s)", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="skip the N = 3000 point and shorten the large case")
    args = ap.parse_args()
    row("paper  N=30 line perfect", *measure(paper_case()))
    row("large  N=1000 10% loss", *measure(large_case(1000, 120.0 if args.quick else 600.0)))
    sizes = [100, 300, 1000] if args.quick else [100, 300, 1000, 3000]
    per_s: dict[int, float] = {}
    for n in sizes:
        sim_s, wall_s, ev = measure(large_case(n, 60.0))
        per_s[n] = wall_s / sim_s
        row(f"scale  N={n} 10% loss", sim_s, wall_s, ev)
    lo, hi = sizes[0], sizes[-1]
    exponent = math.log(per_s[hi] / per_s[lo]) / math.log(hi / lo)
    print(f"wall-per-sim-second exponent between N={lo} and N={hi}: {exponent:.2f} (target <= 1.15)")


if __name__ == "__main__":
    main()
