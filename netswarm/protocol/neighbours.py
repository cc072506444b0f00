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

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from netswarm.radio.packets import Hello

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

    @property
    def size(self) -> int:
        return int(self.owner.shape[0])

    def keys(self, n_robots: int) -> IntArray:
        return self.owner * n_robots + self.neighbour


@dataclass(frozen=True)
class TableChanges:
    """What one flush/expiry did, for metrics and the log."""

    added: IntArray  # keys owner*N + neighbour
    refreshed: int
    stale_dropped: int
    expired: IntArray  # keys
    expired_at_s: FloatArray


_EMPTY_I = np.zeros(0, dtype=np.int64)
_EMPTY_F = np.zeros(0, dtype=np.float64)


class NeighbourTables:
    """Every robot's neighbour table, with an arrival inbox and timeout-based expiry."""

    def __init__(self, n_robots: int, timeout_s: float, capacity: int | None = None) -> None:
        self.n = n_robots
        self.timeout_s = timeout_s
        cap = capacity or max(16, 8 * n_robots)
        self._index: dict[int, int] = {}
        self._free: list[int] = []
        self._alloc(cap)
        self._next = 0
        self._inbox: list[tuple[float, Hello, IntArray]] = []

    def _alloc(self, cap: int) -> None:
        old = getattr(self, "_cap", 0)

        def grow(name: str, shape: tuple[int, ...], dtype: type, fill: float | int | bool) -> None:
            arr = np.full(shape, fill, dtype=dtype)
            if old:
                arr[:old] = getattr(self, name)
            setattr(self, name, arr)

        grow("_active", (cap,), np.bool_, False)
        grow("_owner", (cap,), np.int64, -1)
        grow("_nbr", (cap,), np.int64, -1)
        grow("_pos", (cap, 3), np.float64, 0.0)
        grow("_heard", (cap,), np.float64, 0.0)
        grow("_sent", (cap,), np.float64, 0.0)
        grow("_seq", (cap,), np.int64, -1)
        grow("_role", (cap,), np.int64, 0)
        grow("_hop", (cap,), np.int64, -1)
        grow("_arrived", (cap,), np.bool_, False)
        self._cap = cap

    # ----------------------------------------------------------------------------------- receive
    def receive(self, t_s: float, hello: Hello, receivers: IntArray) -> None:
        """A HELLO has arrived at ``receivers`` (called by the medium's delivery events)."""
        self._inbox.append((t_s, hello, receivers))

    @property
    def pending(self) -> int:
        return len(self._inbox)

    def flush(self) -> TableChanges:
        """Apply every queued arrival in arrival order; newer sequence numbers win."""
        inbox, self._inbox = self._inbox, []
        if not inbox:
            return TableChanges(_EMPTY_I, 0, 0, _EMPTY_I, _EMPTY_F)
        n = self.n
        index = self._index
        seq_arr = self._seq
        # Latest accepted packet per slot in this flush: slot -> (seq, inbox position).
        chosen: dict[int, tuple[int, int]] = {}
        added: list[int] = []
        refreshed = 0
        stale = 0
        for pos_in_inbox, (_t, hello, receivers) in enumerate(inbox):
            s, q = hello.sender, hello.seq
            for r in receivers.tolist():
                key = r * n + s
                slot = index.get(key)
                if slot is None:
                    slot = self._new_slot(key, r, s)
                    seq_arr = self._seq  # may have grown
                    added.append(key)
                    chosen[slot] = (q, pos_in_inbox)
                    continue
                prev = chosen.get(slot)
                best = prev[0] if prev is not None else int(seq_arr[slot])
                if q > best:
                    chosen[slot] = (q, pos_in_inbox)
                    refreshed += 1
                else:
                    stale += 1
        if chosen:
            slots = np.fromiter(chosen.keys(), dtype=np.int64, count=len(chosen))
            which = np.fromiter((v[1] for v in chosen.values()), dtype=np.int64, count=len(chosen))
            t_arr = np.array([item[0] for item in inbox])
            fields = np.array([item[1] for item in inbox], dtype=np.float64)  # (M, 9) Hello columns
            f = fields[which]
            self._heard[slots] = t_arr[which]
            self._seq[slots] = f[:, 1].astype(np.int64)
            self._sent[slots] = f[:, 2]
            self._pos[slots] = f[:, 3:6]
            self._role[slots] = f[:, 6].astype(np.int64)
            self._hop[slots] = f[:, 7].astype(np.int64)
            self._arrived[slots] = f[:, 8] != 0.0
        return TableChanges(np.asarray(added, dtype=np.int64), refreshed, stale, _EMPTY_I, _EMPTY_F)

    def _new_slot(self, key: int, owner: int, nbr: int) -> int:
        if self._free:
            slot = self._free.pop()
        else:
            if self._next >= self._cap:
                self._alloc(self._cap * 2)
            slot = self._next
            self._next += 1
        self._index[key] = slot
        self._active[slot] = True
        self._owner[slot] = owner
        self._nbr[slot] = nbr
        self._seq[slot] = -1
        return slot

    # ----------------------------------------------------------------------------------- expiry
    def expire(self, now_s: float) -> TableChanges:
        """Drop entries not refreshed within the timeout; report when each one lapsed."""
        hi = self._next
        act = self._active[:hi]
        lapsed = act & (now_s - self._heard[:hi] > self.timeout_s)
        slots = np.flatnonzero(lapsed)
        if slots.shape[0] == 0:
            return TableChanges(_EMPTY_I, 0, 0, _EMPTY_I, _EMPTY_F)
        keys = self._owner[slots] * self.n + self._nbr[slots]
        at = self._heard[slots] + self.timeout_s
        self._active[slots] = False
        for key, slot in zip(keys.tolist(), slots.tolist(), strict=True):
            del self._index[key]
            self._free.append(slot)
        order = np.argsort(at, kind="stable")
        return TableChanges(_EMPTY_I, 0, 0, keys[order], at[order])

    def drop_owner(self, robot: int) -> None:
        """Clear a robot's whole table (it failed: its memory no longer matters)."""
        hi = self._next
        slots = np.flatnonzero(self._active[:hi] & (self._owner[:hi] == robot))
        for slot in slots.tolist():
            del self._index[int(self._owner[slot]) * self.n + int(self._nbr[slot])]
            self._free.append(slot)
        self._active[slots] = False

    # ----------------------------------------------------------------------------------- read
    def view(self) -> TableView:
        """Active entries, sorted by (owner, neighbour) so results never depend on slot reuse."""
        hi = self._next
        slots = np.flatnonzero(self._active[:hi])
        keys = self._owner[slots] * self.n + self._nbr[slots]
        slots = slots[np.argsort(keys, kind="stable")]
        return TableView(
            owner=self._owner[slots], neighbour=self._nbr[slots], position=self._pos[slots],
            heard_at_s=self._heard[slots], sent_at_s=self._sent[slots], seq=self._seq[slots],
            role=self._role[slots], hop_index=self._hop[slots], arrived=self._arrived[slots],
        )
