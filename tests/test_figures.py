"""analysis/figures.py and ``netswarm figures``: the 95 % CI arithmetic, reading a store, and the CLI's
one-line errors for a missing or empty store directory."""

from __future__ import annotations

import importlib.util
import math
import sys
import typing
from pathlib import Path
from typing import Any

import pytest

from netswarm.cli import main
from netswarm.experiments.store import Store, metric_columns
from netswarm.experiments.sweep import expand, parse_sweep
from netswarm.metrics import RunMetrics

_SOURCE = Path(__file__).resolve().parents[1] / "analysis" / "figures.py"
_spec = importlib.util.spec_from_file_location("figures_under_test", _SOURCE)
assert _spec is not None and _spec.loader is not None
figures: Any = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = figures
_spec.loader.exec_module(figures)


def test_mean_ci_is_mean_plus_minus_1_96_standard_errors() -> None:
    est = figures.mean_ci([1.0, 2.0, 3.0, 4.0])
    # sample std of 1..4 = sqrt(5/3); SE = std / 2
    assert est.mean == pytest.approx(2.5)
    assert est.ci == pytest.approx(1.96 * math.sqrt(5.0 / 3.0) / 2.0)
    assert est.n == 4


def test_mean_ci_skips_nan_and_none_and_handles_tiny_samples() -> None:
    est = figures.mean_ci([1.0, math.nan, None, 3.0])
    assert (est.mean, est.n) == (pytest.approx(2.0), 2)
    assert est.ci == pytest.approx(1.96 * math.sqrt(2.0) / math.sqrt(2.0))
    one = figures.mean_ci([5.0])
    assert one.mean == 5.0 and math.isnan(one.ci) and one.n == 1
    none = figures.mean_ci([math.nan])
    assert none.n == 0 and math.isnan(none.mean)


def test_difference_of_independent_estimates_adds_ci_in_quadrature() -> None:
    d = figures.diff_ci(figures.Estimate(10.0, 3.0, 5), figures.Estimate(4.0, 4.0, 5))
    assert (d.mean, d.ci) == (6.0, 5.0)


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
    rows = figures.load_store(tmp_path / "stores" / "fig8.sqlite")
    est = figures.group(rows, lambda r: r["params"]["path.kind"], "travel_time_s")
    assert est["line"].mean == pytest.approx(900.0)
    assert est["line"].ci == pytest.approx(1.96 * 100.0 / math.sqrt(3.0))
    assert est["sine"].ci == pytest.approx(0.0)
    code = main(["figures", str(tmp_path / "stores"), "--out", str(tmp_path / "figs"), "--no-fig12-rerun"])
    assert code == 0
    assert (tmp_path / "figs" / "fig8.png").stat().st_size > 1000
    table = (tmp_path / "figs" / "summary.md").read_text()
    assert "| line | 5 | 3 | 900.000 ± 113.161 |" in table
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
