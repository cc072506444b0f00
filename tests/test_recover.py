"""Files after a crash: the run is identified from the file's start, a killed run's temporary file is
recovered by ``netswarm recover`` into a log that ``info`` and ``metrics`` read as incomplete, metrics of
a log cut before the run's end leave what it cannot know undefined, and a failed or interrupted write
leaves one line on stderr and a whole file (or none)."""

from __future__ import annotations

import json
import os
from collections import Counter
from pathlib import Path

import pytest
from mcap.records import Header, Metadata
from mcap.stream_reader import StreamReader

import netswarm
from netswarm.record.mcap_sink import McapRecorder
from netswarm.record.replay import UNKNOWN_BEFORE_END, metrics_from_log, read_metadata
from netswarm.sim import run
from tests.recording import decoded_messages, small_scenario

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


# ------------------------------------------------------------------------------- metrics of a cut log
def test_metrics_of_a_log_cut_after_some_arrivals_claim_no_arrival_or_travel_time(tmp_path: Path) -> None:
    sc = small_scenario()  # robots arrive at 122.0-123.0 s; cut in between

    def cut(now: float, total: float) -> None:
        if now >= 122.5:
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
    assert d["packets_sent"] > 0 and d["sim_time_s"] == lm.recorded_until_s == 122.5
