"""A selection: which of a sweep's runs to do (or report on) now — ``--only KEY=VALUE`` and ``--seeds``.

A paper sweep at 100 seeds can be tens of core-hours, and its points differ in cost by a factor of a
hundred (Fig. 9: its hierarchical half is about 2 of the 27 core-hours). A user often wants part of it
first — one strategy, one swarm size, the first twenty seeds — into the store the whole sweep will fill,
under the whole sweep's run keys, so that the table read afterwards is the sweep's own. A selection is
that part: pure, applied to :func:`~netswarm.experiments.sweep.expand`'s runs, never to the file, so a
selected run is the sweep's run, key for key.

* ``--only KEY=VALUE`` keeps the runs whose resolved scenario has VALUE at the dotted KEY (any scenario
  field, overridden by the sweep or not). VALUE is a TOML value (``30``, ``"ideal"``, ``[{kind =
  "bernoulli", p = 0.1}]``) or a bare word, read as a string (``hierarchical``); it is normalised through
  the scenario schema as an override would be (``300`` is ``300.0`` for a float field, a loss table gets
  its defaults). Repeating a key keeps the runs that have any of its values; different keys must all
  match.
* ``--seeds 1-20,31`` keeps the runs of those seeds, each one of the sweep's.

A selection that keeps no run is an error naming what the sweep has instead, not an empty sweep.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Sequence
from typing import Any

from netswarm.config import ScenarioError
from netswarm.experiments.sweep import RunSpec, Sweep, canonical_json, value_at

__all__ = ["parse_only", "parse_seeds", "select"]

_SEED_ITEM = re.compile(r"^\s*(\d+)\s*(?:-\s*(\d+)\s*)?$")
_DOTTED = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


def parse_only(items: Sequence[str]) -> dict[str, list[Any]]:
    """``["swarm.n_robots=20", "swarm.n_robots=30", "leader.strategy=hierarchical"]`` -> key -> values."""
    out: dict[str, list[Any]] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not _DOTTED.match(key):
            raise ScenarioError(f"--only: must be KEY=VALUE with a dotted scenario key, got {item!r}")
        text = text.strip()
        if not text:
            raise ScenarioError(f"--only: {key}: give a value after '='")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            if not re.match(r"^[A-Za-z0-9_.+-]+$", text):
                raise ScenarioError(
                    f"--only: {key}: {text!r} is neither a TOML value nor a bare word") from None
            value = text  # a bare word: ``hierarchical`` for ``"hierarchical"``
        out.setdefault(key, []).append(value)
    return out


def parse_seeds(text: str) -> frozenset[int]:
    """``"1-20,31"`` -> {1, ..., 20, 31}: comma-separated seeds and inclusive ranges."""
    seeds: set[int] = set()
    for part in text.split(","):
        m = _SEED_ITEM.match(part)
        if m is None:
            raise ScenarioError(f"--seeds: must be seeds and ranges like 1-20,31, got {text!r}")
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) is not None else lo
        if hi < lo:
            raise ScenarioError(f"--seeds: the range {lo}-{hi} runs backwards")
        if hi - lo >= 1_000_000:
            raise ScenarioError(f"--seeds: the range {lo}-{hi} is longer than any sweep's seeds")
        seeds.update(range(lo, hi + 1))
    return frozenset(seeds)


def _normal(sweep: Sweep, key: str, value: Any) -> Any:
    """``value`` as the schema stores it at ``key`` (what a run's resolved scenario holds)."""
    try:
        resolved = sweep.base.with_overrides({key: value}).model_dump(mode="json")
    except ScenarioError:
        # Valid only beside the sweep's other overrides (or not at all): compare it as written; a value
        # no run has is reported below with the values the runs do have.
        return value
    return value_at(resolved, key)


def _spell(value: Any) -> str:
    return value if isinstance(value, str) else canonical_json(value)


def select(specs: Sequence[RunSpec], sweep: Sweep, *, only: dict[str, list[Any]] | None = None,
           seeds: frozenset[int] | None = None) -> list[RunSpec]:
    """The runs of ``specs`` (``sweep``'s expansion) that the selection keeps, in their order.

    Raises a one-line :class:`ScenarioError` for a key that is no scenario field, a seed the sweep does
    not have, or a value no run has (naming the values the runs do have).
    """
    kept = list(specs)
    if seeds is not None:
        missing = sorted(seeds - set(sweep.seeds))
        if missing:
            raise ScenarioError(f"--seeds: {missing[0]} is not one of the sweep's seeds "
                                f"({len(missing)} of the {len(seeds)} asked for are not)")
        kept = [s for s in kept if s.seed in seeds]
    for key, values in (only or {}).items():
        try:
            have = [value_at(s.scenario, key) for s in kept]
        except KeyError:
            raise ScenarioError(f"--only: {key}: no such scenario field") from None
        wanted = [_normal(sweep, key, v) for v in values]
        for asked, normal in zip(values, wanted, strict=True):
            if normal not in have:
                present = list(dict.fromkeys(_spell(h) for h in have))
                shown = ", ".join(present[:8]) + (", ..." if len(present) > 8 else "")
                raise ScenarioError(f"--only: {key}: no run of the sweep has {_spell(asked)} "
                                    f"(its runs have {shown})")
        kept = [s for s, h in zip(kept, have, strict=True) if h in wanted]
    return kept
