"""Shared by the sweep tests: a tiny scenario (~0.1 s a run) and a sweep over it."""

from __future__ import annotations

from typing import Any

from netswarm.experiments.sweep import Sweep, parse_sweep

# A run of ~0.1 s: three robots, 1 km, a short time limit.
TINY = {"name": "tiny", "swarm": {"n_robots": 3}, "path": {"kind": "line", "length_m": 1000.0},
        "run": {"max_time_s": 300.0}}


def make_sweep(grid: dict[str, list[Any]] | None = None, points: list[dict[str, Any]] | None = None,
           seeds: Any = 2, name: str = "t", scenario: dict[str, Any] | None = None) -> Sweep:
    data: dict[str, Any] = {"name": name, "scenario": scenario or TINY, "seeds": seeds}
    if grid is not None:
        data["grid"] = grid
    if points is not None:
        data["points"] = points
    return parse_sweep(data)
