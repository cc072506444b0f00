"""Leaderless acceptance matrix: line / sine / circle x N = 5, 10, 20, 30 x seeds, one network setting.

Usage: ``python analysis/core_matrix.py [OVERRIDES_JSON] [--seeds 1 2]`` prints one line per run, e.g.
``python analysis/core_matrix.py '{"radio.loss": [{"kind": "bernoulli", "p": 0.1}],
"radio.latency": {"kind": "constant", "delay_s": 0.05}}'``. Runs two at a time (one per core).
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from netswarm.config import parse_scenario
from netswarm.sim import run


def one(job: tuple[str, int, dict[str, Any], int]) -> str:
    kind, n, extra, seed = job
    sc = parse_scenario({"swarm": {"n_robots": n}, "path": {"kind": kind}}).with_overrides(extra)
    m = run(sc, seed=seed).metrics
    return (f"{kind:6s} N={n:2d} s={seed} T={m.travel_time_s:6.0f} eff={m.travel_efficiency:.3f} "
            f"var={m.travel_variance_index:.4f} conn={m.connected_fraction:.3f} loss={m.member_loss} "
            f"arr={m.arrived_fraction:.2f} sta={m.topology_stability:.3f} "
            f"dev={m.neighbour_deviation_mean_m:.0f} close={m.closest_approach_m:.0f} "
            f"pdr={m.packet_delivery_ratio:.3f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("overrides", nargs="?", default="{}")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    extra = json.loads(args.overrides)
    jobs = [(k, n, extra, s) for k in ("line", "sine", "circle") for n in (5, 10, 20, 30) for s in args.seeds]
    with ProcessPoolExecutor(2) as ex:
        for line in ex.map(one, jobs):
            print(line, flush=True)


if __name__ == "__main__":
    main()
