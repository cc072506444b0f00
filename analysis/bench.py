"""Benchmark: simulated seconds, wall seconds, real-time factor, events and peak memory, per case.

Cases and targets (issue #16, on this project's 2-core machine, nothing else running):
  paper      N = 30, 10 km line, perfect network, logging off          >= 1000x real time
  n1000      N = 1000 on a lattice at Rd, 10 % loss, 600 sim s          >= 150x
  n1000_again the same run again in one process, the second timed (as a sweep's worker runs it)
  n1000_mcap the same with full MCAP logging (scene at 2 Hz)            >= 50x, file < 1 GiB
  n10k       N = 10,000, 10 % loss, 60 sim s                            >= 10x, peak <= 2 GiB
  n100k      N = 100,000, 10 % loss, 10 sim s                           runs, peak <= 8 GiB
  scale      N = 100 ... 30,000, 10 % loss, 30 sim s each               wall per sim second ~ N^1.1 or better

Each case runs in its own process, so its peak resident memory (``ru_maxrss``) is its own. The cases
up to N = 10,000 run ``--repeat`` times (default 3), each in a fresh process, and print the fastest run
and the median: this project's shared machines change speed by a third or more within minutes, and
the fastest of a few runs is what the code costs with nothing else on the host (as ``timeit``
reports), the median what a user should expect. Before each run the parent times a fixed workload that
is no part of netswarm (a bare SimPy loop: 1,000 processes with 1 s timeouts for 600 s, 600,000 events)
and the line gives it for the fastest run (``host``): 0.5-0.7 s when the host is quiet; the same loop
took up to three times as long in this machine's slow minutes, with no CPU time stolen that the guest
could see, so a line tells the code's cost only beside a quiet ``host``. Prints numbers; asserts
nothing. Run: ``python analysis/bench.py [--quick] [--repeat K] [--only CASE ...]``; ``--quick``
shortens the long cases and stops the scaling points at N = 3000 (the skipped cases say so).
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Generator
from pathlib import Path

import simpy

from netswarm.config import Scenario, parse_scenario
from netswarm.sim import run

SCALE_SIZES = (100, 300, 1000, 3000, 10_000, 30_000)
QUICK_SCALE_SIZES = (100, 300, 1000, 3000)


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


def one_case(case: str, quick: bool, out_dir: Path) -> dict[str, float]:
    """Run one case in this process; its numbers (the parent reads the peak memory)."""
    if case == "n1000_mcap":
        # The logged N = 1000 run is bench_logging.py's own large case (scene at 2 Hz): measured once, there.
        from bench_logging import one_case as logged_case

        logged = logged_case("large", out_dir, 2.0, quick)
        return {"sim_s": logged["sim_s"], "wall_s": logged["wall_s"], "events": logged["events"],
                "peak_bytes": logged["peak_bytes"], "file_bytes": float(logged["bytes"])}
    if case == "paper":
        sc = paper_case()
    elif case in ("n1000", "n1000_again"):
        sc = large_case(1000, 120.0 if quick else 600.0)
        if case == "n1000_again":
            # The same run a second time in the same process, as a sweep's worker makes every run after
            # its first: whatever a first run pays once (modules imported on first use, caches filled) is
            # paid by then, as the imports of numpy, scipy and networkx are paid before either is timed.
            run(sc, 1)
    elif case == "n10k":
        sc = large_case(10_000, 20.0 if quick else 60.0)
    elif case == "n100k":
        sc = large_case(100_000, 10.0)
    elif case.startswith("scale"):
        sc = large_case(int(case[len("scale"):]), 30.0)
    else:
        raise SystemExit(f"--case: unknown case {case!r}")
    t0 = time.perf_counter()
    r = run(sc, 1)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux reports KiB
    return {"sim_s": r.metrics.sim_time_s, "wall_s": wall, "events": r.events_processed,
            "peak_bytes": peak, "file_bytes": math.nan}


def host_check_s() -> float:
    """Seconds a bare SimPy loop takes (1,000 processes, 1 s timeouts, 600 s: 600,000 events): how
    fast the host runs Python now, whatever netswarm does."""
    def tick(env: simpy.Environment, phase_s: float) -> Generator[simpy.Event, None, None]:
        yield env.timeout(phase_s)
        while True:
            yield env.timeout(1.0)

    env = simpy.Environment()
    for i in range(1000):
        env.process(tick(env, i / 1000))
    t0 = time.perf_counter()
    env.run(until=600.0)
    return time.perf_counter() - t0


def child(case: str, quick: bool, out_dir: Path) -> dict[str, float]:
    cmd = [sys.executable, __file__, "--case", case, "--out", str(out_dir)] + (["--quick"] if quick else [])
    host_s = host_check_s()
    result: dict[str, float] = json.loads(subprocess.run(cmd, check=True, capture_output=True,
                                                         text=True).stdout)
    result["host_s"] = host_s
    return result


def row(label: str, runs: list[dict[str, float]], target: str) -> None:
    """One line for a case: its fastest run, and the median wall time and RTF when it ran more than once
    (every run simulates the same, so only the wall time differs; peak memory is the largest)."""
    r = min(runs, key=lambda x: x["wall_s"])
    rtf = r["sim_s"] / r["wall_s"]
    extra = "" if math.isnan(r["file_bytes"]) else f"   file {r['file_bytes'] / 2**20:7.1f} MiB"
    peak = max(x["peak_bytes"] for x in runs)
    spread = ""
    if len(runs) > 1:
        med = statistics.median(x["wall_s"] for x in runs)
        spread = f"   median of {len(runs)}: {med:6.2f} s {r['sim_s'] / med:7.1f}x"
    print(f"{label:<28s} sim {r['sim_s']:7.1f} s   wall {r['wall_s']:7.2f} s   RTF {rtf:7.1f}x   "
          f"events {int(r['events']):>10,d}   peak {peak / 2**20:7.0f} MiB{extra}   "
          f"(target {target})   host {r['host_s']:4.2f} s{spread}", flush=True)


CASES = {
    "paper": ("paper  N=30 line perfect", ">= 1000x"),
    "n1000": ("N=1000 10% loss", ">= 150x"),
    "n1000_again": ("N=1000 10% loss, 2nd run", ">= 150x; a worker's 2nd run"),
    "n1000_mcap": ("N=1000 10% loss, MCAP", ">= 50x, file < 1 GiB"),
    "n10k": ("N=10,000 10% loss", ">= 10x, peak <= 2 GiB"),
    "n100k": ("N=100,000 10% loss", "runs 10 s, peak <= 8 GiB"),
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true",
                    help="N = 1000 for 120 sim s, N = 10,000 for 20; no N = 100,000; scaling to N = 3000")
    ap.add_argument("--repeat", type=int, default=3, metavar="K",
                    help="runs of each case up to N = 10,000 (fastest and median printed; default 3)")
    ap.add_argument("--only", nargs="+", choices=[*CASES, "scale"], help="run only these cases")
    ap.add_argument("--case", help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:  # child process: one case, result as JSON on stdout
        print(json.dumps(one_case(args.case, args.quick, args.out)))
        return
    if args.repeat < 1:
        ap.error(f"--repeat: must be at least 1, got {args.repeat}")
    wanted = set(args.only or [*CASES, "scale"])
    with tempfile.TemporaryDirectory() as tmp:
        for case, (label, target) in CASES.items():
            if case not in wanted:
                continue
            if case == "n100k" and args.quick:
                print(f"{label:<28s} skipped (--quick)")
                continue
            k = 1 if case == "n100k" else args.repeat
            row(label, [child(case, args.quick, Path(tmp)) for _ in range(k)], target)
        if "scale" in wanted:
            sizes = QUICK_SCALE_SIZES if args.quick else SCALE_SIZES
            per_s: dict[int, float] = {}
            for n in sizes:
                r = child(f"scale{n}", args.quick, Path(tmp))
                per_s[n] = r["wall_s"] / r["sim_s"]
                row(f"scale  N={n:,d}", [r], "exponent")
            lo, hi = sizes[0], sizes[-1]
            exponent = math.log(per_s[hi] / per_s[lo]) / math.log(hi / lo)
            print(f"wall-per-sim-second exponent between N={lo:,d} and N={hi:,d}: {exponent:.2f} "
                  f"(target <= 1.1)")


if __name__ == "__main__":
    main()
