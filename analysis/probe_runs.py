"""Probe runs: one hash per paper scenario, to tell whether two versions of netswarm make the same runs.

A stored run can be counted as done by newer code (``netswarm sweep --other-code keep``) only if that code
makes the same run, bit for bit. This script runs a fixed set of paper scenarios, each chosen to exercise a
part of the simulator (leaderless, a centre leader, an obstacle walk, egalitarian and hierarchical Fig. 9
runs on both channels, Fig. 10's bypass), and prints for each a hash of everything a run reports: every
metric, the protocol events, the final true positions and the number of events processed. Run it on both
trees and compare::

    PYTHONPATH=/path/to/old/tree python analysis/probe_runs.py > old.txt
    python analysis/probe_runs.py > new.txt
    diff <(cut -c1-50 old.txt) <(cut -c1-50 new.txt)   # the wall times differ; the hashes must not

About 40 s. ``--case NAME`` runs one probe.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path
from typing import Any

from netswarm.config.loading import load_scenario
from netswarm.result import RunResult
from netswarm.sim import run

PAPER = Path(__file__).resolve().parent.parent / "scenarios" / "paper"

# name: (scenario file, overrides, seed)
PROBES: dict[str, tuple[str, dict[str, Any], int]] = {
    "fig4": ("fig4_sine_leaderless", {}, 1),
    "fig5": ("fig5_line_leader", {}, 2),
    "fig6": ("fig6_obstacle_leaderless", {}, 3),
    "fig9_egal_hello": ("fig9_circle_egalitarian_n20",
                        {"run.max_time_s": 3000.0, "radio.channel": "hello"}, 4),
    "fig9_egal_ideal": ("fig9_sine_egalitarian_n30",
                        {"run.max_time_s": 3000.0, "radio.channel": "ideal"}, 5),
    "fig9_hier_hello": ("fig9_line_hierarchical_n30", {"radio.channel": "hello"}, 6),
    "fig10": ("fig10_obstacle_n20", {}, 7),
}


def _text(mapping: dict[str, Any]) -> str:
    # repr keeps every float's bits (and NaN) where JSON would round or refuse.
    return json.dumps({k: repr(v) for k, v in mapping.items()}, sort_keys=True)


def run_hash(result: RunResult) -> str:
    """16 hex digits over the run's metrics, extra metrics, events, final positions and event count."""
    h = hashlib.sha256(_text(result.metrics.as_dict()).encode())
    h.update(_text(dict(result.extra_metrics)).encode())
    h.update(repr(result.events).encode())
    h.update(result.final_positions.tobytes())
    h.update(str(result.events_processed).encode())
    return h.hexdigest()[:16]


def probe(name: str) -> tuple[str, float]:
    """(hash, wall seconds) of probe ``name``."""
    file, overrides, seed = PROBES[name]
    scenario = load_scenario(PAPER / f"{file}.toml").with_overrides(overrides)
    t0 = time.perf_counter()
    result = run(scenario, seed)
    return run_hash(result), time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=sorted(PROBES), action="append",
                    help="run only this probe (repeatable)")
    args = ap.parse_args(argv)
    for name in args.case or list(PROBES):
        digest, wall = probe(name)
        print(f"{name:<18s} {digest}   {wall:6.2f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
