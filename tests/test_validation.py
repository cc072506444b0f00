"""Every bad input is a clean error before any work (issue #15): one line on stderr naming the field or
option and the rule, exit status 2, nothing written — for scenario values, resource bombs, output places
and flags of ``run``, ``check`` and ``sweep``."""

from __future__ import annotations

import math
import os
import stat
from pathlib import Path
from typing import Any

import pytest

from netswarm.budget import check_runnable, estimate
from netswarm.cli import EXIT_BAD_INPUT, main
from netswarm.config import ScenarioError, parse_scenario
from netswarm.experiments.sweep import expand, parse_sweep
from netswarm.record.streams import toml_value

TINY = """\
name = "tiny"
seed = 1
[swarm]
n_robots = 3
[path]
length_m = 600.0
[run]
max_time_s = 120.0
"""


def _toml(data: dict[str, Any]) -> str:
    """A scenario or sweep mapping as TOML: top-level keys, then one table per mapping."""
    lines = [f"{k} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for table, body in data.items():
        if isinstance(body, dict):
            lines.append(f"[{table}]")
            lines += [f"{_key(k)} = {toml_value(v)}" for k, v in body.items()]
    return "\n".join(lines) + "\n"


def _key(k: str) -> str:
    return k if k.replace("_", "").isalnum() and k.isascii() else toml_value(k)


def _one_line_error(capsys: pytest.CaptureFixture[str], code: int, *needles: str) -> str:
    """Assert exit 2 with exactly one ``netswarm: error:`` line on stderr containing every needle."""
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("netswarm: error: "), err
    for needle in needles:
        assert needle in lines[0], err
    return lines[0]


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


# --------------------------------------------------------------------------------------- strict types
@pytest.mark.parametrize(("table", "key", "value", "field"), [
    ("swarm", "n_robots", "5", "swarm.n_robots"),
    ("swarm", "n_robots", True, "swarm.n_robots"),
    ("swarm", "n_robots", 5.0, "swarm.n_robots"),
    ("swarm", "dimensions", True, "swarm.dimensions"),
    ("radio", "range_m", "300", "radio.range_m"),
    ("radio", "range_m", False, "radio.range_m"),
    ("adaptive", "enabled", 1, "adaptive.enabled"),
    ("path", "source", [0.0, "1", 0.0], "path.source.1"),
    ("radio", "loss", [{"kind": "bernoulli", "p": "0.1"}], "radio.loss.0.bernoulli.p"),
])
def test_a_string_or_boolean_is_not_a_number_anywhere_in_a_scenario(table: str, key: str, value: Any,
                                                                      field: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario({table: {key: value}})
    text = str(info.value)
    assert text.startswith(f"{field}: must be "), text
    assert "\n" not in text


def test_sweep_values_are_as_strict_as_scenario_values() -> None:
    sweep = parse_sweep({"name": "s", "scenario": {"swarm": {"n_robots": 3}}, "seeds": 1,
                         "grid": {"swarm.n_robots": ["4"]}})
    with pytest.raises(ScenarioError, match=r"^grid \(swarm.n_robots=\"4\"\): swarm.n_robots: must be an "
                                            r"integer, not the string '4'$"):
        expand(sweep)


# --------------------------------------------------------------------------------------- files
@pytest.mark.parametrize("text", ["", "# just a comment\n\n   # another\n"])
def test_an_empty_or_comment_only_scenario_file_is_refused(tmp_path: Path, text: str,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "empty.toml"
    f.write_text(text)
    _one_line_error(capsys, main(["check", str(f)]), "empty scenario")
    _one_line_error(capsys, main(["run", str(f), "--out", str(tmp_path / "out"), "--quiet"]), "empty")
    assert not (tmp_path / "out").exists()


def test_a_byte_order_mark_is_named_in_the_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + TINY.encode())
    _one_line_error(capsys, main(["check", str(f)]), "byte-order mark (BOM)")


# --------------------------------------------------------------------------------------- rules
@pytest.mark.parametrize(("data", "message"), [
    ({"motion": {"control_period_s": 1e-6}},
     "motion.control_period_s: Input should be greater than or equal"),
    ({"radio": {"hello_period_s": 1e-6}}, "radio.hello_period_s: Input should be greater than or equal"),
    ({"run": {"max_time_s": 0.2}}, "motion.control_period_s: must not exceed run.max_time_s (0.2)"),
    ({"run": {"init_min_s": 10.0, "init_max_s": 5.0}}, "run.init_min_s: must not exceed init_max_s (5.0)"),
    ({"swarm": {"n_robots": 5}, "faults": {"failures": [{"at_s": 1.0, "count": 100}]}},
     "faults.failures.0.count: the failures up to here take 100 robots, more than the 5"),
    ({"swarm": {"n_robots": 5}, "leader": {"strategy": "hierarchical"},
      "faults": {"failures": [{"at_s": 1.0, "robots": [1, 2]}, {"at_s": 2.0, "count": 3}]}},
     "faults.failures.1.count: the failures up to here take 5 robots, more than the 4 that can fail"),
    ({"swarm": {"deploy_spacing_m": 1e9}}, "swarm.deploy_spacing_m: must not exceed radio.range_m (300.0)"),
    ({"seed": 2**63}, "seed: Input should be less than or equal to 9223372036854775807"),
    ({"leader": {"strategy": "hierarchical", "leader_wait": "stretch", "stretch_slow_fraction": 0.99}},
     "leader.stretch_stop_fraction: must be > stretch_slow_fraction (0.99)"),
])
def test_values_that_cannot_be_meant_are_refused_naming_the_field(data: dict[str, Any], message: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    assert str(info.value).startswith(message), str(info.value)


def test_the_fastest_control_loop_and_hello_rate_allowed_is_1_khz() -> None:
    sc = parse_scenario({"motion": {"control_period_s": 1e-3}, "radio": {"hello_period_s": 1e-3,
                                                                         "hello_jitter_s": 1e-4}})
    assert sc.motion.control_period_s == 1e-3


# --------------------------------------------------------------------------------------- resource bombs
@pytest.mark.parametrize(("table", "key", "value", "field"), [
    ("swarm", "n_robots", 1_000_000_000, "swarm.n_robots"),
    ("path", "length_m", 1e15, "path.length_m"),
    ("path", "waypoint_spacing_m", 1e-6, "path.waypoint_spacing_m"),
    ("run", "max_time_s", 1e13, "run.max_time_s"),
])
def test_check_and_run_refuse_what_this_machine_cannot_run_in_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
        table: str, key: str, value: Any, field: str) -> None:
    monkeypatch.delenv("NETSWARM_MAX_MEMORY_MIB", raising=False)
    monkeypatch.delenv("NETSWARM_MAX_EVENTS", raising=False)
    f = tmp_path / "bomb.toml"
    f.write_text(_toml({"name": "bomb", table: {key: value}}))
    override = "NETSWARM_MAX_EVENTS" if key == "max_time_s" else "NETSWARM_MAX_MEMORY_MIB"
    _one_line_error(capsys, main(["check", str(f)]), f"error: {field}: ", override)
    out = tmp_path / "out"
    _one_line_error(capsys, main(["run", str(f), "--out", str(out), "--quiet"]), field, override)
    assert _files(tmp_path) == {f}


def test_the_memory_override_lets_a_bigger_machine_accept_the_run(monkeypatch: pytest.MonkeyPatch) -> None:
    sc = parse_scenario({"swarm": {"n_robots": 2_000_000}})
    monkeypatch.setenv("NETSWARM_MAX_MEMORY_MIB", "100")
    with pytest.raises(ScenarioError, match="NETSWARM_MAX_MEMORY_MIB"):
        check_runnable(sc)
    monkeypatch.setenv("NETSWARM_MAX_MEMORY_MIB", str(10 * estimate(sc).memory_bytes / 2**20))
    monkeypatch.setenv("NETSWARM_MAX_EVENTS", "1e20")
    assert check_runnable(sc).memory_bytes > 2**30


def test_a_bad_limit_variable_is_itself_a_one_line_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NETSWARM_MAX_EVENTS", "nan")
    with pytest.raises(ScenarioError, match=r"^NETSWARM_MAX_EVENTS: must be a positive number, got 'nan'$"):
        check_runnable(parse_scenario({}))


def test_the_paper_scenarios_fit_the_default_limits() -> None:
    # The estimate must never refuse what the project itself runs (N = 30, 10 km, ideal information).
    from netswarm.config import load_scenario

    for path in sorted(Path("scenarios").rglob("*.toml")):
        if "sweep" not in path.name and path.parent.name != "sweeps":
            est = check_runnable(load_scenario(path))
            assert est.memory_bytes < 2**30, path


# --------------------------------------------------------------------------------------- run's flags
@pytest.mark.parametrize(("flags", "needle"), [
    (["--live", "--port", "-1"], "--port: must be in 0..65535"),
    (["--live", "--port", "70000"], "--port: must be in 0..65535"),
    (["--speed", "nan"], "--speed: must be a finite number >= 0"),
    (["--speed", "-5"], "--speed: must be a finite number >= 0"),
    (["--speed", "inf"], "--speed: must be a finite number >= 0"),
    (["--scene-rate", "nan"], "--scene-rate: must be a finite number >= 0"),
    (["--scene-rate", "inf"], "--scene-rate: must be a finite number >= 0"),
    (["--scene-rate", "-1"], "--scene-rate: must be a finite number >= 0"),
    (["--seed", str(2**63)], "--seed: must be in 0..2**63-1"),
    (["--seed", "-1"], "--seed: must be in 0..2**63-1"),
])
def test_run_flags_out_of_range_are_refused_before_the_run(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                           flags: list[str], needle: str) -> None:
    f = tmp_path / "s.toml"
    f.write_text(TINY)
    code = main(["run", str(f), "--out", str(tmp_path / "out"), "--quiet", *flags])
    _one_line_error(capsys, code, needle)
    assert _files(tmp_path) == {f}


# --------------------------------------------------------------------------------------- output places
def _bad_places(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    a_dir = tmp_path / "a_dir"
    a_dir.mkdir()
    return {
        "missing_parent": (tmp_path / "missing" / "deeper" / "x", "does not exist (it is not created)"),
        "under_a_file": (a_file / "x", "is not a directory"),
        "a_directory": (a_dir, "is a directory"),
    }


@pytest.mark.parametrize("option", ["--mcap", "--store", "--export"])
@pytest.mark.parametrize("place", ["missing_parent", "under_a_file", "a_directory"])
def test_every_file_output_follows_one_rule_checked_before_any_work(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str, place: str) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(TINY)
    target, needle = _bad_places(tmp_path)[place]
    before = _files(tmp_path)
    if option == "--mcap":
        args = ["run", str(scenario), "--out", str(tmp_path / "out"), "--quiet", "--mcap", str(target)]
    else:
        sweep = tmp_path / "sw.toml"
        sweep.write_text('name = "sw"\nbase = "s.toml"\nseeds = 1\n')
        before.add(sweep)
        args = ["sweep", str(sweep), "--quiet", option, str(target)]
        if option == "--export":
            store = tmp_path / "st.sqlite"
            store.write_bytes(b"")
            before.add(store)
            args += ["--store", str(store)]
    _one_line_error(capsys, main(args), f"{option}: ", needle)
    assert _files(tmp_path) == before


@pytest.mark.parametrize(("where", "needle"), [
    ("/etc/hosts/sub", "--out: /etc/hosts is not a directory"),
    ("missing/deeper", "--out: directory"),
])
def test_run_out_that_cannot_hold_a_directory_is_refused_before_the_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], where: str, needle: str) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(TINY)
    out = where if where.startswith("/") else str(tmp_path / where)
    _one_line_error(capsys, main(["run", str(scenario), "--out", out, "--quiet"]), needle)
    assert _files(tmp_path) == {scenario}


def test_run_out_may_be_one_new_directory(tmp_path: Path) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(TINY)
    assert main(["run", str(scenario), "--out", str(tmp_path / "new"), "--quiet"]) == 0
    assert (tmp_path / "new" / "tiny-seed1.json").is_file()


def test_metrics_json_and_csv_export_honour_the_umask(tmp_path: Path) -> None:
    from netswarm.experiments.export import export_csv
    from netswarm.experiments.store import Store

    scenario = tmp_path / "s.toml"
    scenario.write_text(TINY)
    old = os.umask(0o027)
    try:
        assert main(["run", str(scenario), "--out", str(tmp_path), "--quiet"]) == 0
        Store(tmp_path / "st.sqlite").close()
        export_csv(tmp_path / "st.sqlite", tmp_path / "x.csv")
    finally:
        os.umask(old)
    for name in ("tiny-seed1.json", "x.csv"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o640, name


# --------------------------------------------------------------------------------------- sweeps
@pytest.mark.parametrize(("body", "needle"), [
    ('seeds = [99999999999999999999]', "seeds: must be a count k in 1..100,000"),
    ('seeds = [9223372036854775808]', "seeds: must be a count k in 1..100,000"),
    ('seeds = 1000000000', "seeds: must be a count k in 1..100,000"),
    ('seeds = 1\n[grid]\n"radio.range_m" = [nan]',
     "grid (radio.range_m=NaN): radio.range_m: Input should be a finite number"),
    ('seeds = 1\n[grid]\n"radio.range_m" = [inf]', "radio.range_m: Input should be a finite number"),
    ('seeds = 1\n[[points]]\n"swarm.n_robots" = true',
     "points[0]: swarm.n_robots: must be an integer, not the boolean true"),
    ('seeds = 1\n[grid]\n"path.length_m" = [1e15]', "path.length_m: the run needs an estimated"),
])
def test_bad_sweep_values_are_one_line_errors_before_the_store_or_cluster(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str, needle: str) -> None:
    (tmp_path / "s.toml").write_text(TINY)
    sweep = tmp_path / "sw.toml"
    sweep.write_text(f'name = "sw"\nbase = "s.toml"\n{body}\n')
    store = tmp_path / "st.sqlite"
    _one_line_error(capsys, main(["sweep", str(sweep), "--store", str(store), "--quiet"]), needle)
    assert not store.exists()


def test_a_sweep_too_large_to_hold_is_refused_without_expanding_it() -> None:
    grid = {f"adaptive.th{i}_m": [float(v) for v in range(1, 40)] for i in range(1, 6)}
    sweep = parse_sweep({"name": "big", "scenario": {}, "seeds": 100, "grid": grid})
    with pytest.raises(ScenarioError, match=r"^grid: the sweep has 9,022,419,900 runs"):
        expand(sweep)


@pytest.mark.parametrize("address", ["notaurl", "tcp://host", "tcp://host:99999", "http://host:8786",
                                     "tcp://:8786"])
def test_a_scheduler_that_is_not_a_tcp_address_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                          address: str) -> None:
    (tmp_path / "s.toml").write_text(TINY)
    sweep = tmp_path / "sw.toml"
    sweep.write_text('name = "sw"\nbase = "s.toml"\nseeds = 1\n')
    code = main(["sweep", str(sweep), "--store", str(tmp_path / "st.sqlite"), "--scheduler", address])
    _one_line_error(capsys, code, "--scheduler: must be tcp://HOST:PORT")
    assert not (tmp_path / "st.sqlite").exists()


# --------------------------------------------------------------------------------------- logs
def test_info_on_an_empty_file_gives_a_reason(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "empty.mcap"
    f.write_bytes(b"")
    line = _one_line_error(capsys, main(["info", str(f)]), "not a readable MCAP file (the file is empty)")
    assert "()" not in line


# --------------------------------------------------------------------------------------- network metrics
def test_a_latency_longer_than_the_run_delivers_nothing() -> None:
    from netswarm.sim import run

    sc = parse_scenario({"swarm": {"n_robots": 3}, "path": {"length_m": 600.0},
                         "radio": {"latency": {"kind": "constant", "delay_s": 1e9}},
                         "run": {"max_time_s": 20.0, "init_max_s": 10.0}})
    result = run(sc, seed=1)
    m, ctr = result.metrics, result.counters
    assert ctr.in_range > 0 and ctr.late == ctr.in_range
    assert m.packet_delivery_ratio == 0.0
    assert math.isnan(m.latency_mean_s) and math.isnan(m.latency_max_s)


def test_receptions_due_after_the_last_step_are_late_not_delivered() -> None:
    from netswarm.sim import run

    sc = parse_scenario({"swarm": {"n_robots": 3}, "path": {"length_m": 600.0},
                         "radio": {"latency": {"kind": "uniform", "low_s": 0.0, "high_s": 3.0}},
                         "run": {"max_time_s": 30.0}})
    ctr = run(sc, seed=1).counters
    assert ctr.late > 0
    assert ctr.delivered + ctr.late + ctr.lost_channel + ctr.lost_receiver_failed + ctr.lost_jammed \
        == ctr.in_range
    assert ctr.latency_max_s <= 3.0
