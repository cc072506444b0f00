"""netswarm.analysis.robustness: the tables of the travel-start, staleness and leader-under-loss studies."""

from __future__ import annotations

from typing import Any

from netswarm.analysis import robustness


def _row(params: dict[str, Any], **metrics: Any) -> dict[str, Any]:
    return {"params": params, **metrics}


def _start_row(rule: str, init_s: float, bic: bool, skew: float | None) -> dict[str, Any]:
    return _row({"run.start": rule, "swarm.n_robots": 10}, init_time_s=init_s, init_biconnected=bic,
                start_skew_s=skew)


def test_the_start_table_counts_deadline_starts_and_non_biconnected_starts_per_rule():
    rows = [_start_row("flood", 40.0, True, 0.0), _start_row("flood", 120.0, False, 1.5),
            _start_row("oracle", 30.0, True, 0.0)]
    table = robustness.start(rows).splitlines()
    oracle = next(line for line in table if "| oracle |" in line)
    flood = next(line for line in table if "| flood |" in line)
    assert table.index(oracle) < table.index(flood)  # the paper's rule first
    cells = [c.strip() for c in flood.split("|")[1:-1]]
    assert cells[:4] == ["1 Hz", "10", "flood", "2"]
    assert cells[5:] == ["1", "1", "1.5"]  # one at the deadline, one not biconnected, largest skew


def test_a_run_without_a_skew_is_left_out_of_the_skew_column():
    table = robustness.start([_start_row("flood", 50.0, True, None)])
    assert table.splitlines()[-1].endswith("| — |")


def test_channels_are_named_by_their_loss_model():
    bursty = {"radio.loss": [{"kind": "gilbert_elliott", "p_good_to_bad": 0.075, "p_bad_to_good": 0.3}]}
    assert robustness._loss(_row(bursty)) == "1 Hz, bursty 20%"
    assert robustness._loss(_row({"radio.loss": [{"kind": "bernoulli", "p": 0.3}]})) == "1 Hz, Bernoulli 30%"
    assert robustness._loss(_row({"radio.channel": "ideal"})) == "ideal"


def test_the_leader_table_counts_runs_that_lost_no_member_and_stayed_connected():
    def lead(estimate: str, loss: int, connected: float, wait: str = "depth",
             rejoin: str = "none") -> dict[str, Any]:
        return _row({"path.kind": "line", "motion.neighbour_estimate": estimate, "leader.leader_wait": wait,
                     "leader.rejoin": rejoin},
                    member_loss=loss, connected_fraction=connected, ever_split=connected < 1.0,
                    arrived_fraction=1.0 if loss == 0 else 0.5, travel_time_s=1000.0)

    rows = [lead("dead_reckoning", 0, 1.0), lead("dead_reckoning", 0, 0.995),
            lead("last_heard", 3, 0.05, "none"),
            lead("dead_reckoning", 0, 1.0, "stretch"), lead("dead_reckoning", 1, 0.995, "stretch", "roster")]
    table = robustness.leader(rows)
    robust = next(line for line in table.splitlines() if "| robust, depth-paced |" in line)
    stretch = next(line for line in table.splitlines() if "| robust, stretch-paced |" in line)
    assert [c.strip() for c in stretch.split("|")[4:6]] == ["1", "1"]
    paper = next(line for line in table.splitlines() if "| paper |" in line)
    assert [c.strip() for c in robust.split("|")[4:10]] == ["2", "2", "0.9975 ± 0.0318", "2", "2", "1"]
    rejoin = next(line for line in table.splitlines() if "| robust, stretch-paced + rejoin |" in line)
    # Connected in 99.5 % of steps but one robot lost: the run does not hold.
    assert [c.strip() for c in rejoin.split("|")[5:9]] == ["0", "0.9950", "1", "0"]
    assert [c.strip() for c in paper.split("|")[4:7]] == ["1", "0", "0.0500"]
