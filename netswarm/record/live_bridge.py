"""The live view's front door: one WebSocket port that speaks both Foxglove subprotocols.

foxglove-sdk's server (0.30.3, the newest release) accepts only the ``foxglove.sdk.v1`` subprotocol and
answers a client that offers only ``foxglove.websocket.v1`` — Lichtblick, and Foxglove releases from
before the SDK — with HTTP 400. The two are the same protocol on the wire (JSON ``serverInfo``,
``advertise``, ``subscribe``; binary message data); only the name negotiated in the WebSocket
handshake differs. So the SDK server listens on a free loopback port, and :class:`SubprotocolBridge`
listens where the user asked (``--host``/``--port``), forwards each connection to it, and touches only
the handshake:

* a request that offers ``foxglove.sdk.v1`` (with or without the old name) is forwarded unchanged;
* a request that offers ``foxglove.websocket.v1`` but not ``foxglove.sdk.v1`` is forwarded offering
  ``foxglove.sdk.v1`` instead, and the server's ``101 Switching Protocols`` answer is given back naming
  ``foxglove.websocket.v1``, the name the client asked for (``Sec-WebSocket-Accept`` depends only on
  the key, so it stays valid);
* anything else is forwarded unchanged, and the SDK server refuses it as it always did.

After the handshake the bytes of both directions are copied as they are. The bridge runs an asyncio
loop in one daemon thread, so the simulation thread never waits on a viewer; the SDK server keeps its
own per-client queues, so a slow viewer cannot stall the run either.
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
import threading

__all__ = ["LEGACY_SUBPROTOCOL", "SDK_SUBPROTOCOL", "SubprotocolBridge", "rewrite_request",
           "rewrite_response"]

SDK_SUBPROTOCOL = "foxglove.sdk.v1"
LEGACY_SUBPROTOCOL = "foxglove.websocket.v1"
_PROTOCOL_HEADER = b"sec-websocket-protocol"
_HEAD_END = b"\r\n\r\n"
_HEAD_LIMIT = 64 * 1024  # an HTTP upgrade request is a few hundred bytes; more is not a viewer
_CHUNK = 256 * 1024


def _header_lines(head: bytes) -> tuple[bytes, list[bytes]]:
    lines = head.split(b"\r\n")
    return lines[0], [line for line in lines[1:] if line]


def _is_protocol_header(line: bytes) -> bool:
    name, sep, _ = line.partition(b":")
    return bool(sep) and name.strip().lower() == _PROTOCOL_HEADER


def offered_subprotocols(head: bytes) -> list[str]:
    """The subprotocols a WebSocket upgrade request offers, in its order (every such header line)."""
    _, headers = _header_lines(head)
    offered: list[str] = []
    for line in headers:
        if _is_protocol_header(line):
            value = line.partition(b":")[2].decode("latin-1")
            offered += [token.strip() for token in value.split(",") if token.strip()]
    return offered


def rewrite_request(head: bytes) -> tuple[bytes, str | None]:
    """The request head to forward to the SDK server, and the subprotocol to name in the answer.

    ``head`` is the whole request head up to and including the blank line. The second value is None
    when the request goes through unchanged (so does the answer).
    """
    offered = offered_subprotocols(head)
    if SDK_SUBPROTOCOL in offered or LEGACY_SUBPROTOCOL not in offered:
        return head, None
    first, headers = _header_lines(head)
    kept = [line for line in headers if not _is_protocol_header(line)]
    kept.append(b"Sec-WebSocket-Protocol: " + SDK_SUBPROTOCOL.encode())
    return b"\r\n".join([first, *kept]) + _HEAD_END, LEGACY_SUBPROTOCOL


def rewrite_response(head: bytes, answer: str) -> bytes:
    """The SDK server's answer with its chosen subprotocol renamed to ``answer`` (101 answers only)."""
    status, headers = _header_lines(head)
    if b" 101 " not in status + b" ":
        return head
    out = [b"Sec-WebSocket-Protocol: " + answer.encode() if _is_protocol_header(line) else line
           for line in headers]
    return b"\r\n".join([status, *out]) + _HEAD_END


class SubprotocolBridge:
    """Listens on ``host:port`` and forwards every connection to ``127.0.0.1:backend_port``.

    The listening socket is bound in the constructor, so a busy port or an unknown host raises
    ``OSError`` there, before any work; :meth:`start` then serves in a daemon thread until :meth:`stop`.
    """

    def __init__(self, host: str, port: int, backend_port: int) -> None:
        self.backend_port = backend_port
        family = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)[0][0]
        self._sock = socket.create_server((host, port), family=family)
        self._sock.setblocking(False)
        self.port: int = int(self._sock.getsockname()[1])
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stopping: asyncio.Event | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._tasks: set[asyncio.Task[None]] = set()

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="netswarm-live-bridge", daemon=True)
        self._thread.start()
        self._ready.wait(timeout=10.0)

    def stop(self) -> None:
        """Stop listening, close every forwarded connection, and wait for the thread to end."""
        loop, stopping = self._loop, self._stopping
        if loop is not None and stopping is not None and not loop.is_closed():
            with contextlib.suppress(RuntimeError):  # the loop has just finished by itself
                loop.call_soon_threadsafe(stopping.set)
        if self._thread is not None:
            self._thread.join(timeout=10.0)
            self._thread = None
        with contextlib.suppress(OSError):
            self._sock.close()

    # ---------------------------------------------------------------------------- the loop thread
    def _run(self) -> None:
        asyncio.run(self._serve())

    async def _serve(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stopping = asyncio.Event()
        server = await asyncio.start_server(self._accept, sock=self._sock, limit=_HEAD_LIMIT)
        self._ready.set()
        async with server:
            await self._stopping.wait()
            server.close()
            for task in list(self._tasks):
                task.cancel()
            await asyncio.gather(*self._tasks, return_exceptions=True)

    async def _accept(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        assert task is not None
        self._tasks.add(task)
        try:
            await self._forward(reader, writer)
        except (OSError, asyncio.IncompleteReadError, asyncio.LimitOverrunError):
            pass  # a viewer that went away or never spoke HTTP: nothing to report to the run
        finally:
            self._tasks.discard(task)
            with contextlib.suppress(OSError, RuntimeError):
                writer.close()

    async def _forward(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        head = await reader.readuntil(_HEAD_END)
        request, answer = rewrite_request(head)
        up_reader, up_writer = await asyncio.open_connection("127.0.0.1", self.backend_port,
                                                             limit=_HEAD_LIMIT)
        try:
            up_writer.write(request)
            response = await up_reader.readuntil(_HEAD_END)
            writer.write(rewrite_response(response, answer) if answer is not None else response)
            await writer.drain()
            pumps = [asyncio.ensure_future(_pump(reader, up_writer)),
                     asyncio.ensure_future(_pump(up_reader, writer))]
            try:
                await asyncio.wait(pumps, return_when=asyncio.FIRST_COMPLETED)
            finally:
                for pump in pumps:
                    pump.cancel()
                await asyncio.gather(*pumps, return_exceptions=True)
        finally:
            with contextlib.suppress(OSError, RuntimeError):
                up_writer.close()


async def _pump(source: asyncio.StreamReader, sink: asyncio.StreamWriter) -> None:
    """Copy ``source`` to ``sink`` until end of stream (bytes already buffered first)."""
    while True:
        data = await source.read(_CHUNK)
        if not data:
            return
        sink.write(data)
        await sink.drain()
