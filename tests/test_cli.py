"""The command line of netswarm.cli: run/check, exit codes, one-line errors, the JSON record."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from netswarm.cli import EXIT_BAD_INPUT, main
from netswarm.metrics import RunMetrics

NETSWARM = Path(sys.executable).with_name("netswarm")

SMALL = """\
name = "cli_small"
seed = 4

[swarm]
n_robots = 4

[path]
kind = "line"
length_m = 1500.0
"""

TIMES_OUT = """\
name = "cli_timeout"
seed = 2

[swarm]
n_robots = 4

[run]
max_time_s = 2.0
"""


def _write(tmp_path: Path, text: str, name: str = "scenario.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _reject_constant(token: str) -> None:
    raise AssertionError(f"non-strict JSON constant {token!r} in output")


def _load_strict(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"), parse_constant=_reject_constant)


# ------------------------------------------------------------------------------------------------ run
def test_run_returns_zero_and_writes_name_seed_json_with_metrics(tmp_path: Path, capsys) -> None:
    scenario = _write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == ""
    assert [p.name for p in out.iterdir()] == ["cli_small-seed4.json"]  # no temporary files left
    record = _load_strict(out / "cli_small-seed4.json")
    assert record["scenario"] == "cli_small"
    assert record["seed"] == 4
    assert record["scenario_file"] == str(scenario)
    metrics = record["metrics"]
    assert isinstance(metrics, dict)
    assert set(metrics) == set(RunMetrics.__dataclass_fields__)
    assert metrics["n_robots"] == 4
    assert metrics["packets_sent"] > 0
    assert metrics["arrived_fraction"] == 1.0


def test_run_seed_option_overrides_the_scenario_seed(tmp_path: Path) -> None:
    scenario = _write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--seed", "11", "--out", str(out), "--quiet"]) == 0
    record = _load_strict(out / "cli_small-seed11.json")
    assert record["seed"] == 11


def test_run_writes_nan_metrics_as_json_null(tmp_path: Path) -> None:
    scenario = _write(tmp_path, TIMES_OUT)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    metrics = _load_strict(out / "cli_timeout-seed2.json")["metrics"]
    assert metrics["timed_out"] is True
    assert metrics["travel_time_s"] is None


def test_negative_seed_is_bad_input(tmp_path: Path, capsys) -> None:
    scenario = _write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--seed", "-1", "--out", str(out), "--quiet"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "--seed" in err
    assert not out.exists()


def test_out_path_that_is_a_file_is_bad_input(tmp_path: Path, capsys) -> None:
    scenario = _write(tmp_path, SMALL)
    out = tmp_path / "out"
    out.write_text("occupied", encoding="utf-8")
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "--out" in err
    assert out.read_text(encoding="utf-8") == "occupied"


# ------------------------------------------------------------------------------------- bad scenarios
BAD_SCENARIOS = {
    "desired_beyond_range": (
        "[radio]\nrange_m = 200.0\n\n[motion]\ndesired_distance_m = 260.0\n",
        "motion.desired_distance_m",
    ),
    "unknown_key": ("[radio]\nrange_m = 300.0\nrnage_m = 10.0\n", "radio.rnage_m"),
    "unknown_table": ("[swram]\nn_robots = 4\n", "swram"),
    "malformed_toml": ('name = "unterminated\n[swarm]\n', "malformed TOML"),
    "probability_out_of_bounds": ('[[radio.loss]]\nkind = "bernoulli"\np = 1.5\n', "radio.loss.0"),
    "jitter_not_below_period": ("[radio]\nhello_period_s = 1.0\nhello_jitter_s = 1.0\n",
                                "radio.hello_jitter_s"),
    "z_in_two_dimensions": ("[path]\ndirection = [1.0, 0.0, 1.0]\n", "path: "),
}


@pytest.mark.parametrize("case", sorted(BAD_SCENARIOS))
def test_bad_scenario_returns_2_with_one_stderr_line_naming_the_field_and_writes_nothing(
    case: str, tmp_path: Path, capsys
) -> None:
    text, field = BAD_SCENARIOS[case]
    scenario = _write(tmp_path, text)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == EXIT_BAD_INPUT
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("netswarm: error: ")
    assert field in lines[0]
    assert captured.out == ""
    assert not out.exists() or list(out.iterdir()) == []


def test_bad_scenario_leaves_an_existing_out_dir_untouched(tmp_path: Path, capsys) -> None:
    scenario = _write(tmp_path, BAD_SCENARIOS["unknown_key"][0])
    out = tmp_path / "out"
    out.mkdir()
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == EXIT_BAD_INPUT
    assert list(out.iterdir()) == []
    assert len(capsys.readouterr().err.splitlines()) == 1


def test_missing_scenario_file_returns_2_with_one_line(tmp_path: Path, capsys) -> None:
    missing = tmp_path / "nope.toml"
    assert main(["check", str(missing)]) == EXIT_BAD_INPUT
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1
    assert "nope.toml" in lines[0]


# ---------------------------------------------------------------------------------------------- check
def test_check_returns_zero_on_a_valid_file(tmp_path: Path, capsys) -> None:
    scenario = _write(tmp_path, SMALL)
    assert main(["check", str(scenario)]) == 0
    captured = capsys.readouterr()
    assert "ok" in captured.out
    assert "cli_small" in captured.out
    assert captured.err == ""


def test_check_shows_what_a_link_budget_reaches_before_a_run(tmp_path: Path, capsys) -> None:
    scenario = tmp_path / "sinr.toml"
    scenario.write_text('name = "sinr"\n[radio.phy]\nkind = "sinr"\ntx_power_dbm = 14.0\n')
    assert main(["check", str(scenario)]) == 0
    out = capsys.readouterr().out
    assert "0.8 ms of airtime" in out and "reaches 189.4 m against radio.range_m = 300 m" in out


def test_check_returns_2_on_an_invalid_file(tmp_path: Path, capsys) -> None:
    scenario = _write(tmp_path, BAD_SCENARIOS["desired_beyond_range"][0])
    assert main(["check", str(scenario)]) == EXIT_BAD_INPUT
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1
    assert "motion.desired_distance_m" in lines[0]


@pytest.mark.parametrize("path", sorted(p for p in Path(__file__).parents[1].glob("scenarios/**/*.toml")
                                        if "sweeps" not in p.parts and not p.name.startswith("sweep_")),
                         ids=lambda p: p.name)
def test_shipped_scenarios_pass_check(path: Path, capsys) -> None:
    assert main(["check", str(path)]) == 0
    assert capsys.readouterr().err == ""


# ------------------------------------------------------------------------------------ console script
def test_console_script_exits_2_with_one_line_on_a_bad_file(tmp_path: Path) -> None:
    scenario = _write(tmp_path, BAD_SCENARIOS["desired_beyond_range"][0])
    out = tmp_path / "out"
    proc = subprocess.run([str(NETSWARM), "run", str(scenario), "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert "motion.desired_distance_m" in lines[0]
    assert proc.stdout == ""
    assert not out.exists()


def test_run_of_an_obstacle_scenario_prints_obstacle_metrics_and_protocol_events(tmp_path: Path,
                                                                                capsys) -> None:
    scenario = tmp_path / "obs.toml"
    scenario.write_text('name = "obs"\nseed = 1\n[swarm]\nn_robots = 5\n[path]\nkind = "line"\n'
                        'length_m = 4000.0\n[[obstacles.shapes]]\nkind = "cylinder"\n'
                        'centre = [2000.0, 0.0, 0.0]\nradius_m = 300.0\n')
    assert main(["run", str(scenario), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Robots ever inside an obstacle" in out and "Temporary-leader claims" in out
    assert "claim" in out and "walk_hit" in out and "walk_resume" in out
    record = json.loads((tmp_path / "obs-seed1.json").read_text())
    kinds = [e["kind"] for e in record["events"]]
    assert kinds[0] == "start_order"  # the distributed start: some robot orders it, then travel starts
    assert kinds.index("travel_start") < kinds.index("claim") < kinds.index("release")


# ------------------------------------------------------------------------------------------------ table
def _sample_metrics(**values: object) -> dict:
    import math
    import typing

    hints = typing.get_type_hints(RunMetrics)
    sample = {int: 0, float: 1.0, bool: False, str: "leaderless"}
    m = {name: sample[hints[name]] for name in RunMetrics.__dataclass_fields__}
    m["obstacle_clearance_min_m"] = math.nan  # NaN: a run without obstacles
    m.update(values)
    return m


def test_metrics_table_shows_split_rows_and_no_obstacle_rows_without_obstacles(capsys, monkeypatch) -> None:
    from netswarm.cli import _print_metrics

    monkeypatch.setenv("COLUMNS", "200")
    _print_metrics(_sample_metrics(ever_split=True, longest_split_s=12.5), "t", 0.0)
    out = capsys.readouterr().out
    assert "Rc-graph ever split" in out and "True" in out
    assert "Longest split (consecutive steps)" in out and "12.5 s" in out
    assert "E_oa" not in out and "S_ta in bypasses" not in out


def test_metrics_table_shows_both_e_oa_and_bypass_stability_for_obstacle_runs(capsys, monkeypatch) -> None:
    from netswarm.cli import _print_metrics

    monkeypatch.setenv("COLUMNS", "200")
    _print_metrics(_sample_metrics(obstacle_clearance_min_m=120.0, obstacle_efficiency=0.987,
                                   obstacle_efficiency_walker=0.987, obstacle_efficiency_swarm=0.541,
                                   topology_stability_bypass=0.9924), "t", 0.0)
    out = capsys.readouterr().out
    assert "E_oa (walker U->V)" in out and "0.987" in out
    assert "E_oa over the whole-swarm window" in out and "0.541" in out
    assert "Topology stability S_ta in bypasses" in out and "0.9924" in out


def test_python_dash_m_netswarm_is_the_netswarm_command(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[run]\nstart = "sometime"\n')
    proc = subprocess.run([sys.executable, "-m", "netswarm", "check", str(bad)], capture_output=True,
                          text=True, check=False)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "netswarm: error: run.start: Input should be 'flood' or 'oracle'"
