"""The C allocator's heap pad: why a run asks glibc to keep 16 MiB at the top of its heap.

Every control step allocates and frees the same few hundred kilobytes of numpy arrays (the neighbour
table's view, the forces, the medium's candidate pairs). glibc's ``malloc`` hands memory at the top of
its heap back to the kernel once more than its trim threshold lies free there, and takes it back on the
next allocation, page by page: a run of N = 1000 for 600 simulated seconds took 31,000-141,000 minor
page faults that way, 0.07-0.30 s of kernel time in a 3-4 s run, every page zeroed again. With
``M_TOP_PAD`` at 16 MiB the heap keeps that much free at its top when it trims and grows by as much,
so the same run takes 2,650-2,900 faults (measured 2026-12-25; README, Performance).

This is an allocator setting, process-wide, with no effect on any result: memory it keeps is at most
the pad. It is applied once, when the first run is built (``SwarmRun``), on glibc only; elsewhere
nothing happens. ``NETSWARM_HEAP_PAD=0`` in the environment leaves the allocator as it is.
"""

from __future__ import annotations

import ctypes
import os

__all__ = ["HEAP_PAD_BYTES", "pad_heap"]

HEAP_PAD_BYTES = 16 * 2**20
"""What the heap keeps free at its top (glibc's ``M_TOP_PAD``): more than a step of N = 10,000 frees."""

_M_TOP_PAD = -2  # glibc's malloc.h
_applied: bool | None = None


def pad_heap(pad_bytes: int = HEAP_PAD_BYTES) -> bool:
    """Set glibc's ``M_TOP_PAD`` to ``pad_bytes``, once per process; whether it is set.

    False where the C library is not glibc or ``NETSWARM_HEAP_PAD=0``; later calls return the first
    call's answer and change nothing."""
    global _applied
    if _applied is None:
        _applied = False
        if os.environ.get("NETSWARM_HEAP_PAD", "1") != "0" and _is_glibc():
            try:
                libc = ctypes.CDLL(None)
                _applied = bool(libc.mallopt(ctypes.c_int(_M_TOP_PAD), ctypes.c_int(pad_bytes)))
            except (OSError, AttributeError):
                pass  # a libc without mallopt: the allocator stays as it is (and _applied False)
    return _applied


def _is_glibc() -> bool:
    try:
        return (os.confstr("CS_GNU_LIBC_VERSION") or "").startswith("glibc")
    except (ValueError, OSError, AttributeError):  # no such name here: not glibc
        return False
