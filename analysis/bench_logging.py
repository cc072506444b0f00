"""Benchmark of full logging: the cost of ``--mcap`` (every event, scene at 2 Hz) on the bench cases.

Cases (issue #3's targets on a 2-core machine):
  paper   N = 30, 10 km line, perfect network, MCAP on               target >= 300x real time
  large   N = 1000 lattice, 10 % loss, 600 sim s, MCAP on (as bench.py)  target >= 20x real time,
                                                                      peak memory < 1 GiB

Each case runs in its own process so its peak resident memory (``ru_maxrss``) is its own. Prints the
real-time factor, the file size, bytes written per simulated second and the peak memory; asserts nothing.

Run: ``python analysis/bench_logging.py [--quick] [--scene-rate HZ] [--keep DIR]``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench import large_case, paper_case  # the sibling script (its directory is on sys.path when run)

from netswarm.record.mcap_sink import McapRecorder
from netswarm.sim import run


def one_case(case: str, out_dir: Path, scene_rate_hz: float, quick: bool) -> dict[str, float]:
    sc = paper_case() if case == "paper" else large_case(1000, 120.0 if quick else 600.0)
    path = out_dir / f"{case}.mcap"
    t0 = time.perf_counter()
    with McapRecorder(sc, 1, path=path, scene_rate_hz=scene_rate_hz, command=["bench_logging"]) as rec:
        result = run(sc, 1, recorder=rec)
    wall = time.perf_counter() - t0
    sim = result.metrics.sim_time_s
    size = path.stat().st_size
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux reports KiB
    return {"sim_s": sim, "wall_s": wall, "bytes": size, "messages": rec.messages, "peak_bytes": peak,
            "events": result.events_processed}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="large case for 120 sim s instead of 600")
    ap.add_argument("--scene-rate", type=float, default=2.0, help="scene updates per sim second")
    ap.add_argument("--keep", type=Path, default=None, help="keep the MCAP files in this directory")
    ap.add_argument("--case", choices=("paper", "large"), help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:  # child process: one case, result as JSON on stdout
        print(json.dumps(one_case(args.case, args.out, args.scene_rate, args.quick)))
        return
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        for case, label, target in (("paper", "paper  N=30 line perfect, MCAP", 300),
                                    ("large", "large  N=1000 10% loss, MCAP", 20)):
            cmd = [sys.executable, __file__, "--case", case, "--out", str(out),
                   "--scene-rate", str(args.scene_rate)] + (["--quick"] if args.quick else [])
            r = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
            rtf = r["sim_s"] / r["wall_s"]
            print(f"{label:<32s} sim {r['sim_s']:7.1f} s  wall {r['wall_s']:6.2f} s  "
                  f"RTF {rtf:6.0f}x (target >= {target}x)  file {r['bytes'] / 2**20:7.1f} MiB  "
                  f"{r['bytes'] / r['sim_s'] / 1024:8.1f} KiB/sim s  msgs {r['messages']:>8,d}  "
                  f"peak RSS {r['peak_bytes'] / 2**20:6.0f} MiB", flush=True)


if __name__ == "__main__":
    main()
