"""netswarm.analysis.remedies: a remedy's runs paired with the paper-rule runs of the same seeds."""

from __future__ import annotations

from typing import Any

from netswarm.analysis import remedies


def _run(seed: int, completion: float | None, *, strategy: str = "hierarchical", n: int = 20,
         channel: str = "ideal", path: str = "circle") -> dict[str, Any]:
    arrived = completion is not None
    return {"params": {"radio.channel": channel, "path.kind": path, "leader.strategy": strategy},
            "n_robots": n, "seed": seed, "arrived_fraction": 1.0 if arrived else 0.95,
            "travel_time_s": 780.0 + seed, "completion_time_s": completion, "travel_distance_m": 10_400.0,
            "member_loss": 0, "leader_front_s": 150.0, "connected_fraction": 1.0,
            "sim_time_s": completion if arrived else 40_000.0}


def _cells(table: str, channel: str, n: int) -> list[str]:
    line = next(row for row in table.splitlines() if row.startswith(f"| {channel} | {n} |"))
    return [c.strip() for c in line.split("|")[1:-1]]


def test_pairs_that_repeat_every_metric_count_as_identical_and_changed_ones_are_listed():
    paper = [_run(1, 800.0), _run(2, None), _run(3, 810.0), _run(2, 900.0, strategy="egalitarian")]
    paper[1]["completion_time_s"] = float("nan")  # as a store reads an undefined metric back
    remedy = [_run(1, 800.0), _run(2, 795.0), _run(3, 810.0)]
    cells = _cells(remedies.table(paper, remedy), "ideal", 20)
    assert cells[2:4] == ["3", "2"]  # three pairs, two identical: seed 2 changed
    assert cells[4] == "2 / 3"  # every robot arrived: two runs under the paper's rule, three with the remedy
    assert cells[5] == "never / 810"  # seed 2 never completed under the paper's rule
    assert cells[8] == "circle 2: never -> 795"


def test_a_remedy_run_without_a_paper_run_of_the_same_seed_is_left_out():
    table = remedies.table([_run(1, 800.0)], [_run(1, 800.0), _run(7, 700.0), _run(1, 800.0, n=30)])
    assert _cells(table, "ideal", 20)[2:4] == ["1", "1"]
    assert "| ideal | 30 |" not in table
