"""Compiled twins of hot numpy functions (issue #16), and when a call uses one.

A twin is a plain-Python loop over the same arithmetic as its numpy reference, in the same order, so the
two give the same floats bit for bit (the tests compare them on random inputs, and whole runs with every
call forced onto its twin against runs on numpy alone). Only elementwise IEEE operations (+, -, *, /,
sqrt, comparisons) and sums in the reference's own order go into a twin: numpy's ``einsum`` and
transcendental functions (``arctan``) choose their summation order and SIMD code per CPU, so they stay
numpy on both paths.

Why compile: at N = 1000 a control round is some hundred numpy calls on arrays of 10^3-10^4 elements,
and each call's fixed cost, not its arithmetic, is most of the round. Why not always: a process's first
twin costs about 0.3 s (importing numba, starting LLVM, loading the cached machine code), more than a
paper-scale run (N = 30, about 300 table rows) could win back. So a call uses its twin only for arrays of
at least :data:`MIN_SIZE` elements, in a run that expects at least :data:`MIN_WORK` robot-rounds
(:func:`expect_work`), and numba is imported at the first such call; smaller and shorter runs never load
it. Once it is loaded, arrays from :data:`MIN_SIZE_LOADED` elements take their twins, in any run. Both
paths give the same bits, so where the lines fall changes no result.

``NETSWARM_KERNELS`` (read once, at import): ``numba`` (the default; the reference everywhere when
numba is not installed) or ``numpy`` (the reference everywhere). Compiled code is cached next to the
module (numba's ``cache=True``): only a machine's first run compiles (a few seconds).
"""

from __future__ import annotations

import importlib.util
import os
import sys
import warnings
from collections.abc import Callable
from typing import Any

__all__ = ["ENABLED", "MIN_SIZE", "MIN_SIZE_LOADED", "MIN_WORK", "Twin", "expect_work"]

_MODE = os.environ.get("NETSWARM_KERNELS", "numba")
if _MODE not in ("numba", "numpy"):
    # Bad input, as the command line reports it: one line naming the setting, exit status 2.
    print(f"NETSWARM_KERNELS: must be 'numba' or 'numpy', got {_MODE!r}", file=sys.stderr)
    raise SystemExit(2)

# Whether twins run at all (found without importing numba: that waits for the first large call).
ENABLED = _MODE == "numba" and importlib.util.find_spec("numba") is not None

# Arrays (table rows, pairs, robots) from this size use their twin: about N = 200 robots' tables.
MIN_SIZE = 2_000
# Once a twin has run in this process (numba's start is paid), arrays from this size use theirs too:
# a period's HELLOs (N / 2 at 1 Hz) are below MIN_SIZE long after the tables are above it.
MIN_SIZE_LOADED = 256
_loaded = False
# Robot-rounds (robots x control rounds) a run must expect before it loads numba: below this the start
# costs more than the twins save (about 1 us a robot-round at N = 1000, 0.6 us at N = 10,000; measured).
MIN_WORK = 400_000
_worth_loading = True


def expect_work(robot_rounds: float) -> None:
    """The run starting now expects ``robot_rounds`` (robots x control rounds, at most): whether it may
    load numba for its twins. Twins already loaded stay in use either way."""
    global _worth_loading
    _worth_loading = robot_rounds >= MIN_WORK


class Twin:
    """The compiled twin of a numpy reference: ``loop`` compiled (or loaded from numba's on-disk cache)
    at its first call. ``use(size)`` says whether a call on arrays of ``size`` elements should use it."""

    def __init__(self, loop: Callable[..., Any]) -> None:
        self.loop = loop
        self._fn: Callable[..., Any] | None = None

    @staticmethod
    def use(size: int) -> bool:
        if not ENABLED:
            return False
        return size >= MIN_SIZE_LOADED if _loaded else (_worth_loading and size >= MIN_SIZE)

    def __call__(self, *args: Any) -> Any:
        fn = self._fn
        if fn is None:
            global _loaded, ENABLED
            try:
                from numba import njit
            except ImportError as err:
                # Installed but unusable (say, built for another numpy): this call runs the loop as
                # plain Python, the same arithmetic, and every later call takes its numpy reference.
                ENABLED = False
                warnings.warn(f"numba cannot be imported ({err}); netswarm uses its numpy code",
                              RuntimeWarning, stacklevel=2)
                return self.loop(*args)
            # fastmath stays off: it would let LLVM reorder and fuse the arithmetic a twin repeats.
            fn = self._fn = njit(cache=True, nogil=True, fastmath=False)(self.loop)
            _loaded = True
        return fn(*args)
