"""Hypothesis profiles for the suite.

``ci`` (the default): no per-example deadline — the suite runs beside sweeps on a 2-core machine, and
speed is the benchmark's business, not a test's — and derandomised, so the suite's examples are the same
on every run and a pass or a failure reproduces. ``explore`` (``HYPOTHESIS_PROFILE=explore``, or
``make explore``) draws fresh random examples and more of them, to look for new counterexamples.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", deadline=None, derandomize=True, print_blob=True)
settings.register_profile("explore", deadline=None, max_examples=1000, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
