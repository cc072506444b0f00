"""The MCAP recorder: every message decodes with its embedded schema, counts match the medium, the file
is atomic, an interrupted run is kept and marked incomplete, write failures leave nothing behind."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import tomllib
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from netswarm.config import parse_scenario
from netswarm.record.errors import RecordingError
from netswarm.record.mcap_sink import EPOCH_NS, McapRecorder, incomplete_path, to_ns
from netswarm.record.replay import read_metadata
from netswarm.record.streams import LogHistory
from netswarm.sim import RunResult, run
from tests.recording import FullDisk, decoded_messages, small_scenario


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, RunResult]:
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    sc = small_scenario()
    with McapRecorder(sc, sc.seed, path=path, command=["netswarm", "run", "test"]) as rec:
        result = run(sc, recorder=rec)
    return path, result


def test_recorder_renames_to_target_and_leaves_no_temporary_file(recorded: tuple[Path, RunResult]) -> None:
    path, _ = recorded
    assert path.is_file()
    assert sorted(p.name for p in path.parent.iterdir()) == ["run.mcap"]


def test_every_message_decodes_with_its_embedded_schema(recorded: tuple[Path, RunResult]) -> None:
    path, _ = recorded
    per_topic = Counter(topic for topic, _, _, _ in decoded_messages(path))
    with path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics is not None
    assert sum(per_topic.values()) == summary.statistics.message_count
    assert set(per_topic) == {
        "/robots/state", "/radio/packets", "/tables/changes", "/swarm/summary", "/events", "/log",
        "/log/history", "/tf", "/scene/robots", "/scene/labels", "/scene/forces", "/scene/links/believed",
        "/scene/links/true", "/scene/static"}


def test_log_history_at_every_line_holds_the_whole_log_up_to_it_newest_first(
        recorded: tuple[Path, RunResult]) -> None:
    path, _ = recorded
    lines: list[tuple[int, str]] = []
    histories: list[tuple[int, Any]] = []
    for topic, _, log_time, msg in decoded_messages(path):
        if topic == "/log":
            lines.append((log_time, msg.message))
        elif topic == "/log/history":
            histories.append((log_time, msg))
    # Resent with the static scene every 30 sim s for late-joining live viewers: drop the repeats.
    firsts = [h for k, h in enumerate(histories) if k == 0 or h[1]["lines"] != histories[k - 1][1]["lines"]]
    assert len(histories) > len(firsts)
    assert all(h[1] == f[1] for h in histories for f in firsts if f[1]["lines"] == h[1]["lines"])
    histories = firsts
    assert len(lines) >= 3 and len(histories) == len(lines)
    for k, ((t_line, _), (t_hist, hist)) in enumerate(zip(lines, histories, strict=True)):
        assert t_hist == t_line  # a seek to any time shows the history as of that time
        assert hist["lines"] == k + 1
        assert [e["text"] for e in hist["entries"]] == [text for _, text in reversed(lines[:k + 1])]
        assert [e["n"] for e in hist["entries"]] == list(range(k + 1, 0, -1))


def test_foxglove_schema_names_are_exact(recorded: tuple[Path, RunResult]) -> None:
    path, _ = recorded
    with path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    names = {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}
    assert names["/tf"] == "foxglove.FrameTransform"
    assert names["/log"] == "foxglove.Log"
    for topic in ("/scene/robots", "/scene/labels", "/scene/forces", "/scene/links/believed",
                  "/scene/links/true", "/scene/static"):
        assert names[topic] == "foxglove.SceneUpdate"
    assert names["/robots/state"] == "netswarm.RobotStates"


def test_logged_sends_deliveries_and_losses_equal_channel_counters(recorded: tuple[Path, RunResult]) -> None:
    path, result = recorded
    sent = delivered = 0
    lost: Counter[int] = Counter()
    for topic, _, _, msg in decoded_messages(path):
        if topic == "/radio/packets":
            sent += len(msg.hello_t_s)
            delivered += len(msg.delivery_receiver)
            assert sum(msg.hello_delivered) == len(msg.delivery_receiver)
            lost.update(msg.loss_reason)
    c = result.counters
    assert sent == c.sent and delivered == c.delivered
    assert lost[1] == c.lost_channel and lost[2] == c.lost_receiver_failed and lost[0] == c.near_out_of_range
    assert delivered + lost[1] + lost[2] == c.in_range
    assert c.lost_channel > 0  # the scenario's loss model really produced losses to count


def test_log_times_are_epoch_plus_sim_time_and_never_go_back(recorded: tuple[Path, RunResult]) -> None:
    path, result = recorded
    with path.open("rb") as fh:
        times = [m.log_time for _, _, m in make_reader(fh).iter_messages(log_time_order=False)]
    assert times == sorted(times)
    assert times[0] == EPOCH_NS == to_ns(0.0)
    assert times[-1] == to_ns(result.metrics.sim_time_s)


def test_robot_state_has_one_row_per_robot_with_its_id(recorded: tuple[Path, RunResult]) -> None:
    path, result = recorded
    last: Any = None
    for topic, _, _, msg in decoded_messages(path):
        if topic == "/robots/state":
            assert [r.id for r in msg.robots] == list(range(5))
            last = msg
    assert last is not None and last.t_s == result.metrics.sim_time_s
    for r in last.robots:
        assert (r.x_m, r.y_m, r.z_m) == tuple(result.final_positions[r.id])


def test_every_delivery_keeps_its_own_send_time_and_latency(recorded: tuple[Path, RunResult]) -> None:
    path, _ = recorded
    for topic, _, log_time, msg in decoded_messages(path):
        if topic == "/radio/packets" and len(msg.delivery_receiver):
            assert all(t <= msg.t_s for t in msg.delivery_sent_t_s)
            assert all(0.01 <= lat <= 0.08 for lat in msg.delivery_latency_s)
            assert log_time == to_ns(msg.t_s)


def test_metadata_reproduces_the_scenario_seed_version_and_command(recorded: tuple[Path, RunResult]) -> None:
    path, result = recorded
    meta = read_metadata(path)
    assert meta["complete"] == "true" and meta["end_reason"] == "finished"
    assert parse_scenario(tomllib.loads(meta["scenario_toml"])) == result.scenario
    assert meta["seed"] == str(result.seed) and meta["version"] == result.version
    assert meta["command"] == '["netswarm", "run", "test"]'
    assert int(meta["epoch_ns"]) == EPOCH_NS


def test_file_passes_mcap_doctor(recorded: tuple[Path, RunResult]) -> None:
    path, _ = recorded
    tool = Path(sys.executable).with_name("pymcap-cli")
    if not tool.exists():
        pytest.skip("pymcap-cli is not installed next to this Python")
    out = subprocess.run([str(tool), "doctor", str(path)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "passed MCAP doctor checks" in out.stdout.replace("\n", " ")


class _Interrupt:
    def __call__(self, now: float, total: float) -> None:
        if now >= 20.0:
            raise KeyboardInterrupt


def test_interrupted_run_keeps_a_valid_file_marked_incomplete(tmp_path: Path) -> None:
    target = tmp_path / "cut.mcap"
    sc = small_scenario()
    with pytest.raises(KeyboardInterrupt), McapRecorder(sc, sc.seed, path=target) as rec:
        run(sc, recorder=rec, progress=_Interrupt())
    kept = incomplete_path(target)
    assert not target.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [kept.name]
    meta = read_metadata(kept)
    assert meta["complete"] == "false" and meta["end_reason"] == "interrupted"
    topics = Counter(topic for topic, _, _, _ in decoded_messages(kept))
    assert topics["/robots/state"] == 41  # steps at 0, 0.5, ..., 20 s


def test_unusable_path_is_refused_before_the_run(tmp_path: Path) -> None:
    sc = small_scenario()
    with pytest.raises(RecordingError, match="does not exist") as info:
        McapRecorder(sc, sc.seed, path=tmp_path / "missing" / "x.mcap")
    assert info.value.bad_input


def test_full_disk_stops_the_run_and_removes_the_partial_file(tmp_path: Path) -> None:
    target = tmp_path / "full.mcap"
    sc = small_scenario(run={"max_time_s": 400.0})
    rec = McapRecorder(sc, sc.seed, path=target)
    assert rec._file is not None
    rec._file.fh = FullDisk(rec._file.fh, 200_000)  # type: ignore[assignment]
    with pytest.raises(RecordingError, match="No space left") as info, rec:
        run(sc, recorder=rec)
    assert not info.value.bad_input
    assert list(tmp_path.iterdir()) == []


def test_same_run_gives_byte_identical_files(tmp_path: Path) -> None:
    sc = small_scenario(run={"max_time_s": 30.0})
    paths = [tmp_path / "a.mcap", tmp_path / "b.mcap"]
    for p in paths:
        with McapRecorder(sc, sc.seed, path=p, command=["same"]) as rec:
            run(sc, recorder=rec)
    assert paths[0].read_bytes() == paths[1].read_bytes()


def test_sigterm_finishes_the_log_as_incomplete_and_exits_130(tmp_path: Path) -> None:
    netswarm = Path(sys.executable).with_name("netswarm")
    if not netswarm.exists():
        pytest.skip("the netswarm entry point is not installed next to this Python")
    scenario = tmp_path / "long.toml"
    scenario.write_text('name = "long"\n[swarm]\nn_robots = 5\n[run]\nmax_time_s = 3000.0\n')
    target = tmp_path / "long.mcap"
    proc = subprocess.Popen([str(netswarm), "run", str(scenario), "--quiet", "--out", str(tmp_path),
                             "--mcap", str(target), "--live", "--port", "0", "--speed", "100"],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    while not any(p.suffix == ".tmp" for p in tmp_path.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    kept = incomplete_path(target)
    assert read_metadata(kept)["complete"] == "false"
    assert not target.exists() and not list(tmp_path.glob("*.tmp")) and not list(tmp_path.glob(".*.tmp"))
    assert f"incomplete log kept as {kept}" in err


def test_log_history_keeps_the_newest_lines_and_counts_them_all() -> None:
    history = LogHistory(keep=3)
    for k in range(5):
        msg = json.loads(history.add(1.5 * k, f"line {k}"))
    assert msg["lines"] == 5 and msg["t_s"] == 6.0
    assert msg["entries"] == [{"n": 5, "t_s": 6.0, "text": "line 4"}, {"n": 4, "t_s": 4.5, "text": "line 3"},
                              {"n": 3, "t_s": 3.0, "text": "line 2"}]


def test_summary_ratios_are_absent_until_defined_then_numbers(recorded: tuple[Path, RunResult]) -> None:
    # Before any HELLO was in range there is no delivery ratio, and with empty tables no entry age:
    # the field is absent (a gap in the plot), never a made-up 1.0 or 0 s.
    path, _ = recorded
    summaries = [m for topic, _, _, m in decoded_messages(path) if topic == "/swarm/summary"]
    first, last = min(summaries, key=lambda m: m["t_s"]), max(summaries, key=lambda m: m["t_s"])
    assert "delivery_ratio" not in first and "table_age_mean_s" not in first
    assert 0.0 < last["delivery_ratio"] <= 1.0 and last["table_age_max_s"] >= last["table_age_mean_s"] > 0.0
