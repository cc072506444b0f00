"""The live view: a Foxglove WebSocket client on localhost subscribes and receives scene and state."""

from __future__ import annotations

import json
import struct
import threading
from pathlib import Path
from typing import Any

import pytest
import websocket

from netswarm.record.errors import RecordingError
from netswarm.record.mcap_sink import LiveOptions, McapRecorder
from netswarm.sim import run
from tests.recording import small_scenario


def test_websocket_client_receives_scene_and_robot_state_messages() -> None:
    sc = small_scenario(run={"max_time_s": 20.0})
    rec = McapRecorder(sc, sc.seed, live=LiveOptions(host="127.0.0.1", port=0, speed=40.0))
    port = rec.live_port
    assert port
    ws = websocket.create_connection(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], timeout=10)
    try:
        channels: dict[str, int] = {}
        while not {"/scene/robots", "/robots/state"} <= channels.keys():
            frame = ws.recv()
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get("op") == "advertise":
                    channels.update({c["topic"]: c["id"] for c in msg["channels"]})
        subs = {1: channels["/scene/robots"], 2: channels["/robots/state"]}
        ws.send(json.dumps({"op": "subscribe",
                            "subscriptions": [{"id": s, "channelId": c} for s, c in subs.items()]}))
        errors: list[BaseException] = []

        def simulate() -> None:
            try:
                with rec:
                    run(sc, recorder=rec)
            except BaseException as err:  # surfaced by the assertion below
                errors.append(err)

        worker = threading.Thread(target=simulate)
        worker.start()
        got: dict[int, Any] = {}
        while len(got) < 2:
            frame = ws.recv()
            if isinstance(frame, bytes) and frame[0] == 1:  # opcode 1: message data
                sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                got.setdefault(sub_id, (log_time, frame[13:]))
        worker.join(timeout=60)
        assert not errors
        assert got[1][1] and got[2][1]
    finally:
        ws.close()
        rec.close(complete=True)


def test_live_view_on_a_busy_port_is_refused_as_bad_input_and_leaves_no_file(tmp_path: Path) -> None:
    sc = small_scenario()
    first = McapRecorder(sc, sc.seed, live=LiveOptions(port=0, speed=0.0))
    try:
        port = first.live_port
        assert port
        with pytest.raises(RecordingError, match="--live") as info:
            McapRecorder(sc, sc.seed, path=tmp_path / "x.mcap", live=LiveOptions(port=port))
        assert info.value.bad_input
        assert list(tmp_path.iterdir()) == []
    finally:
        first.close(complete=True)
