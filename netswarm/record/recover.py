"""Recovering a recording cut short: an MCAP without its end becomes a readable MCAP again.

A run killed during ``netswarm run --mcap`` (SIGKILL, power loss) leaves its hidden temporary file
(``.run.mcap.XXXXXXXX.tmp``): a valid start, complete chunks, then an unfinished chunk and no summary or
footer, so no reader opens it. :func:`recover` reads such a file (or any truncated MCAP) record by
record with the ``mcap`` package's own record parsers, checking each chunk's CRC, copies every schema,
channel, message, metadata record and attachment it can read into a fresh file written by ``mcap``'s
writer (zstd chunks, indexes, summary), and stops at the first record it cannot read. Of an unfinished
or cut chunk it keeps every whole record that its compressed bytes yield.

The run's ``netswarm.start`` record (written first by the recorder) is copied like any metadata, so the
result reads as a netswarm log marked incomplete; a ``netswarm.recovered`` record says where the file
came from and what was lost. The output is written under a temporary name and renamed into place.
"""

from __future__ import annotations

import os
import re
import struct
import tempfile
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Any, BinaryIO

from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, DataEnd, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from netswarm.outputs import new_file_mode
from netswarm.record.errors import LogError, RecordingError
from netswarm.record.schemas import MCAP_MAGIC, RECOVERY_RECORD, START_RECORD
from netswarm.version import __version__

__all__ = ["Recovery", "default_output", "recover"]

_RECORD_HEAD = 9  # opcode (1 byte) + record length (8 bytes)
# The recorder's temporary name: "." + target name + "." + mkstemp's 8 random characters + ".tmp".
_TEMP_NAME = re.compile(r"^\.(?P<target>.+)\.[A-Za-z0-9_]{8}\.tmp$")


@dataclass
class Recovery:
    """What :func:`recover` read and wrote."""

    source: Path
    output: Path
    messages: int = 0
    channels: int = 0
    read_bytes: int = 0  # the input's bytes up to the end of the last record read whole
    source_bytes: int = 0
    stopped: str = ""  # why reading stopped before the input's end ("" when it reached the footer)
    salvaged: int = 0  # messages taken from an unfinished or cut chunk
    dropped: int = 0  # messages whose channel was never seen (not copied)
    identified: bool = False  # the input holds netswarm's start record

    @property
    def lost_bytes(self) -> int:
        return self.source_bytes - self.read_bytes


def default_output(source: Path) -> Path:
    """``.run.mcap.abcd1234.tmp`` -> ``run.recovered.mcap``; ``cut.mcap`` -> ``cut.recovered.mcap``."""
    m = _TEMP_NAME.match(source.name)
    target = Path(m["target"]) if m else source
    stem = target.stem if target.suffix else target.name
    return source.with_name(f"{stem}.recovered.mcap")


class _Copier:
    """Copies records into a fresh writer, renumbering schemas and channels."""

    def __init__(self, writer: Writer, report: Recovery) -> None:
        self.w = writer
        self.report = report
        self.schemas: dict[int, int] = {0: 0}
        self.channels: dict[int, int] = {}

    def add(self, record: Any) -> None:
        w = self.w
        if isinstance(record, Schema):
            if record.id not in self.schemas:
                self.schemas[record.id] = w.register_schema(record.name, record.encoding, record.data)
        elif isinstance(record, Channel):
            if record.id not in self.channels and record.schema_id in self.schemas:
                self.channels[record.id] = w.register_channel(
                    record.topic, record.message_encoding, self.schemas[record.schema_id],
                    dict(record.metadata))
        elif isinstance(record, Message):
            channel = self.channels.get(record.channel_id)
            if channel is None:
                self.report.dropped += 1
                return
            w.add_message(channel, record.log_time, record.data, record.publish_time, record.sequence)
            self.report.messages += 1
        elif isinstance(record, Metadata):
            w.add_metadata(record.name, dict(record.metadata))
            self.report.identified |= record.name == START_RECORD
        elif isinstance(record, Attachment):
            w.add_attachment(record.create_time, record.log_time, record.name, record.media_type,
                             record.data)


def _parse(opcode: int, body: bytes) -> list[Any]:
    """The records of one whole top-level record (a chunk's inner records), CRCs checked."""
    framed = BytesIO(struct.pack("<BQ", opcode, len(body)) + body)
    out: list[Any] = []
    try:
        for record in StreamReader(framed, skip_magic=True, validate_crcs=True).records:
            out.append(record)
    except EndOfFile:  # the one record is read; there is no next
        pass
    return out


def _whole_records(data: bytes) -> bytes:
    """The longest prefix of a chunk's uncompressed records that ends on a record boundary."""
    pos = 0
    while pos + _RECORD_HEAD <= len(data):
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        if pos + _RECORD_HEAD + length > len(data):
            break
        pos += _RECORD_HEAD + length
    return data[:pos]


def _salvage_chunk(body: bytes) -> list[Any]:
    """The whole records inside an unfinished or cut chunk: decompress what is there, keep what parses."""
    # Chunk fields: start time, end time, uncompressed size (u64 each), CRC (u32), compression (u32
    # length + name), data length (u64: u64::MAX while unfinished), data. Chunk.read would trust the
    # data length, so the fixed part is taken apart here.
    fixed = 8 + 8 + 8 + 4
    if len(body) < fixed + 4:
        return []
    (name_len,) = struct.unpack_from("<I", body, fixed)
    data_at = fixed + 4 + name_len + 8
    if len(body) < data_at:
        return []
    try:
        compression = body[fixed + 4:fixed + 4 + name_len].decode()
    except UnicodeDecodeError:
        return []
    data = body[data_at:]
    try:
        if compression == "zstd":
            import zstandard

            data = zstandard.ZstdDecompressor().decompressobj().decompress(data)
        elif compression == "lz4":
            import lz4.frame

            data = lz4.frame.LZ4FrameDecompressor().decompress(data)
        elif compression != "":
            return []
    except Exception:  # a corrupt compressed stream: nothing usable
        return []
    whole = _whole_records(data)
    partial = Chunk(compression="", data=whole, message_start_time=0, message_end_time=0,
                    uncompressed_crc=0, uncompressed_size=len(whole))
    try:
        return list(breakup_chunk(partial, validate_crc=False))
    except Exception:
        return []


def _name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower()
    except ValueError:
        return f"opcode {opcode}"


def _copy(fh: BinaryIO, size: int, copier: _Copier, report: Recovery) -> None:
    """Copy every readable record of the data section; stop at its end or at the first unreadable one."""
    pos = len(MCAP_MAGIC)
    header_seen = False
    while True:
        head = fh.read(_RECORD_HEAD)
        if not head:
            report.stopped = f"no footer: the file ends after record data at byte {pos:,}"
            return
        if len(head) < _RECORD_HEAD:
            report.stopped = f"cut inside a record header at byte {pos:,}"
            return
        opcode, length = struct.unpack("<BQ", head)
        if not header_seen and opcode != Opcode.HEADER:
            raise LogError("the first record is not an MCAP header")
        header_seen = True
        if length > size - pos - _RECORD_HEAD:
            what = "an unfinished" if length == 2**64 - 1 else "a cut"
            report.stopped = f"{what} {_name(opcode)} record at byte {pos:,}"
            if opcode == Opcode.CHUNK:
                records = _salvage_chunk(fh.read(size - pos - _RECORD_HEAD))
                before = report.messages
                for record in records:
                    copier.add(record)
                report.salvaged = report.messages - before
            return
        body = fh.read(length)
        try:
            records = _parse(opcode, body)
        except Exception as err:  # CRC mismatch, undecodable chunk, corrupt record
            report.stopped = f"unreadable {_name(opcode)} record at byte {pos:,} ({err})"
            return
        pos += _RECORD_HEAD + length
        report.read_bytes = pos
        for record in records:
            if isinstance(record, DataEnd | Footer):
                report.read_bytes = size
                return  # the data section is whole; the summary is rebuilt by the writer
            if isinstance(record, Header):
                continue
            copier.add(record)


def _header(fh: BinaryIO, path: Path) -> Header:
    magic = fh.read(len(MCAP_MAGIC))
    if magic != MCAP_MAGIC:
        raise LogError(f"{path}: not an MCAP file (it does not start with the MCAP magic)")
    head = fh.read(_RECORD_HEAD)
    if len(head) < _RECORD_HEAD:
        raise LogError(f"{path}: MCAP file cut before its header record: nothing to recover")
    opcode, length = struct.unpack("<BQ", head)
    records = _parse(opcode, fh.read(length)) if opcode == Opcode.HEADER and length < 2**20 else []
    if not records or not isinstance(records[0], Header):
        raise LogError(f"{path}: MCAP file without a readable header record: nothing to recover")
    fh.seek(len(MCAP_MAGIC))
    header: Header = records[0]
    return header


def recover(source: Path, output: Path) -> Recovery:
    """Copy what ``source`` holds into a valid MCAP at ``output`` (see the module docstring)."""
    report = Recovery(source=source, output=output)
    if output.exists() and output.resolve() == source.resolve():
        raise LogError(f"{output}: the output would overwrite the file being recovered")
    try:
        fh = source.open("rb")
    except OSError as err:
        raise LogError(f"{source}: cannot read ({err.strerror})") from None
    with fh:
        report.source_bytes = size = os.fstat(fh.fileno()).st_size
        header = _header(fh, source)
        try:
            tfd, tmp = tempfile.mkstemp(prefix=f".{output.name}.", suffix=".tmp", dir=output.parent)
        except OSError as err:
            raise LogError(f"{output.parent}: cannot write ({err.strerror})") from None
        try:
            os.chmod(tmp, new_file_mode())
            with os.fdopen(tfd, "wb") as out:
                writer = Writer(out, compression=CompressionType.ZSTD, use_summary_offsets=False)
                library = f"{header.library} (recovered by netswarm {__version__})".strip()
                writer.start(profile=header.profile, library=library)
                copier = _Copier(writer, report)
                _copy(fh, size, copier, report)
                report.channels = len(copier.channels)
                writer.add_metadata(RECOVERY_RECORD, {
                    "source": source.name, "source_bytes": str(size), "read_bytes": str(report.read_bytes),
                    "messages": str(report.messages), "salvaged_messages": str(report.salvaged),
                    "dropped_messages": str(report.dropped),
                    "stopped": report.stopped or "at the footer (nothing lost)",
                    "recovered_by": f"netswarm {__version__}",
                })
                writer.finish()  # type: ignore[no-untyped-call]
            os.replace(tmp, output)
        except OSError as err:  # a full disk while writing the copy
            Path(tmp).unlink(missing_ok=True)
            raise RecordingError(f"recover: cannot write {output} ({err.strerror or err})") from None
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    return report
