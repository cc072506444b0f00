"""analysis/fidelity.py: the Fig. 9 claims table the reproduction page quotes."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("fidelity", ROOT / "analysis" / "fidelity.py")
assert _spec is not None and _spec.loader is not None
fidelity = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fidelity)


def _run(strategy: str, t: float, *, arrived: bool = True, path: str = "line") -> dict[str, Any]:
    return {"params": {"radio.channel": "ideal", "path.kind": path, "swarm.n_robots": 20,
                       "leader.strategy": strategy},
            "arrived_fraction": 1.0 if arrived else 0.9, "timed_out": not arrived, "member_loss": 0,
            "travel_time_s": t if arrived else None, "travel_distance_m": 10_000.0 + t,
            "travel_efficiency": 10_000.0 / (10_000.0 + t)}


def test_fig9_claims_span_the_cells_savings_over_completed_runs_and_count_how_runs_ended() -> None:
    rows = [_run("hierarchical", t) for t in (790.0, 800.0, 810.0)]
    rows += [_run("egalitarian", t) for t in (4900.0, 5000.0, 5100.0)]
    rows += [_run("egalitarian", 0.0, arrived=False)]
    rows += [_run("hierarchical", 800.0, path="sine"), _run("hierarchical", 820.0, path="sine"),
             _run("egalitarian", 800.0, path="sine"), _run("egalitarian", 830.0, path="sine")]
    line = next(r for r in fidelity.fig9_claims(rows).splitlines() if r.startswith("| ideal | 20 |"))
    cells = [c.strip() for c in line.split("|")[1:-1]]
    assert cells[2] == "2"  # two paths with completed runs of both strategies
    # line: 5000 - 800 s saved, clear of zero; sine: 5 s, not clear (two runs a side, wide CI)
    assert cells[3:5] == ["+5 to +4200", "1/2"]
    assert cells[9] == "5/5 / 5/6" and cells[10] == "0/5 / 1/6" and cells[11] == "0 / 0"


def test_fig12_sets_each_failure_against_no_failure_and_counts_how_the_runs_ended() -> None:
    def run(channel: str, failures: list[dict[str, Any]], t: float, *, connected: float = 1.0,
            split: bool = False, arrived: float = 1.0) -> dict[str, Any]:
        return {"params": {"radio.channel": channel, "faults.failures": failures}, "travel_time_s": t,
                "connected_fraction": connected, "member_loss": 0, "ever_split": split,
                "arrived_fraction": arrived}

    fail = [{"at_s": 200.0, "robots": [14]}]
    rows = [run("hello", fail, 830.0, connected=0.5), run("hello", fail, 830.0, split=True),
            run("hello", [], 850.0), run("hello", [], 860.0, arrived=0.95),
            run("ideal", [], 740.0), run("ideal", [], 750.0)]
    lines = fidelity.fig12(rows).splitlines()
    # Ideal information first, and the no-failure row before the failure row of each channel.
    assert lines[2] == "| ideal | none | 2 | 745 ± 64 | 1.0000 | 0 | 0 | 2 |"
    assert lines[3] == "| hello | none | 2 | 855 ± 64 | 1.0000 | 0 | 0 | 1 |"
    assert lines[4] == "| hello | robot 14 at 200 s | 2 | 830 ± 0 | 0.5000 | 0 | 1 | 2 |"
