"""The live view: Foxglove WebSocket clients of either subprotocol subscribe and receive scene and state."""

from __future__ import annotations

import json
import struct
import threading
from pathlib import Path
from typing import Any

import pytest
import websocket

from netswarm.record.errors import RecordingError
from netswarm.record.live_bridge import (
    LEGACY_SUBPROTOCOL,
    SDK_SUBPROTOCOL,
    offered_subprotocols,
    rewrite_request,
    rewrite_response,
)
from netswarm.record.mcap_sink import LiveOptions, McapRecorder
from netswarm.sim import run
from tests.recording import small_scenario

_REQUEST = (b"GET / HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n")


@pytest.mark.parametrize(("offered", "negotiated"), [
    ([SDK_SUBPROTOCOL], SDK_SUBPROTOCOL),                          # Foxglove with the SDK
    ([LEGACY_SUBPROTOCOL], LEGACY_SUBPROTOCOL),                    # Lichtblick, Foxglove before the SDK
    ([LEGACY_SUBPROTOCOL, SDK_SUBPROTOCOL], SDK_SUBPROTOCOL),      # a client that speaks both
])
def test_websocket_client_of_either_subprotocol_subscribes_and_receives_scene_and_robot_state(
        offered: list[str], negotiated: str) -> None:
    sc = small_scenario(run={"max_time_s": 20.0})
    rec = McapRecorder(sc, sc.seed, live=LiveOptions(host="127.0.0.1", port=0, speed=40.0))
    port = rec.live_port
    assert port
    ws = websocket.create_connection(f"ws://127.0.0.1:{port}", subprotocols=offered, timeout=10)
    try:
        assert ws.getsubprotocol() == negotiated
        info = json.loads(ws.recv())
        assert info["op"] == "serverInfo" and info["name"] == "netswarm"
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
        assert set(got) == {1, 2}
        assert got[1][1] and got[2][1]
    finally:
        ws.close()
        rec.close(complete=True)


def test_a_client_offering_no_foxglove_subprotocol_is_still_refused() -> None:
    sc = small_scenario()
    rec = McapRecorder(sc, sc.seed, live=LiveOptions(port=0, speed=0.0))
    try:
        with pytest.raises(websocket.WebSocketBadStatusException, match="400"):
            websocket.create_connection(f"ws://127.0.0.1:{rec.live_port}", subprotocols=["chat.v2"],
                                        timeout=10)
    finally:
        rec.close(complete=True)


def test_handshake_rewrite_offers_the_sdk_name_for_the_old_one_and_renames_the_answer_back() -> None:
    head = _REQUEST + b"Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n"
    forwarded, answer = rewrite_request(head)
    assert answer == LEGACY_SUBPROTOCOL
    assert offered_subprotocols(forwarded) == [SDK_SUBPROTOCOL]
    assert forwarded.endswith(b"\r\n\r\n") and forwarded.count(b"\r\n\r\n") == 1
    assert forwarded.replace(b"Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n", b"") == _REQUEST + b"\r\n"
    response = (b"HTTP/1.1 101 Switching Protocols\r\nupgrade: websocket\r\nconnection: Upgrade\r\n"
                b"sec-websocket-protocol: foxglove.sdk.v1\r\n"
                b"sec-websocket-accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\n\r\n")
    renamed = rewrite_response(response, answer)
    assert b"Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n" in renamed
    assert renamed.replace(b"Sec-WebSocket-Protocol: foxglove.websocket.v1",
                           b"sec-websocket-protocol: foxglove.sdk.v1") == response
    refused = b"HTTP/1.1 400 Bad Request\r\ncontent-length: 0\r\n\r\n"
    assert rewrite_response(refused, LEGACY_SUBPROTOCOL) == refused


@pytest.mark.parametrize("protocols", [
    b"Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n",
    b"Sec-WebSocket-Protocol: foxglove.websocket.v1, foxglove.sdk.v1\r\n",
    b"Sec-WebSocket-Protocol: foxglove.websocket.v1\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n",
    b"Sec-WebSocket-Protocol: chat.v2\r\n",
    b"",
])
def test_handshake_rewrite_leaves_every_other_request_as_it_is(protocols: bytes) -> None:
    head = _REQUEST + protocols + b"\r\n"
    assert rewrite_request(head) == (head, None)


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
