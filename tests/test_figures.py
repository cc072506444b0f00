"""netswarm.analysis (stats, figures) and ``netswarm figures``: the 95 % CI arithmetic, reading a
store, and the CLI's one-line errors for a missing or empty store directory."""

from __future__ import annotations

import math
import typing
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import stats

from netswarm.analysis import stats as ns_stats
from netswarm.cli import main
from netswarm.experiments.store import Store, metric_columns
from netswarm.experiments.sweep import expand, parse_sweep
from netswarm.metrics import RunMetrics


def test_mean_ci_is_mean_plus_minus_t_standard_errors() -> None:
    est = ns_stats.mean_ci([1.0, 2.0, 3.0, 4.0])
    # sample std of 1..4 = sqrt(5/3); SE = std / 2; t(0.975, 3 dof) = 3.182
    assert est.mean == pytest.approx(2.5)
    assert est.ci == pytest.approx(3.1824 * math.sqrt(5.0 / 3.0) / 2.0, rel=1e-4)
    assert est.n == 4


def test_mean_ci_at_five_seeds_uses_t_2_776_not_1_96() -> None:
    values = [1.0, 2.0, 3.0, 4.0, 5.0]  # sample std sqrt(2.5)
    est = ns_stats.mean_ci(values)
    assert est.ci == pytest.approx(2.7764 * math.sqrt(2.5) / math.sqrt(5.0), rel=1e-4)
    assert ns_stats.t95(4) == pytest.approx(2.776, abs=5e-4)


def test_mean_ci_skips_nan_and_none_and_handles_tiny_samples() -> None:
    est = ns_stats.mean_ci([1.0, math.nan, None, 3.0])
    assert (est.mean, est.n) == (pytest.approx(2.0), 2)
    assert est.ci == pytest.approx(12.7062 * math.sqrt(2.0) / math.sqrt(2.0), rel=1e-4)  # t, 1 dof
    one = ns_stats.mean_ci([5.0])
    assert one.mean == 5.0 and math.isnan(one.ci) and one.n == 1
    none = ns_stats.mean_ci([math.nan])
    assert none.n == 0 and math.isnan(none.mean)


def test_difference_of_independent_estimates_is_welchs_t_interval() -> None:
    a_vals, b_vals = [1.0, 2.0, 4.0, 7.0, 11.0], [3.0, 3.5, 4.0, 4.5, 5.0, 6.0, 9.0]
    d = ns_stats.diff_ci(ns_stats.mean_ci(a_vals), ns_stats.mean_ci(b_vals))
    a, b = np.array(a_vals), np.array(b_vals)
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    dof = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    assert d.mean == pytest.approx(a.mean() - b.mean())
    assert d.ci == pytest.approx(stats.t.ppf(0.975, dof) * math.sqrt(va + vb))
    # scipy's Welch test gives the same interval
    welch = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert d.mean - d.ci == pytest.approx(welch.low) and d.mean + d.ci == pytest.approx(welch.high)


def _record(travel_time: float) -> dict[str, Any]:
    hints = typing.get_type_hints(RunMetrics)
    sample = {int: 0, float: 1.0, bool: False, str: "leaderless"}
    rec: dict[str, Any] = {name: sample[hints[name]] for name in metric_columns()}
    rec.update(travel_time_s=travel_time, n_robots=5, wall_time_s=0.1, events=1, version="test")
    return rec


def _fig8_store(path: Path, times: dict[str, list[float]]) -> None:
    sweep = parse_sweep({"name": "fig8", "scenario": {"swarm": {"n_robots": 5}}, "seeds": 3,
                         "grid": {"path.kind": sorted(times)}})
    with Store(path) as store:
        for spec in expand(sweep):
            store.put_result(spec, _record(times[spec.overrides["path.kind"]][spec.seed - 1]))


def test_store_rows_group_into_the_right_mean_and_ci_and_fig8_is_drawn(tmp_path: Path,
                                                                        capsys: Any) -> None:
    times = {"line": [800.0, 900.0, 1000.0], "sine": [850.0, 850.0, 850.0]}
    _fig8_store(tmp_path / "stores" / "fig8.sqlite", times)
    rows = ns_stats.load_store(tmp_path / "stores" / "fig8.sqlite")
    est = ns_stats.group(rows, lambda r: r["params"]["path.kind"], "travel_time_s")
    assert est["line"].mean == pytest.approx(900.0)
    assert est["line"].ci == pytest.approx(4.3027 * 100.0 / math.sqrt(3.0), rel=1e-4)  # t, 2 dof
    assert est["sine"].ci == pytest.approx(0.0)
    code = main(["figures", str(tmp_path / "stores"), "--out", str(tmp_path / "figs"), "--no-fig12-rerun"])
    assert code == 0
    assert (tmp_path / "figs" / "fig8.png").stat().st_size > 1000
    table = (tmp_path / "figs" / "summary.md").read_text()
    assert "| line | 5 | 3 | 900.000 ± 248.414 |" in table
    assert "skipped fig9" in capsys.readouterr().out


@pytest.mark.parametrize("make", ["missing", "empty_dir", "empty_store"])
def test_figures_without_results_is_a_one_line_error_and_exit_2(tmp_path: Path, capsys: Any,
                                                                 make: str) -> None:
    target = tmp_path / "stores"
    if make != "missing":
        target.mkdir()
    if make == "empty_store":
        Store(target / "fig8.sqlite").close()
    assert main(["figures", str(target), "--out", str(tmp_path / "figs")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("netswarm: error: ") and err.count("\n") == 1
    assert not (tmp_path / "figs").exists()


@pytest.mark.parametrize(("params", "case"), [
    ({"leader.strategy": "hierarchical"}, "leader"),
    ({"leader.strategy": "hierarchical", "leader.lost_follower": "heading", "leader.leader_wait": "depth"},
     "leader, robust"),
    ({"leader.strategy": "hierarchical", "leader.lost_follower": "heading", "leader.leader_wait": "stretch"},
     "leader, robust (stretch)"),
    ({"leader.strategy": "hierarchical", "leader.lost_follower": "heading", "leader.leader_wait": "stretch",
      "leader.rejoin": "roster"}, "leader, robust (stretch) + rejoin"),
    ({"leader.strategy": "leaderless"}, "leaderless"),
])
def test_each_robust_leader_pacing_is_its_own_case_in_the_loss_figures(params: dict[str, Any], case: str):
    row = {"params": params, "strategy": params["leader.strategy"], "obstacle_clearance_min_m": math.nan}
    assert ns_stats.case_of(row) == case


def test_table_scripts_head_each_table_with_its_store_and_summary_and_skip_missing_stores(
        tmp_path: Path, capsys: Any) -> None:
    _fig8_store(tmp_path / "fig8.sqlite", {"line": [800.0, 900.0, 1000.0]})

    def first(rows: list[dict[str, Any]]) -> str:
        """Mean travel time of the runs.

        (Only the first paragraph names the table.)"""
        return f"{ns_stats.mean_ci(r['travel_time_s'] for r in rows).mean:.1f}"

    code = ns_stats.table_main([str(tmp_path)], "doc", "prog", [("fig8", first), ("absent", first)])
    out = capsys.readouterr()
    assert code == 0
    assert f"### fig8 ({tmp_path / 'fig8.sqlite'}): Mean travel time of the runs.\n\n900.0\n" in out.out
    assert "(absent: no store at" in out.err
    assert ns_stats.table_main([str(tmp_path / "nothing")], "doc", "prog", [("fig8", first)]) == 2
