"""Pure ALOHA through netswarm's collision channel, against Abramson's S = G exp(-2G) (issue #17).

    python analysis/aloha.py --out docs/figures        # ~1 min: 16 offered loads, 600 s each

Prints the table (G, S measured with its 95 % binomial interval, S expected, the difference) and draws
``aloha.png``. The experiment is :func:`netswarm.analysis.channel_checks.pure_aloha`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from netswarm.analysis.channel_checks import aloha_throughput, pure_aloha
from netswarm.analysis.plotting import pyplot, save

LOADS = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    ap.add_argument("--duration", type=float, default=600.0, help="simulated seconds per offered load")
    args = ap.parse_args()
    rows = [pure_aloha(g, duration_s=args.duration) for g in LOADS]
    print("| G | S measured (95 % CI) | S = G exp(-2G) | difference |")
    print("|---|---|---|---|")
    for r in rows:
        ci = 1.96 * r.standard_error
        print(f"| {r.offered_load:.2f} | {r.throughput:.4f} ± {ci:.4f} | {r.expected:.4f} | "
              f"{100 * (r.throughput / r.expected - 1):+.2f} % |")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    g = np.linspace(0.0, 2.05, 200)
    ax.plot(g, [aloha_throughput(x) for x in g], color="0.3", lw=1.2, label="S = G exp(-2G) (Abramson)")
    ax.errorbar([r.offered_load for r in rows], [r.throughput for r in rows],
                yerr=[1.96 * r.standard_error for r in rows], fmt="o", ms=4, capsize=3, color="tab:red",
                label="netswarm, radio.phy = protocol (40 Poisson senders, T = 10 ms)")
    ax.set_xlabel("offered load G (packets per airtime)")
    ax.set_ylabel("throughput S")
    ax.set_ylim(0.0, 0.22)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    print(save(fig, args.out, "aloha.png"))


if __name__ == "__main__":
    main()
