"""Pure ALOHA and non-persistent CSMA through netswarm's collision channel, against Abramson's
S = G exp(-2G) and Kleinrock-Tobagi's S = G exp(-aG) / (G (1 + 2a) + exp(-aG)) (issue #17).

    python analysis/aloha.py --out docs/figures        # ~1 min: 15 + 8 loads, 600 s each

Prints the table (G, S measured with its 95 % binomial interval, S expected, the difference) and draws
``aloha.png``. The experiment is :func:`netswarm.analysis.channel_checks.pure_aloha`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from netswarm.analysis.channel_checks import aloha_throughput, csma_throughput, nonpersistent_csma, pure_aloha
from netswarm.analysis.plotting import pyplot, save

LOADS = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0)
CSMA_NEW_LOADS = (0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.8, 0.85)  # below the channel's capacity: a steady state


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
    csma = [nonpersistent_csma(g, duration_s=args.duration) for g in CSMA_NEW_LOADS]
    print()
    print("| new load | G (attempts) | S measured (95 % CI) | Kleinrock-Tobagi, a = 0.01 | difference |")
    print("|---|---|---|---|---|")
    for g_new, r in zip(CSMA_NEW_LOADS, csma, strict=True):
        ci = 1.96 * r.standard_error
        print(f"| {g_new:.2f} | {r.offered_load:.3f} | {r.throughput:.4f} ± {ci:.4f} | {r.expected:.4f} | "
              f"{100 * (r.throughput / r.expected - 1):+.2f} % |")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    g = np.logspace(-1.5, 1.0, 300)
    ax.plot(g, [aloha_throughput(x) for x in g], color="0.3", lw=1.2, label="S = G exp(-2G) (Abramson)")
    ax.plot(g, [csma_throughput(x, 0.01) for x in g], color="0.3", lw=1.2, ls="--",
            label="non-persistent CSMA, a = 0.01 (Kleinrock-Tobagi)")
    ax.errorbar([r.offered_load for r in csma], [r.throughput for r in csma],
                yerr=[1.96 * r.standard_error for r in csma], fmt="s", ms=4, capsize=3, color="tab:blue",
                label="netswarm, carrier_sense (back-off 50 T)")
    ax.errorbar([r.offered_load for r in rows], [r.throughput for r in rows],
                yerr=[1.96 * r.standard_error for r in rows], fmt="o", ms=4, capsize=3, color="tab:red",
                label="netswarm, radio.phy = protocol (40 Poisson senders, T = 10 ms)")
    ax.set_xlabel("offered load G (attempts per airtime)")
    ax.set_ylabel("throughput S")
    ax.set_xscale("log")
    ax.set_ylim(0.0, 0.9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    print(save(fig, args.out, "aloha.png"))


if __name__ == "__main__":
    main()
