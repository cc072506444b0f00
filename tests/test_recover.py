"""Files after a crash: the run is identified from the file's start, a killed run's temporary file is
recovered by ``netswarm recover`` into a log that ``info`` and ``metrics`` read as incomplete, metrics of
a log cut before the run's end leave what it cannot know undefined, and a failed or interrupted write
leaves one line on stderr and a whole file (or none)."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Header, Metadata
from mcap.stream_reader import StreamReader

import netswarm
from netswarm.cli import EXIT_BAD_INPUT, main
from netswarm.record.mcap_sink import McapRecorder
from netswarm.record.recover import default_output, recover
from netswarm.record.replay import UNKNOWN_BEFORE_END, metrics_from_log, read_metadata
from netswarm.sim import run
from tests.recording import FullDisk, decoded_messages, metrics_equal, small_scenario

ROOT = Path(netswarm.__file__).resolve().parents[1]
CLI = "import sys; from netswarm.cli import main; raise SystemExit(main(sys.argv[1:]))"


def _env() -> dict[str, str]:
    """The environment of a subprocess that imports this checkout's netswarm."""
    path = os.environ.get("PYTHONPATH", "")
    return dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{path}" if path else str(ROOT))


@pytest.fixture(scope="module")
def complete_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "whole.mcap"
    sc = small_scenario()
    with McapRecorder(sc, sc.seed, path=path, command=["netswarm", "run", "t"]) as rec:
        run(sc, recorder=rec)
    return path


def _counts(path: Path) -> Counter[str]:
    return Counter(topic for topic, _, _, _ in decoded_messages(path))


# ------------------------------------------------------------------------------- the start record
def test_the_run_is_identified_by_the_first_record_after_the_header(complete_log: Path) -> None:
    with complete_log.open("rb") as fh:
        records = iter(StreamReader(fh).records)
        first, second = next(records), next(records)
    assert isinstance(first, Header) and isinstance(second, Metadata)
    assert second.name == "netswarm.start"
    sc = small_scenario()
    ident = second.metadata
    assert ident["scenario_name"] == sc.name and ident["seed"] == str(sc.seed)
    assert ident["version"] == netswarm.__version__ and ident["start_ns"] == ident["epoch_ns"]
    assert json.loads(ident["scenario_json"]) == sc.model_dump(mode="json")
    assert "complete" not in ident  # how the run ends is only known at close
    meta = read_metadata(complete_log)  # the closing record still wins for a whole file
    assert meta["complete"] == "true" and meta["end_reason"] == "finished"


# ------------------------------------------------------------------------------- a real SIGKILL
LONG_TOML = """\
name = "killed"
seed = 7
[swarm]
n_robots = 10
[path]
kind = "line"
length_m = 10000.0
[run]
max_time_s = 3000.0
"""


def test_a_killed_run_is_recovered_into_an_incomplete_log_that_info_and_metrics_read(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "killed.toml"
    scenario.write_text(LONG_TOML)
    target = tmp_path / "run.mcap"
    proc = subprocess.Popen([sys.executable, "-c", CLI, "run", str(scenario), "--quiet", "--out",
                             str(tmp_path), "--mcap", str(target)], env=_env(), stderr=subprocess.PIPE)
    try:
        # Past the start record and at least one whole chunk (the first is ~200 kB compressed).
        deadline = time.monotonic() + 90
        tmp: Path | None = None
        while time.monotonic() < deadline and proc.poll() is None:
            tmps = list(tmp_path.glob(".run.mcap.*.tmp"))
            if tmps and tmps[0].stat().st_size > 150_000:
                tmp = tmps[0]
                break
            time.sleep(0.02)
        assert tmp is not None, f"no temporary file grew (exit {proc.poll()})"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert not target.exists() and tmp.exists()

    # The temporary file itself is no MCAP a reader opens; the error points to the way out.
    assert main(["info", str(tmp)]) == EXIT_BAD_INPUT
    assert "netswarm recover" in capsys.readouterr().err

    assert main(["recover", str(tmp)]) == 0
    out = tmp_path / "run.recovered.mcap"
    said = capsys.readouterr()
    assert said.err == "" and f"into {out}" in said.out and "; stopped at " in said.out
    counts = _counts(out)  # every recovered message decodes with its schema
    recovered = sum(counts.values())
    assert recovered > 0 and f"recovered {recovered:,} messages" in said.out
    # A step logs its packets before its robot states; the cut may fall between the two.
    assert counts["/robots/state"] > 10 and 0 <= counts["/radio/packets"] - counts["/robots/state"] <= 1

    assert main(["info", str(out)]) == 0
    info = capsys.readouterr().out
    assert "complete    false  (cut short" in info and "run         killed  seed 7" in info
    assert [ln.split() for ln in info.splitlines() if ln.lstrip().startswith("total")] == [
        ["total", f"{recovered:,}"]]

    assert main(["metrics", str(out), "--json"]) == 0
    said = capsys.readouterr()
    printed = json.loads(said.out)
    assert printed["complete"] is False and printed["seed"] == 7 and printed["scenario"] == "killed"
    assert "incomplete" in said.err and "before the run did" in said.err
    m = printed["metrics"]
    assert m["packets_sent"] > 0 and m["sim_time_s"] > 0
    assert all(m[k] is None for k in UNKNOWN_BEFORE_END)

    # The other route, pymcap-cli's recover, gives a file netswarm reads too: the start record is copied.
    tool = Path(sys.executable).with_name("pymcap-cli")
    if tool.exists():
        other = tmp_path / "pymcap.mcap"
        subprocess.run([str(tool), "recover", str(tmp), "-o", str(other)], capture_output=True, timeout=120)
        assert read_metadata(other)["seed"] == "7" and read_metadata(other)["complete"] == "false"


# ------------------------------------------------------------------------------- recover itself
def test_recovering_a_whole_log_keeps_every_message_and_the_same_metrics(complete_log: Path,
                                                                         tmp_path: Path) -> None:
    out = tmp_path / "copy.mcap"
    rep = recover(complete_log, out)
    assert rep.stopped == "" and rep.lost_bytes == 0
    assert _counts(out) == _counts(complete_log)
    a, b = metrics_from_log(complete_log), metrics_from_log(out)
    assert b.complete and b.unknown == ()
    assert metrics_equal(a.metrics.as_dict(), b.metrics.as_dict())


def test_recover_keeps_the_whole_messages_of_a_chunk_cut_in_the_middle(complete_log: Path,
                                                                       tmp_path: Path) -> None:
    data = complete_log.read_bytes()
    with complete_log.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    chunk = max(summary.chunk_indexes, key=lambda c: c.chunk_length)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:chunk.chunk_start_offset + chunk.chunk_length // 2])
    rep = recover(cut, tmp_path / "out.mcap")
    total = sum(_counts(complete_log).values())
    got = sum(_counts(tmp_path / "out.mcap").values())
    assert rep.salvaged > 0 and "a cut chunk record" in rep.stopped
    assert 0 < got < total and got == rep.messages
    assert read_metadata(tmp_path / "out.mcap")["complete"] == "false"


def test_recover_names_its_output_after_the_run_and_refuses_to_overwrite(
        complete_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert default_output(Path("/d/.run.mcap.ab_12cd9.tmp")) == Path("/d/run.recovered.mcap")
    assert default_output(Path("/d/cut.mcap")) == Path("/d/cut.recovered.mcap")
    existing = tmp_path / "taken.mcap"
    existing.write_bytes(b"keep me")
    assert main(["recover", str(complete_log), "-o", str(existing)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exists" in err
    assert existing.read_bytes() == b"keep me"


def test_recover_of_a_file_that_is_not_mcap_is_bad_input_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bogus = tmp_path / "x.mcap"
    bogus.write_bytes(b"not an mcap file at all")
    assert main(["recover", str(bogus)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not an MCAP file" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.mcap"]


# ------------------------------------------------------------------------------- metrics of a cut log
def test_metrics_of_a_log_cut_after_some_arrivals_claim_no_arrival_or_travel_time(tmp_path: Path) -> None:
    sc = small_scenario()
    # When the robots arrive, from an unrecorded run of the same scenario: cut the log after the first.
    first = run(sc)
    arrive_at = np.sort(first.arrival_times_s + first.metrics.init_time_s)
    assert arrive_at[0] < arrive_at[-1], "the case needs arrivals at different rounds"
    cut_s = float(arrive_at[0])

    def cut(now: float, total: float) -> None:
        if now >= cut_s:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt), McapRecorder(sc, sc.seed, path=tmp_path / "c.mcap") as rec:
        run(sc, recorder=rec, progress=cut)
    lm = metrics_from_log(tmp_path / "c.incomplete.mcap")
    arrived = [e for t, _, _, e in decoded_messages(tmp_path / "c.incomplete.mcap")
               if t == "/events" and e["kind"] == "arrived"]
    assert 0 < len(arrived) < sc.swarm.n_robots  # some arrivals are in the log, not all
    d = lm.as_dict()
    assert lm.unknown == UNKNOWN_BEFORE_END
    assert d["travel_time_s"] is None and d["arrived_fraction"] is None and d["timed_out"] is None
    assert d["packets_sent"] > 0 and d["sim_time_s"] == lm.recorded_until_s == cut_s


# ------------------------------------------------------------------------------- failed writes


SHORT_TOML = LONG_TOML.replace("10000.0", "1500.0").replace("n_robots = 10", "n_robots = 5")
NO_SPACE = "netswarm: error: --mcap: write failed (No space left on device)\n"


@pytest.mark.parametrize("limit", [1_000, 200_000], ids=["at_the_start_record", "mid_run"])
def test_a_full_disk_prints_exactly_one_line_on_stderr_and_leaves_no_file(
        tmp_path: Path, limit: int, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
        caplog: pytest.LogCaptureFixture) -> None:
    from netswarm.record import streams

    wrap = streams.GuardedFile.__init__
    monkeypatch.setattr(streams.GuardedFile, "__init__", lambda self, fh: wrap(self, FullDisk(fh, limit)))
    scenario = tmp_path / "s.toml"
    scenario.write_text(SHORT_TOML)
    out = tmp_path / "out"
    out.mkdir()
    caplog.set_level(logging.WARNING)  # what logging prints to stderr when nothing is configured
    assert main(["run", str(scenario), "--quiet", "--out", str(out), "--mcap", str(out / "f.mcap")]) == 1
    assert capsys.readouterr().err == NO_SPACE
    # Outside pytest such a record reaches stderr through logging's last-resort handler: none may pass.
    assert [r.getMessage()[:80] for r in caplog.records if r.name.startswith("foxglove")] == []
    assert list(out.iterdir()) == []


class _SignalsWhileClosing:
    """A writer stand-in that receives Ctrl-C just as the closing record is written."""

    def __init__(self, writer: Any) -> None:
        self.writer = writer

    def write_metadata(self, name: str, metadata: dict[str, str]) -> None:
        os.kill(os.getpid(), signal.SIGINT)
        self.writer.write_metadata(name, metadata)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.writer, name)


def test_ctrl_c_while_the_file_is_finished_still_leaves_it_whole_under_its_name(tmp_path: Path) -> None:
    sc = small_scenario(run={"max_time_s": 20.0})
    target = tmp_path / "r.mcap"
    rec = McapRecorder(sc, sc.seed, path=target)
    # Python's Ctrl-C handler, whatever this process inherited: a suite started in the background (nohup,
    # a shell's &) starts with SIGINT ignored, and the interrupt would never arrive.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt), rec:
            run(sc, recorder=rec)
            rec._writer = _SignalsWhileClosing(rec._writer)
    finally:
        signal.signal(signal.SIGINT, previous)
    # Leaving the block normally began the close; the interrupt came after the file was finished.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.mcap"]
    assert read_metadata(target)["complete"] == "true"
