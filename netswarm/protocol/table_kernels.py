"""Compiled twins of the neighbour tables' flush (netswarm.compiled): spreading a flush's HELLOs over their
receivers, finding the keys in the table index, and writing the accepted HELLOs into their slots.

Both compare integers and copy numbers, so a twin equals its numpy reference exactly by construction; the
references (``*_numpy``) are the code :meth:`NeighbourTables.flush` runs without the compiled module,
and tests/test_table_kernels.py compares the two.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from netswarm.compiled import Twin

__all__ = ["expand_arrivals", "expand_arrivals_numpy", "lookup", "lookup_numpy", "store_rows",
           "store_rows_numpy"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def expand_arrivals_numpy(fields: FloatArray, counts: IntArray, receivers: IntArray, n: int,
                          int_cols: IntArray, seq_col: int,
                          span: int) -> tuple[IntArray, IntArray, IntArray, IntArray, IntArray]:
    """HELLO k (row k of ``fields``, the Hello columns; column 0 the sender) reached the next ``counts[k]``
    of ``receivers``. Per reception: its HELLO, table key (receiver * n + sender), sequence number and
    sort key (key ascending, seq descending, for seq below ``span``); and per HELLO its integer columns
    ``int_cols`` converted (``seq_col`` among them). Returns (HELLO, int fields, key, seq, sort key)."""
    item_of = np.repeat(np.arange(counts.shape[0]), counts)
    int_fields = fields.take(int_cols, axis=1).astype(np.int64)
    keys = receivers * n + np.repeat(fields[:, 0].astype(np.int64), counts)
    seq = np.repeat(int_fields[:, seq_col], counts)
    return item_of, int_fields, keys, seq, keys * span + (span - 1 - seq)


def lookup_numpy(index_keys: IntArray, keys: IntArray) -> tuple[IntArray, BoolArray]:
    """Where each of ``keys`` (sorted, unique) goes in ``index_keys`` (sorted, unique), and whether it
    is there already: (``searchsorted`` positions, found)."""
    at = np.searchsorted(index_keys, keys)
    found = at < index_keys.shape[0]
    found[found] = index_keys[at[found]] == keys[found]
    return at, found


def store_rows_numpy(store_float: FloatArray, store_int: IntArray, heard: FloatArray, slots: IntArray,
                     rows: IntArray, fields: FloatArray, int_fields: IntArray, arrival_s: FloatArray,
                     float_cols: IntArray) -> None:
    """Write HELLO ``rows[k]`` into slot ``slots[k]``: the ``float_cols`` of its row of ``fields`` (the
    Hello columns), its row of ``int_fields`` (the integer columns, converted) and its arrival time."""
    heard[slots] = arrival_s[rows]
    store_float[slots] = fields.take(float_cols, axis=1)[rows]
    store_int[slots] = int_fields[rows]


_expand_arrivals = Twin("expand_arrivals")
_lookup = Twin("lookup")
_store_rows = Twin("store_rows")


def expand_arrivals(fields: FloatArray, counts: IntArray, receivers: IntArray, n: int, int_cols: IntArray,
                    seq_col: int, span: int) -> tuple[IntArray, IntArray, IntArray, IntArray, IntArray]:
    """:func:`expand_arrivals_numpy` (or its compiled twin)."""
    fn = _expand_arrivals if Twin.use() else expand_arrivals_numpy
    item_of, int_fields, keys, seq, sort_key = fn(fields, counts, receivers, n, int_cols, seq_col, span)
    return item_of, int_fields, keys, seq, sort_key


def lookup(index_keys: IntArray, keys: IntArray) -> tuple[IntArray, BoolArray]:
    """:func:`lookup_numpy` (or its compiled twin)."""
    if not Twin.use():
        return lookup_numpy(index_keys, keys)
    at, found = _lookup(index_keys, keys)
    return at, found


def store_rows(store_float: FloatArray, store_int: IntArray, heard: FloatArray, slots: IntArray,
               rows: IntArray, fields: FloatArray, int_fields: IntArray, arrival_s: FloatArray,
               float_cols: IntArray) -> None:
    """:func:`store_rows_numpy` (or its compiled twin)."""
    fn = _store_rows if Twin.use() else store_rows_numpy
    fn(store_float, store_int, heard, slots, rows, fields, int_fields, arrival_s, float_cols)
