"""Protocol Buffers wire format, written straight from numpy arrays.

Foxglove decodes protobuf messages against the schema embedded in the file, so netswarm can produce the
bytes itself instead of building one Python object per robot per step. Two tricks keep this fast:

* **packed columns** — a ``repeated double`` (or ``sfixed32``) field is a tag, a byte length and the
  raw little-endian values, i.e. ``array.tobytes()``;
* **fixed-layout rows** — a message whose fields are all fixed-width (``double``, ``sfixed32``,
  ``bool`` with value 0/1, strings of a known width, nested messages of the same kind) always encodes
  to the same number of bytes, with its tags and length prefixes in the same places. A ``repeated``
  field of such rows is one numpy structured array whose constant columns hold the tags: filling the
  value columns and calling ``tobytes()`` encodes every row at once. Protobuf decoders accept fields
  whose value is the default, which is what makes "always write every field" legal.

The same module builds the ``FileDescriptorSet`` that describes netswarm's own schemas (so no protobuf
compiler or runtime is needed to write files) and decodes the messages netswarm wrote, for replay.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FieldDef",
    "MessageDef",
    "RepeatedRows",
    "Row",
    "RowField",
    "decode_fields",
    "descriptor_set",
    "enc_bool",
    "enc_bytes",
    "enc_double",
    "enc_packed",
    "enc_string",
    "enc_varint_field",
    "read_rows",
    "row_message_def",
    "tag",
    "varint",
]

# Wire types.
VARINT, I64, LEN, I32 = 0, 1, 2, 5

# FieldDescriptorProto.Type values.
TYPE_DOUBLE, TYPE_BOOL, TYPE_STRING, TYPE_MESSAGE, TYPE_SFIXED32, TYPE_INT64 = 1, 8, 9, 11, 15, 3
LABEL_OPTIONAL, LABEL_REPEATED = 1, 3


def varint(value: int) -> bytes:
    """Base-128 varint of a non-negative integer."""
    if value < 0:
        value += 1 << 64  # two's complement, as protobuf encodes negative int64
    out = bytearray()
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def tag(number: int, wire_type: int) -> bytes:
    return varint((number << 3) | wire_type)


def enc_double(number: int, value: float) -> bytes:
    return tag(number, I64) + np.float64(value).tobytes()


def enc_varint_field(number: int, value: int) -> bytes:
    return tag(number, VARINT) + varint(int(value))


def enc_bool(number: int, value: bool) -> bytes:
    return tag(number, VARINT) + (b"\x01" if value else b"\x00")


def enc_bytes(number: int, data: bytes) -> bytes:
    return tag(number, LEN) + varint(len(data)) + data


def enc_string(number: int, text: str) -> bytes:
    return enc_bytes(number, text.encode("utf-8"))


def enc_packed(number: int, values: NDArray[np.generic]) -> bytes:
    """A packed repeated field from a little-endian ``<f8``, ``<i4`` or ``u1`` (bool) array.

    An empty column is omitted, as every protobuf encoder does.
    """
    if values.shape[0] == 0:
        return b""
    data = np.ascontiguousarray(values).tobytes()
    return tag(number, LEN) + varint(len(data)) + data


# ------------------------------------------------------------------------------------ fixed rows
_SCALAR = {"double": ("<f8", I64), "sfixed32": ("<i4", I32), "bool": ("u1", VARINT)}


@dataclass(frozen=True)
class RowField:
    """One field of a fixed-layout row: a scalar kind, a fixed-width string, or a nested :class:`Row`."""

    name: str
    number: int
    kind: str | Row  # "double" | "sfixed32" | "bool" | "string:<width>" | Row


@dataclass(frozen=True)
class Row:
    """A protobuf message whose encoding has the same length and layout for every value."""

    fields: tuple[RowField, ...]
    _dtype_fields: list[tuple[str, str]] = field(init=False, repr=False, compare=False)
    _consts: dict[str, bytes] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        dtype_fields: list[tuple[str, str]] = []
        consts: dict[str, bytes] = {}
        self._flatten("", dtype_fields, consts)
        object.__setattr__(self, "_dtype_fields", dtype_fields)
        object.__setattr__(self, "_consts", consts)

    def _flatten(self, prefix: str, out: list[tuple[str, str]], consts: dict[str, bytes]) -> int:
        size = 0
        for f in self.fields:
            name = prefix + f.name
            if isinstance(f.kind, Row):
                inner_size = f.kind.size
                head = tag(f.number, LEN) + varint(inner_size)
                out.append((f"_h:{name}", f"V{len(head)}"))
                consts[f"_h:{name}"] = head
                f.kind._flatten(name + ".", out, consts)
                size += len(head) + inner_size
                continue
            if f.kind.startswith("string:"):
                width = int(f.kind.split(":", 1)[1])
                head = tag(f.number, LEN) + varint(width)
                out.append((f"_h:{name}", f"V{len(head)}"))
                out.append((name, f"S{width}"))
                consts[f"_h:{name}"] = head
                size += len(head) + width
                continue
            np_type, wire = _SCALAR[f.kind]
            head = tag(f.number, wire)
            out.append((f"_h:{name}", f"V{len(head)}"))
            out.append((name, np_type))
            consts[f"_h:{name}"] = head
            size += len(head) + np.dtype(np_type).itemsize
        return size

    @property
    def size(self) -> int:
        return int(sum(np.dtype(t).itemsize for _, t in self._dtype_fields))

    def repeated(self, number: int) -> RepeatedRows:
        """This row as the elements of ``repeated <Row> <name> = number``."""
        return RepeatedRows(self, number)


class RepeatedRows:
    """A template for encoding N rows of one :class:`Row` as a repeated field, vectorised."""

    def __init__(self, row: Row, number: int) -> None:
        self.row = row
        head = tag(number, LEN) + varint(row.size)
        fields = [("_h:", f"V{len(head)}"), *row._dtype_fields]
        self.dtype = np.dtype(fields)
        template = np.zeros(1, dtype=self.dtype)
        template["_h:"] = np.void(head)
        for name, const in row._consts.items():
            template[name] = np.void(const)
        self._template = template

    def empty(self, n: int) -> NDArray[np.void]:
        """``n`` rows with every tag in place and every value zero; fill the value columns, then encode."""
        return np.repeat(self._template, n)

    def encode(self, rows: NDArray[np.void]) -> bytes:
        return rows.tobytes()

    def check(self, rows: NDArray[np.void]) -> bool:
        """Whether every row's tags and length prefixes are the ones this layout writes."""
        t = self._template
        names = self.dtype.names or ()
        return all(bool((rows[name] == t[name][0]).all()) for name in names if name.startswith("_h:"))


def read_rows(buf: bytes | memoryview, offset: int, layout: RepeatedRows, count: int) -> NDArray[np.void]:
    """``count`` fixed-layout rows starting at ``offset`` (the first row's field tag)."""
    rows = np.frombuffer(buf, dtype=layout.dtype, count=count, offset=offset)
    if not layout.check(rows):
        raise ValueError("rows do not match the expected fixed layout")
    return rows


# ------------------------------------------------------------------------------------ decoding
def _read_varint(buf: bytes | memoryview, pos: int) -> tuple[int, int]:
    result = 0
    shift = 0
    while True:
        b = buf[pos]
        pos += 1
        result |= (b & 0x7F) << shift
        if b < 0x80:
            return result, pos
        shift += 7


def decode_fields(buf: bytes | memoryview, start: int = 0,
                  stop_at: int | None = None) -> Iterator[tuple[int, int, int, int]]:
    """Yield ``(number, wire_type, value_start, value_end_or_int)`` for each top-level field.

    For VARINT fields the last element is the integer value; for the others it is the end offset of the
    value bytes. Iteration stops before a field whose number is ``stop_at`` and yields it with wire type
    -1 and its tag offset, so a caller can hand the rest of the buffer to :func:`read_rows`.
    """
    pos = start
    end = len(buf)
    while pos < end:
        tag_at = pos
        key, pos = _read_varint(buf, pos)
        number, wire = key >> 3, key & 7
        if number == stop_at:
            yield number, -1, tag_at, end
            return
        if wire == VARINT:
            value, pos = _read_varint(buf, pos)
            yield number, wire, pos, value
        elif wire == I64:
            yield number, wire, pos, pos + 8
            pos += 8
        elif wire == I32:
            yield number, wire, pos, pos + 4
            pos += 4
        elif wire == LEN:
            length, pos = _read_varint(buf, pos)
            yield number, wire, pos, pos + length
            pos += length
        else:
            raise ValueError(f"unsupported wire type {wire} at offset {tag_at}")


# ------------------------------------------------------------------------------------ descriptors
@dataclass(frozen=True)
class FieldDef:
    name: str
    number: int
    type: int
    repeated: bool = False
    type_name: str = ""  # fully qualified (".netswarm.RobotState") for TYPE_MESSAGE


@dataclass(frozen=True)
class MessageDef:
    name: str
    fields: tuple[FieldDef, ...]


def _field_descriptor(f: FieldDef) -> bytes:
    out = enc_string(1, f.name) + enc_varint_field(3, f.number)
    out += enc_varint_field(4, LABEL_REPEATED if f.repeated else LABEL_OPTIONAL)
    out += enc_varint_field(5, f.type)
    if f.type_name:
        out += enc_string(6, f.type_name)
    return out + enc_string(10, f.name)


def descriptor_set(package: str, file_name: str, messages: Sequence[MessageDef]) -> bytes:
    """A serialised ``google.protobuf.FileDescriptorSet`` with one proto3 file defining ``messages``."""
    body = enc_string(1, file_name) + enc_string(2, package)
    for m in messages:
        msg = enc_string(1, m.name) + b"".join(enc_bytes(2, _field_descriptor(f)) for f in m.fields)
        body += enc_bytes(4, msg)
    body += enc_string(12, "proto3")
    return enc_bytes(1, body)


def row_message_def(name: str, row: Row, nested: Mapping[str, str] | None = None) -> MessageDef:
    """The :class:`MessageDef` of a fixed-layout row (nested rows need their type names in ``nested``)."""
    kinds = {"double": TYPE_DOUBLE, "sfixed32": TYPE_SFIXED32, "bool": TYPE_BOOL}
    fields: list[FieldDef] = []
    for f in row.fields:
        if isinstance(f.kind, Row):
            assert nested is not None
            fields.append(FieldDef(f.name, f.number, TYPE_MESSAGE, type_name=nested[f.name]))
        elif f.kind.startswith("string:"):
            fields.append(FieldDef(f.name, f.number, TYPE_STRING))
        else:
            fields.append(FieldDef(f.name, f.number, kinds[f.kind]))
    return MessageDef(name, tuple(fields))
