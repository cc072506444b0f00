"""Benchmark: sweep throughput (runs per minute) on a local Dask cluster against the same runs in series.

The runs: paper Fig. 8's leaderless line with N = 10 (``scenarios/paper/fig8_line_n10.toml``, ~1 s each)
under Bernoulli loss p = 0, 0.1, 0.2, 0.3 with seeds 1..M/4 — M = 8 by default. Both sides write every
result to an SQLite store, as ``netswarm sweep`` does:

* serial: :func:`run_one` for each run, one after another, in this process;
* cluster: :func:`execute` on a local cluster of ``--workers`` single-threaded processes (default 2). The
  cluster is started and each worker has imported netswarm before the clock starts (a long sweep pays
  this once); the start-up time and the rate including it are printed too.

Target (issue #6): on 2 cores the cluster reaches at least 1.7x the serial rate. Other load on the
machine lowers the ratio, so the load average is printed before and after. Run:
``python analysis/bench_sweep.py [--runs M] [--workers W]``. Prints numbers; asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from netswarm.experiments.store import Store
from netswarm.experiments.sweep import (
    RunSpec,
    connect,
    execute,
    expand,
    parse_sweep,
    run_one,
    runs_per_minute,
)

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


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=8, help="number of runs (default 8)")
    ap.add_argument("--workers", type=int, default=2, help="local cluster workers (default 2)")
    args = ap.parse_args()
    runs = specs(args.runs)
    print(f"{len(runs)} runs of fig8_line_n10 (N = 10, 10 km line), loss p in {LOSS}")
    print(f"before: {load()}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with Store(Path(tmp) / "serial.sqlite") as store:
            walls = []
            for spec in runs:
                rec = run_one(spec)
                walls.append(rec["wall_time_s"])
                store.put_result(spec, rec)
        serial_s = time.perf_counter() - t0
        serial_rate = runs_per_minute(len(runs), serial_s)
        print(f"serial   {serial_s:7.2f} s   {serial_rate:6.1f} runs/min   "
              f"(run wall {min(walls):.2f}-{max(walls):.2f} s)", flush=True)

        t0 = time.perf_counter()
        with connect(n_workers=args.workers) as client:
            client.run(_warm)
            startup_s = time.perf_counter() - t0
            with Store(Path(tmp) / "cluster.sqlite") as store:
                t1 = time.perf_counter()
                report = execute(runs, store, client=client)
                cluster_s = time.perf_counter() - t1
        assert report.finished == len(runs), report
        cold_s = startup_s + cluster_s
        cluster_rate = runs_per_minute(len(runs), cluster_s)
        print(f"cluster  {cluster_s:7.2f} s   {cluster_rate:6.1f} runs/min   on {args.workers} workers "
              f"(start-up {startup_s:.2f} s; with it {runs_per_minute(len(runs), cold_s):.1f} runs/min)")
    print(f"after:  {load()}")
    print(f"cluster / serial: {cluster_rate / serial_rate:.2f}x (target >= 1.7x on 2 cores); "
          f"with start-up {serial_s / cold_s:.2f}x")


if __name__ == "__main__":
    main()
