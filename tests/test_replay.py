"""Reading a log back: `netswarm metrics` reproduces the in-run metrics exactly; `netswarm info`."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from netswarm.cli import EXIT_BAD_INPUT, main
from netswarm.record.mcap_sink import McapRecorder
from netswarm.record.replay import metrics_from_log
from netswarm.sim import run
from tests.recording import metrics_equal, small_scenario

CASES: dict[str, dict[str, dict[str, Any]]] = {
    "lossy_uniform_latency": {},
    "perfect_constant_latency": {"radio": {"loss": [], "latency": {"kind": "constant", "delay_s": 0.02}}},
    "bursty_3d": {"swarm": {"dimensions": 3},
                  "radio": {"loss": [{"kind": "gilbert_elliott"}],
                            "latency": {"kind": "exponential", "base_s": 0.005, "mean_s": 0.02}}},
    "hierarchical": {"leader": {"strategy": "hierarchical"}},
    "timed_out": {"run": {"max_time_s": 40.0}},
    "obstacle_election": {"obstacles": {"shapes": [{"kind": "cylinder", "centre": [1000.0, 0.0, 0.0],
                                                    "radius_m": 150.0}]}},
    "obstacle_leader": {"leader": {"strategy": "hierarchical"},
                        "obstacles": {"shapes": [{"kind": "cylinder", "centre": [1000.0, 0.0, 0.0],
                                                  "radius_m": 150.0}]}},
    "faults": {"faults": {"gps": {"kind": "uniform", "max_m": 5.0},
                          "failures": [{"at_s": 20.0, "count": 1}],
                          "loss_bursts": [{"start_s": 5.0, "end_s": 15.0, "p": 0.5}],
                          "jammed": [{"centre": [500.0, 0.0, 0.0], "radius_m": 200.0, "start_s": 10.0,
                                      "end_s": 40.0}]}},
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_metrics_recomputed_from_the_log_equal_the_in_run_metrics(case: str, tmp_path: Path) -> None:
    sc = small_scenario(**CASES[case])
    path = tmp_path / "run.mcap"
    with McapRecorder(sc, sc.seed, path=path) as rec:
        result = run(sc, recorder=rec)
    from_log = metrics_from_log(path)
    assert from_log.complete
    assert from_log.counters == result.counters
    a, b = result.metrics.as_dict(), from_log.metrics.as_dict()
    assert metrics_equal(a, b), {k: (a[k], b[k]) for k in a if not metrics_equal({k: a[k]}, {k: b[k]})}


SMALL_TOML = """\
name = "cli_rec"
seed = 2
[swarm]
n_robots = 4
[path]
kind = "line"
length_m = 1200.0
[radio]
loss = [{ kind = "bernoulli", p = 0.1 }]
"""


@pytest.fixture(scope="module")
def cli_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    d = tmp_path_factory.mktemp("cli")
    scenario = d / "s.toml"
    scenario.write_text(SMALL_TOML)
    log = d / "run.mcap"
    assert main(["run", str(scenario), "--out", str(d), "--mcap", str(log), "--quiet"]) == 0
    record = json.loads((d / "cli_rec-seed2.json").read_text())
    return log, record


def test_cli_metrics_prints_exactly_the_metrics_the_run_wrote(cli_log: tuple[Path, dict[str, Any]],
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    log, record = cli_log
    capsys.readouterr()
    assert main(["metrics", str(log), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["complete"] is True
    assert printed["metrics"] == record["metrics"]


def test_cli_metrics_table_names_the_log(cli_log: tuple[Path, dict[str, Any]],
                                         capsys: pytest.CaptureFixture[str]) -> None:
    log, _ = cli_log
    assert main(["metrics", str(log)]) == 0
    out = capsys.readouterr().out
    assert "recomputed from the log" in out and "Packet delivery ratio" in out


def test_cli_info_summarises_topics_counts_duration_and_scenario(cli_log: tuple[Path, dict[str, Any]],
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    log, record = cli_log
    assert main(["info", str(log)]) == 0
    out = capsys.readouterr().out
    assert "complete    true" in out
    assert "/scene/robots" in out and "foxglove.SceneUpdate" in out and "netswarm.RobotStates" in out
    assert f"{record['metrics']['sim_time_s']:.3f} s" in out
    assert 'name = "cli_rec"' in out


def test_cli_run_with_unwritable_mcap_path_exits_2_with_one_line(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(SMALL_TOML)
    code = main(["run", str(scenario), "--out", str(tmp_path), "--quiet",
                 "--mcap", str(tmp_path / "no" / "run.mcap")])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT
    assert err.count("\n") == 1 and "--mcap" in err
    assert not (tmp_path / "cli_rec-seed2.json").exists()


def test_cli_metrics_on_a_non_mcap_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bogus = tmp_path / "x.mcap"
    bogus.write_bytes(b"not an mcap file")
    assert main(["metrics", str(bogus)]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err.startswith("netswarm: error:")


def test_cli_metrics_on_an_incomplete_log_warns_and_covers_the_recorded_part(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sc = small_scenario()

    def stop_at_30_s(now: float, total: float) -> None:
        if now >= 30.0:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt), McapRecorder(sc, sc.seed, path=tmp_path / "cut.mcap") as rec:
        run(sc, recorder=rec, progress=stop_at_30_s)
    assert main(["metrics", str(tmp_path / "cut.incomplete.mcap"), "--json"]) == 0
    out = capsys.readouterr()
    assert "marked incomplete (interrupted)" in out.err
    printed = json.loads(out.out)
    assert printed["complete"] is False and printed["metrics"]["sim_time_s"] == 30.0
