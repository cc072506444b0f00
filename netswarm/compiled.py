"""Compiled twins of hot numpy functions (issue #16), and whether calls use them.

A twin is a C function (``netswarm/kernels_c/``, built with the package) that repeats the arithmetic of
a numpy reference in the same order, so the two give the same floats bit for bit: the tests compare
them on random inputs, and whole runs with every call on its twin against runs on numpy alone. Only
elementwise IEEE operations (+, -, *, /, sqrt, comparisons), sums in the reference's own order and
integer work go into a twin; numpy's ``einsum`` and transcendental functions (``arctan``) choose their
summation order and SIMD code per CPU, so they stay numpy on both paths.

Why compile: a control round is a few hundred numpy calls, and on the arrays of a swarm of 30 to 10,000
robots each call's fixed cost, not its arithmetic, is most of the round; a twin does the work of several
calls in one. Why C: the module loads in about a millisecond, so every run, paper scale included, takes
its twins. (A numba JIT did the same before; its 0.3 s start and 130 MiB a process kept it to large,
long runs.)

``NETSWARM_KERNELS`` (read once, at import): ``compiled`` (the default) or ``numpy`` (the references
everywhere). Where the extension was not built (no C compiler at install), every call takes its
reference, with one warning at import; results are the same, only slower.
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Callable
from typing import Any

__all__ = ["ENABLED", "Twin"]

_MODE = os.environ.get("NETSWARM_KERNELS", "compiled")
if _MODE not in ("compiled", "numpy"):
    # Bad input, as the command line reports it: one line naming the setting, exit status 2.
    print(f"NETSWARM_KERNELS: must be 'compiled' or 'numpy', got {_MODE!r}", file=sys.stderr)
    raise SystemExit(2)

_kernels: Any = None
if _MODE == "compiled":
    try:
        from netswarm import _kernels
    except ImportError as err:
        warnings.warn(f"netswarm's compiled twins are not built ({err}); every call runs its numpy "
                      "reference (the same results, slower; reinstall with a C compiler to build them)",
                      RuntimeWarning, stacklevel=2)

# Whether calls take their twins (tests switch it to compare the two paths).
ENABLED = _kernels is not None


class Twin:
    """The compiled twin of a numpy reference: the function ``name`` of ``netswarm._kernels``."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._fn: Callable[..., Any] | None = getattr(_kernels, name) if _kernels is not None else None

    @staticmethod
    def use() -> bool:
        """Whether calls take their twins now."""
        return ENABLED

    def __call__(self, *args: Any) -> Any:
        if self._fn is None:
            raise RuntimeError(f"netswarm._kernels.{self.name}: the compiled twins are not built")
        return self._fn(*args)
