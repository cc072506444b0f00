"""Paper Fig. 12: a robot failure and the swarm healing, drawn from one recorded run
(:mod:`netswarm.analysis.failure`).

    python analysis/fig12_failure.py [--store out/figs/fig12.sqlite] [--out docs/figures]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from netswarm.analysis.failure import draw, healing_numbers, record, store_summary

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--store", type=Path, default=None, help="the Fig. 12 sweep's store, for the seed summary")
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    log, result = record(args.seed)
    path = draw(log, args.out, store_summary(args.store))
    print(f"wrote {path}")
    for k, v in healing_numbers(log).items():
        print(f"  {k}: {v:.2f}")
    m = result.metrics
    print(f"  member_loss {m.member_loss}, connected_fraction {m.connected_fraction:.4f}, "
          f"travel_time {m.travel_time_s:.0f} s, arrived {m.arrived_fraction:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
