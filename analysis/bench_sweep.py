"""Benchmark: sweep throughput (runs per minute) on a local Dask cluster against the same runs in series.

The runs: paper Fig. 8's leaderless line with N = 10 (``scenarios/paper/fig8_line_n10.toml``, ~1 s each)
under Bernoulli loss p = 0, 0.1, 0.2, 0.3 with seeds 1..M/4 — M = 8 by default. Both sides write every
result to an SQLite store, as ``netswarm sweep`` does:

* serial: :func:`run_one` for each run, one after another, in this process;
* cluster: :func:`execute` on a local cluster of ``--workers`` single-threaded processes (default 2). The
  cluster is started and each worker has imported netswarm before the clock starts (a long sweep pays
  this once); the start-up time and the ratio including it are printed too.

The two alternate for ``--rounds`` rounds (default 2) and the best time of each side is compared, so a
burst of other load on the machine penalises neither side alone.

Target (issue #6): on 2 cores the cluster reaches at least 1.7x the serial rate. Other load on the
machine lowers the ratio, so the load average is printed before and after. Run:
``python analysis/bench_sweep.py [--runs M] [--workers W] [--rounds K]``. Prints numbers; asserts nothing.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

from distributed import Client

from netswarm.experiments.runner import connect, execute, run_one, runs_per_minute
from netswarm.experiments.store import Store
from netswarm.experiments.sweep import RunSpec, expand, parse_sweep

ROOT = Path(__file__).resolve().parent.parent
LOSS = [0.0, 0.1, 0.2, 0.3]


def specs(m: int) -> list[RunSpec]:
    seeds = max(1, -(-m // len(LOSS)))
    loss = [[{"kind": "bernoulli", "p": p}] if p else [] for p in LOSS]
    sweep = parse_sweep({"name": "bench_sweep", "base": "scenarios/paper/fig8_line_n10.toml",
                         "seeds": seeds, "grid": {"radio.loss": loss}}, base_dir=ROOT)
    return expand(sweep)[:m]


def _warm() -> None:
    import netswarm.sim  # noqa: F401  (the import a worker pays once, before its first run)


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


def serial(runs: list[RunSpec], path: Path) -> tuple[float, list[float]]:
    """Wall seconds for the runs one after another in this process, and each run's own wall time."""
    t0 = time.perf_counter()
    walls = []
    with Store(path) as store:
        for spec in runs:
            rec = run_one(spec)
            walls.append(rec["wall_time_s"])
            store.put_result(spec, rec)
    return time.perf_counter() - t0, walls


def on_cluster(runs: list[RunSpec], client: Client, path: Path) -> tuple[float, list[float]]:
    """Wall seconds for the runs on the cluster (written to a fresh store), and each run's wall time."""
    with Store(path) as store:
        t0 = time.perf_counter()
        report = execute(runs, store, client=client)
        wall = time.perf_counter() - t0
        assert report.finished == len(runs), report
        return wall, [r["wall_time_s"] for r in store.rows()]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=8, help="number of runs (default 8)")
    ap.add_argument("--workers", type=int, default=2, help="local cluster workers (default 2)")
    ap.add_argument("--rounds", type=int, default=2,
                    help="alternate serial and cluster this many times; the best of each is compared "
                         "(default 2)")
    args = ap.parse_args()
    runs = specs(args.runs)
    m = len(runs)
    print(f"{m} runs of fig8_line_n10 (N = 10, 10 km line), loss p in {LOSS}; {args.rounds} rounds")
    print(f"before: {load()}", flush=True)
    best_serial = best_cluster = math.inf
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with connect(n_workers=args.workers) as client:
            client.run(_warm)
            startup_s = time.perf_counter() - t0
            print(f"cluster start-up {startup_s:.2f} s ({args.workers} workers)", flush=True)
            # Alternating the two sides spreads any change in the machine's other load over both.
            for k in range(args.rounds):
                s_wall, s_runs = serial(runs, Path(tmp) / f"serial{k}.sqlite")
                c_wall, c_runs = on_cluster(runs, client, Path(tmp) / f"cluster{k}.sqlite")
                best_serial, best_cluster = min(best_serial, s_wall), min(best_cluster, c_wall)
                # A run's own wall time is the same on both sides unless the workers compete for the
                # cores (with each other or with other load): that is what holds the ratio below W.
                print(f"round {k + 1}: serial {s_wall:6.2f} s = {runs_per_minute(m, s_wall):5.1f} runs/min "
                      f"(mean run {sum(s_runs) / m:.2f} s) | cluster {c_wall:6.2f} s = "
                      f"{runs_per_minute(m, c_wall):5.1f} runs/min (mean run {sum(c_runs) / m:.2f} s) | "
                      f"{s_wall / c_wall:.2f}x | {load()}", flush=True)
                # How close the cluster came to W runs at a time of the runs' own length: what Dask and
                # the store cost, apart from the cores being shared.
                ideal_s = sum(c_runs) / min(args.workers, m)
                print(f"         cluster efficiency {ideal_s / c_wall:.0%} of {args.workers} parallel runs",
                      flush=True)
    serial_rate, cluster_rate = runs_per_minute(m, best_serial), runs_per_minute(m, best_cluster)
    print(f"best: serial {serial_rate:.1f} runs/min, cluster {cluster_rate:.1f} runs/min on {args.workers} "
          f"workers: {cluster_rate / serial_rate:.2f}x (target >= 1.7x on 2 cores); counting the cluster's "
          f"start-up {best_serial / (best_cluster + startup_s):.2f}x")
    print(f"after: {load()}")


if __name__ == "__main__":
    main()
