"""Neighbour tables: what each robot has heard — the only view of other robots its controller gets.

Table II's Thread B ("Information update"): on a HELLO from j, add j to N(i) with its position, or update
it. netswarm adds what a real radio needs: a sequence number (a late, reordered HELLO never overwrites a
newer one), the time heard, and expiry — an entry not refreshed for ``neighbour_timeout_s`` leaves N(i).

All robots' tables live in one slot store (struct of arrays) so the controller can be vectorised, but
every row belongs to one owner and a robot's forces are computed from its own rows only. Arrivals are
queued in an inbox at their delivery time and applied, in arrival order, whenever a table is read
(:meth:`NeighbourTables.flush`); since nothing reads a table in between, this is the same table state as
applying each HELLO the instant it lands, at a fraction of the cost.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from itertools import chain

import numpy as np
from numpy.typing import NDArray

from netswarm.protocol import table_kernels
from netswarm.radio.packets import HELLO_WIDTH, Hello

__all__ = ["NeighbourTables", "TableChanges", "TableView"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class TableView:
    """The active entries of all tables at one instant; row k belongs to robot ``owner[k]``."""

    owner: IntArray
    neighbour: IntArray
    position: FloatArray
    heard_at_s: FloatArray
    sent_at_s: FloatArray
    seq: IntArray
    role: IntArray
    hop_index: IntArray
    arrived: BoolArray
    # Leader epoch behind each entry's hop index (robust hop rule); empty in hand-built views.
    leader_seq: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    # The temporary-leader claim behind each entry (protocol.election); empty in hand-built views.
    claim_leader: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    claim_epoch: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    # The distributed travel start behind each entry (protocol.start); empty in hand-built views.
    ready_hops: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    start_at_s: FloatArray = field(default_factory=lambda: np.zeros(0, dtype=np.float64))
    # The velocity each entry's HELLO advertised; empty in hand-built views.
    velocity: FloatArray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.float64))
    tail_hops: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    stretch_m: FloatArray = field(default_factory=lambda: np.zeros(0, dtype=np.float64))
    # The control step each entry's HELLO advertised its state from (-1: none); empty in hand-built views.
    advert_step: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    # Plug-in HELLO fields by name (protocol.hello_fields), one value per row; empty when none are on.
    fields: Mapping[str, FloatArray] = field(default_factory=dict)

    @property
    def size(self) -> int:
        return int(self.owner.shape[0])

    def keys(self, n_robots: int) -> IntArray:
        return self.owner * n_robots + self.neighbour

    def dead_reckoned(self, now_s: float) -> TableView:
        """The same entries with each position moved on by its advertised velocity times its age
        (now minus the HELLO's send time): where the neighbour is if it kept its velocity."""
        age = now_s - self.sent_at_s
        return replace(self, position=self.position + self.velocity * age[:, None])


@dataclass(frozen=True)
class TableChanges:
    """What one flush/expiry did, for metrics and the log."""

    added: IntArray  # keys owner*N + neighbour
    refreshed: int
    stale_dropped: int
    expired: IntArray  # keys
    expired_at_s: FloatArray


_SEQ_SPAN = 1 << 24
"""Sequence numbers below this (194 days of 1 Hz beacons) share an int64 sort key with a table key."""

# What the slot store keeps of a Hello row (radio.packets.Hello's fields), split by type. The sender is
# the key's neighbour, so it is not kept again.
_FLOAT_FIELDS = ("sent_at_s", "x_m", "y_m", "z_m", "start_at_s", "vx_mps", "vy_mps", "vz_mps", "stretch_m")
_INT_FIELDS = ("seq", "role", "hop_index", "arrived", "leader_seq", "claim_leader", "claim_epoch",
               "ready_hops", "tail_hops", "advert_step")
_FLOAT_COLS = np.array([Hello._fields.index(f) for f in _FLOAT_FIELDS])
_INT_COLS = np.array([Hello._fields.index(f) for f in _INT_FIELDS])
_F_SENT, _F_X, _F_START_AT, _F_V, _F_STRETCH = (_FLOAT_FIELDS.index(f) for f in (
    "sent_at_s", "x_m", "start_at_s", "vx_mps", "stretch_m"))
(_I_SEQ, _I_ROLE, _I_HOP, _I_ARRIVED, _I_LEADER_SEQ, _I_CLAIM_LEADER, _I_CLAIM_EPOCH, _I_READY, _I_TAIL,
 _I_ADVERT) = range(len(_INT_FIELDS))


def _stable_argsort(a: IntArray) -> IntArray:
    """``np.argsort(a, kind="stable")``, faster when ``a`` has no repeated values (a flush's usual
    case: the medium delivers each HELLO to each receiver once). Without repeats every sort returns the
    same order, and numpy's default sort is vectorised (measured at N = 10,000: 0.31 against 1.41 ms);
    a repeat falls back to the stable sort, which keeps equal values in arrival order."""
    order = np.argsort(a)
    s = a[order]
    if s.shape[0] > 1 and bool((s[1:] == s[:-1]).any()):
        return np.argsort(a, kind="stable")
    return order


_EMPTY_I = np.zeros(0, dtype=np.int64)
_EMPTY_F = np.zeros(0, dtype=np.float64)


class NeighbourTables:
    """Every robot's neighbour table, with an arrival inbox and timeout-based expiry.

    Rows live in slots; a sorted array of active keys (``owner * N + neighbour``) and their slots is the
    index, so lookups, insertions and expiry are vectorised and a read needs no sort.
    """

    def __init__(self, n_robots: int, timeout_s: float, capacity: int | None = None) -> None:
        self.n = n_robots
        self.timeout_s = timeout_s
        cap = capacity or max(16, 8 * n_robots)
        self._cap = cap
        self._keys = _EMPTY_I  # sorted keys of the active rows
        self._slots = _EMPTY_I  # slot of each key
        self._free = _EMPTY_I  # released slots, reused before fresh ones
        self._next = 0
        self._inbox: list[tuple[float, Hello, IntArray]] = []
        self._blocks: list[tuple[FloatArray, FloatArray, IntArray, IntArray]] = []
        # Each slot holds the HELLO it last accepted, as two rows (its float fields, its integer fields
        # converted once), and when it was heard. Row stores rather than one array per field: a flush
        # writes its accepted HELLOs with two row scatters and a read gathers them with two row takes
        # (measured at N = 10,000: a fifth of the cost of one fancy index per field, each way).
        self._float = np.zeros((cap, len(_FLOAT_COLS)))
        self._int = np.zeros((cap, len(_INT_COLS)), dtype=np.int64)
        self._int[:, _I_SEQ] = -1
        self._heard = np.zeros(cap)

    def _grow(self, needed: int) -> None:
        """Double the slot store until ``needed`` slots fit (rare: only when more links exist than ever)."""
        cap = self._cap
        while cap < needed:
            cap *= 2
        floats = np.zeros((cap, len(_FLOAT_COLS)))
        floats[: self._cap] = self._float
        ints = np.full((cap, len(_INT_COLS)), -1, dtype=np.int64)
        ints[: self._cap] = self._int
        heard = np.zeros(cap)
        heard[: self._cap] = self._heard
        self._float, self._int, self._heard, self._cap = floats, ints, heard, cap

    def __len__(self) -> int:
        return int(self._keys.shape[0])

    # ----------------------------------------------------------------------------------- receive
    def receive(self, t_s: float, hello: Hello, receivers: IntArray) -> None:
        """A HELLO has arrived at ``receivers`` (called by the medium's delivery events)."""
        self._inbox.append((t_s, hello, receivers))

    def receive_rows(self, arrival_s: FloatArray, rows: FloatArray, counts: IntArray,
                     receivers: IntArray) -> None:
        """HELLOs that have arrived, as columns: HELLO k (``rows[k]``, the :class:`Hello` fields in
        order) reached the next ``counts[k]`` of ``receivers`` at ``arrival_s[k]`` (the medium's batched
        path, which decides a control period's HELLOs together; the same table state as
        :meth:`receive` of each)."""
        if receivers.shape[0]:
            self._blocks.append((arrival_s, rows, counts, receivers))

    @property
    def pending(self) -> int:
        return len(self._inbox) + sum(int(b[2].shape[0]) for b in self._blocks)

    def flush(self) -> TableChanges:
        """Apply every queued arrival; per (owner, neighbour) the newest sequence number wins.

        ``refreshed`` counts entries whose stored HELLO was replaced, ``stale_dropped`` the arrivals that
        changed nothing (reordered, duplicate, or superseded by a newer HELLO in the same flush).
        """
        inbox, self._inbox = self._inbox, []
        blocks, self._blocks = self._blocks, []
        if inbox:
            m = len(inbox)
            # (M, W): one row of Hello columns per queued arrival; fromiter over the flattened tuples
            # is about twice as fast as np.array on a list of NamedTuples.
            blocks.insert(0, (
                np.fromiter((item[0] for item in inbox), dtype=np.float64, count=m),
                np.fromiter(chain.from_iterable(item[1] for item in inbox), dtype=np.float64,
                            count=m * HELLO_WIDTH).reshape(m, HELLO_WIDTH),
                np.fromiter((item[2].shape[0] for item in inbox), dtype=np.int64, count=m),
                np.concatenate([item[2] for item in inbox])))
        if not blocks:
            return TableChanges(_EMPTY_I, 0, 0, _EMPTY_I, _EMPTY_F)
        if len(blocks) == 1:
            t_arr, fields, counts, receivers = blocks[0]
        else:
            t_arr = np.concatenate([b[0] for b in blocks])
            fields = np.concatenate([b[1] for b in blocks])
            counts = np.concatenate([b[2] for b in blocks])
            receivers = np.concatenate([b[3] for b in blocks])
        if receivers.shape[0] == 0:
            return TableChanges(_EMPTY_I, 0, 0, _EMPTY_I, _EMPTY_F)
        # The integer fields converted once per HELLO (a HELLO has several receivers); seq among them.
        item_of, int_fields, keys, seq, sort_key = table_kernels.expand_arrivals(
            fields, counts, receivers, self.n, _INT_COLS, _I_SEQ, _SEQ_SPAN)
        if int(int_fields[:, _I_SEQ].max()) >= _SEQ_SPAN:
            raise OverflowError(f"HELLO sequence number beyond {_SEQ_SPAN - 1}")
        # Newest seq per key; a duplicate of the same seq keeps the earlier arrival, as applying the
        # arrivals one by one would (the second copy is not newer, so it changes nothing). One stable
        # sort on (key ascending, seq descending): the first row of each key's run is the winner.
        order = _stable_argsort(sort_key)
        ks = keys[order]
        pick = order[np.flatnonzero(np.concatenate(([True], ks[1:] != ks[:-1])))]
        ukeys = keys[pick]  # sorted, unique
        at, found = table_kernels.lookup(self._keys, ukeys)
        slots = np.empty(ukeys.shape[0], dtype=np.int64)
        slots[found] = self._slots[at[found]]
        is_new = ~found
        added = ukeys[is_new]
        if added.shape[0]:
            fresh = self._allocate(added)
            slots[is_new] = fresh
            # Both insertions keep the index sorted: ``added`` is sorted and ``at`` non-decreasing.
            self._keys = np.insert(self._keys, at[is_new], added)
            self._slots = np.insert(self._slots, at[is_new], fresh)
        accept = seq[pick] > self._int[slots, _I_SEQ]  # fresh slots hold seq -1, so they always accept
        sl = slots[accept]
        rows = item_of[pick[accept]]
        table_kernels.store_rows(self._float, self._int, self._heard, sl, rows, fields, int_fields, t_arr,
                                 _FLOAT_COLS)
        n_accept = int(sl.shape[0])
        refreshed = n_accept - int(added.shape[0])
        stale = int(keys.shape[0]) - n_accept
        return TableChanges(added, refreshed, stale, _EMPTY_I, _EMPTY_F)

    def _allocate(self, keys: IntArray) -> IntArray:
        """Slots for new rows ``keys``: released slots first (most recently released first), then fresh."""
        k = keys.shape[0]
        n_reuse = min(k, self._free.shape[0])
        reuse = self._free[self._free.shape[0] - n_reuse:][::-1]
        self._free = self._free[: self._free.shape[0] - n_reuse]
        n_fresh = k - n_reuse
        if self._next + n_fresh > self._cap:
            self._grow(self._next + n_fresh)
        slots = np.concatenate((reuse, np.arange(self._next, self._next + n_fresh, dtype=np.int64)))
        self._next += n_fresh
        self._int[slots, _I_SEQ] = -1
        return slots

    def _release(self, drop: BoolArray) -> IntArray:
        """Remove the index entries flagged in ``drop`` (aligned with the index); return their slots."""
        slots = self._slots[drop]
        self._free = np.concatenate((self._free, slots))
        keep = ~drop
        self._keys = self._keys[keep]
        self._slots = self._slots[keep]
        return slots

    # ----------------------------------------------------------------------------------- expiry
    def expire(self, now_s: float) -> TableChanges:
        """Drop entries not refreshed within the timeout; report when each one lapsed."""
        lapsed = now_s - self._heard[self._slots] > self.timeout_s
        if not lapsed.any():
            return TableChanges(_EMPTY_I, 0, 0, _EMPTY_I, _EMPTY_F)
        keys = self._keys[lapsed]
        slots = self._release(lapsed)
        at = self._heard[slots] + self.timeout_s
        order = np.argsort(at, kind="stable")
        return TableChanges(_EMPTY_I, 0, 0, keys[order], at[order])

    def drop_owners(self, owners: BoolArray) -> None:
        """Clear the tables of every robot flagged in ``owners`` (rows for them, not about them)."""
        drop = owners[self._keys // self.n]
        if drop.any():
            self._release(drop)

    def drop_owner(self, robot: int) -> None:
        """Clear a robot's whole table (it failed: its memory no longer matters)."""
        lo, hi = np.searchsorted(self._keys, [robot * self.n, (robot + 1) * self.n])
        if hi > lo:
            drop = np.zeros(self._keys.shape[0], dtype=bool)
            drop[lo:hi] = True
            self._release(drop)

    # ----------------------------------------------------------------------------------- read
    def view(self) -> TableView:
        """Active entries, sorted by (owner, neighbour) so results never depend on slot reuse.

        The columns are views into the two gathered blocks of rows: a view is a snapshot, and nothing
        the tables do later changes it."""
        f = self._float.take(self._slots, axis=0)
        i = self._int.take(self._slots, axis=0)
        owner, neighbour = np.divmod(self._keys, self.n)
        return TableView(
            owner=owner, neighbour=neighbour, position=f[:, _F_X:_F_X + 3],
            heard_at_s=self._heard.take(self._slots), sent_at_s=f[:, _F_SENT], seq=i[:, _I_SEQ],
            role=i[:, _I_ROLE], hop_index=i[:, _I_HOP], arrived=i[:, _I_ARRIVED] != 0,
            leader_seq=i[:, _I_LEADER_SEQ], claim_leader=i[:, _I_CLAIM_LEADER],
            claim_epoch=i[:, _I_CLAIM_EPOCH], ready_hops=i[:, _I_READY], start_at_s=f[:, _F_START_AT],
            velocity=f[:, _F_V:_F_V + 3], tail_hops=i[:, _I_TAIL], stretch_m=f[:, _F_STRETCH],
            advert_step=i[:, _I_ADVERT],
        )
