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
        self._cap = cap
        self._index: dict[int, int] = {}
        self._free: list[int] = []
        self._next = 0
        self._inbox: list[tuple[float, Hello, IntArray]] = []
        self._active = np.zeros(cap, dtype=bool)
        self._owner = np.full(cap, -1, dtype=np.int64)
        self._nbr = np.full(cap, -1, dtype=np.int64)
        self._pos = np.zeros((cap, 3))
        self._heard = np.zeros(cap)
        self._sent = np.zeros(cap)
        self._seq = np.full(cap, -1, dtype=np.int64)
        self._role = np.zeros(cap, dtype=np.int64)
        self._hop = np.full(cap, -1, dtype=np.int64)
        self._arrived = np.zeros(cap, dtype=bool)

    def _grow(self) -> None:
        """Double the slot store (rare: only when more links exist than ever before)."""
        cap = self._cap * 2

        def grown(arr: np.ndarray, fill: float) -> np.ndarray:
            out = np.full((cap, *arr.shape[1:]), fill, dtype=arr.dtype)
            out[: arr.shape[0]] = arr
            return out

        self._active = grown(self._active, False)
        self._owner = grown(self._owner, -1)
        self._nbr = grown(self._nbr, -1)
        self._pos = grown(self._pos, 0.0)
        self._heard = grown(self._heard, 0.0)
        self._sent = grown(self._sent, 0.0)
        self._seq = grown(self._seq, -1)
        self._role = grown(self._role, 0)
        self._hop = grown(self._hop, -1)
        self._arrived = grown(self._arrived, False)
        self._cap = cap

    # ----------------------------------------------------------------------------------- receive
    def receive(self, t_s: float, hello: Hello, receivers: IntArray) -> None:
        """A HELLO has arrived at ``receivers`` (called by the medium's delivery events)."""
        self._inbox.append((t_s, hello, receivers))

    @property
    def pending(self) -> int:
        return len(self._inbox)

    def flush(self) -> TableChanges:
        """Apply every queued arrival; per (owner, neighbour) the newest sequence number wins.

        ``refreshed`` counts entries whose stored HELLO was replaced, ``stale_dropped`` the arrivals that
        changed nothing (reordered, duplicate, or superseded by a newer HELLO in the same flush).
        """
        inbox, self._inbox = self._inbox, []
        if not inbox:
            return TableChanges(_EMPTY_I, 0, 0, _EMPTY_I, _EMPTY_F)
        n = self.n
        counts = np.fromiter((item[2].shape[0] for item in inbox), dtype=np.int64, count=len(inbox))
        receivers = np.concatenate([item[2] for item in inbox])
        if receivers.shape[0] == 0:
            return TableChanges(_EMPTY_I, 0, 0, _EMPTY_I, _EMPTY_F)
        fields = np.array([item[1] for item in inbox], dtype=np.float64)  # (M, 9): Hello columns
        item_of = np.repeat(np.arange(len(inbox)), counts)
        sender = fields[item_of, 0].astype(np.int64)
        seq = fields[item_of, 1].astype(np.int64)
        keys = receivers * n + sender
        # Newest seq per key; a duplicate of the same seq keeps the earlier arrival, as applying the
        # arrivals one by one would (the second copy is not newer, so it changes nothing).
        order = np.lexsort((-np.arange(keys.shape[0]), seq, keys))
        ks = keys[order]
        last = np.flatnonzero(np.append(ks[1:] != ks[:-1], True))
        pick = order[last]
        ukeys = keys[pick]
        index = self._index
        slots = np.fromiter((index.get(k, -1) for k in ukeys.tolist()), dtype=np.int64,
                            count=ukeys.shape[0])
        is_new = slots < 0
        accept = is_new.copy()
        old = ~is_new
        accept[old] = seq[pick[old]] > self._seq[slots[old]]
        added = ukeys[is_new]
        for j in np.flatnonzero(is_new).tolist():
            k = int(ukeys[j])
            slots[j] = self._new_slot(k, k // n, k % n)
        sl = slots[accept]
        rows = pick[accept]
        f = fields[item_of[rows]]
        t_arr = np.fromiter((item[0] for item in inbox), dtype=np.float64, count=len(inbox))
        self._heard[sl] = t_arr[item_of[rows]]
        self._seq[sl] = f[:, 1].astype(np.int64)
        self._sent[sl] = f[:, 2]
        self._pos[sl] = f[:, 3:6]
        self._role[sl] = f[:, 6].astype(np.int64)
        self._hop[sl] = f[:, 7].astype(np.int64)
        self._arrived[sl] = f[:, 8] != 0.0
        refreshed = int(accept.sum()) - int(added.shape[0])
        stale = int(keys.shape[0]) - int(accept.sum())
        return TableChanges(np.sort(added), refreshed, stale, _EMPTY_I, _EMPTY_F)

    def _new_slot(self, key: int, owner: int, nbr: int) -> int:
        if self._free:
            slot = self._free.pop()
        else:
            if self._next >= self._cap:
                self._grow()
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
