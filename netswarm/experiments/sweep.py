"""Sweeps: a base scenario, a set of parameter overrides, and seeds — expanded into runs.

A *sweep file* (TOML) names a base scenario (``base = "../paper/fig8_line_n10.toml"``, relative to the sweep
file, or an inline ``[scenario]`` table), a ``[grid]`` of dotted keys each mapped to a list of values (their
cartesian product), and/or ``[[points]]``, a list of explicit override tables, plus ``seeds`` (a count k,
meaning seeds 1..k, or an explicit list)::

    name = "loss"
    base = "../examples/small.toml"
    seeds = 10
    [grid]
    "radio.loss" = [[], [{ kind = "bernoulli", p = 0.1 }], [{ kind = "bernoulli", p = 0.3 }]]
    swarm.n_robots = [5, 10]

When both are given, every explicit point is combined with every grid combination (a key may not be in
both). Each combination is one *point*; each (point, seed) is one *run*.

The layers, in the style of Mesa's ``batch_run``:

* :func:`load_sweep` / :func:`parse_sweep` validate the file (one-line :class:`ScenarioError`, like
  scenarios) into a :class:`Sweep`;
* :func:`expand` is pure and deterministic: it builds and validates every point's scenario (so a bad grid
  value is reported before anything runs) and returns one :class:`RunSpec` per run, each with a *run key*
  — a hash of the base scenario, the point's overrides and the seed, independent of the point's position
  in the grid — which is the run's identity in the results store;
* running them — :func:`~netswarm.experiments.runner.run_one` for one run, and
  :func:`~netswarm.experiments.runner.execute` on a Dask cluster — is :mod:`netswarm.experiments.runner`'s
  job: this module never imports the simulator or Dask.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from netswarm.config import Scenario, ScenarioError, load_scenario, parse_scenario, read_toml
from netswarm.schema import SEED_MAX, PluginConfig

__all__ = [
    "MAX_RUNS",
    "MAX_SEEDS",
    "RunSpec",
    "Sweep",
    "SweepFile",
    "canonical_json",
    "expand",
    "load_sweep",
    "n_runs",
    "parse_sweep",
    "run_fingerprint",
    "value_at",
]

_NAME = r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$"

# A sweep is expanded in memory and each run is a row of the store: bound both before anything is built.
MAX_SEEDS = 100_000
MAX_RUNS = 1_000_000


def canonical_json(value: Any) -> str:
    """The one JSON text of ``value`` that hashes are taken over: sorted keys, no spaces, no NaN."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def _digest(value: Any, length: int) -> str:
    return hashlib.sha256(canonical_json(value).encode("ascii")).hexdigest()[:length]


# Scenario fields added after stores were made: (field, the value at which a run is the run made before
# the field existed, the fields that matter only at other values; all in the field's table). At that
# value they are all left out of run keys and fingerprints, so the stores made before stay valid (a new
# field must not orphan every finished run); at any other value they are part of the key, as every
# field is.
LATER_FIELDS: tuple[tuple[str, Any, tuple[str, ...]], ...] = (
    ("run.start", "oracle", ("run.start_delay_s", "run.start_hops")),
    ("motion.neighbour_estimate", "last_heard", ()),
    ("leader.leader_wait", "none", ("leader.wait_neighbours", "leader.wait_depth")),
    ("leader.lost_follower", "stop", ("leader.lost_heading_s",)),
    ("leader.rear_attraction", 0.0, ()),
    # The default, not the earlier wiring ("full"): it acts only where a walk would otherwise be held
    # still, which no run in the stores made before it does (issue #13: 5,207 walking rounds of the
    # Fig. 10 runs never came near its threshold; nine of their runs checked bit for bit).
    ("obstacles.walker_topology", "bounded", ()),
    # Used only by leader_wait = "stretch", added after the "depth" runs of robust_leader.toml.
    ("leader.stretch_slow_fraction", 0.95, ()),
    ("leader.stretch_stop_fraction", 0.99, ()),
    # The plug-in seams (netswarm.plugins), at the paper's controller and no extra metrics.
    ("motion.controller", {"kind": "paper"}, ()),
    ("run.metrics", [], ()),
    ("radio.hello_fields", [], ()),
    # The physical layer (issue #17), added after every store so far: the paper's disc.
    ("radio.phy", {"kind": "range"}, ()),
    # Rejoin over a gossiped roster (issue #13), added after the robust-leader store.
    ("leader.rejoin", "none", ("leader.member_timeout_s", "leader.rejoin_wait_s")),
    ("leader.wait_depth_patience_s", None, ()),
    # Local obstacle sensing (issue #13), added after the obstacle campaign: the whole-shape default.
    ("obstacles.sensing", "shape", ()),
    # The settled follower's stop (issue #12), added after the 100-seed Fig. 9 store: the paper's rule.
    ("leader.follower_stop", "paper", ()),
    # The leader's floor on beta_G/beta_T (issue #12), added with it: none beyond adaptive.ratio_min.
    ("leader.leader_beta_min", None, ()),
)


def key_identity(scenario: Mapping[str, Any]) -> dict[str, Any]:
    """``scenario`` (a JSON-ready dict) as keys see it: :data:`LATER_FIELDS` at their old values left out."""
    out = dict(scenario)
    for dotted, old_value, companions in LATER_FIELDS:
        table, key = dotted.split(".")
        node = out.get(table)
        if isinstance(node, dict) and node.get(key) == old_value:
            drop = {key, *(c.split(".")[1] for c in companions)}
            out[table] = {k: v for k, v in node.items() if k not in drop}
    return out


def run_fingerprint(scenario: Mapping[str, Any]) -> str:
    """What a run simulates: its resolved scenario with the seed, less the labels (name, description).

    Two runs with one fingerprint are the same run, bit for bit, when made by the same simulator code:
    this is what lets ``netswarm sweep --reuse`` take a row from another sweep's store instead of
    simulating it again (e.g. Fig. 11's no-GPS-error points are Fig. 8's runs).
    """
    return _digest({k: v for k, v in key_identity(scenario).items() if k not in ("name", "description")}, 32)


# --------------------------------------------------------------------------------------------- file
def _flatten_grid(table: Mapping[str, Any], prefix: str = "") -> dict[str, list[Any]]:
    """``{"swarm": {"n_robots": [5, 10]}}`` (TOML's unquoted dotted keys) -> ``{"swarm.n_robots": [5, 10]}``.

    Grid values are always lists, so any table inside ``[grid]`` can only be a group of dotted keys.
    """
    out: dict[str, list[Any]] = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten_grid(value, f"{dotted}."))
        elif isinstance(value, list) and value:
            out[dotted] = value
        else:
            raise ValueError(f"{dotted}: must be a non-empty list of values")
    return out


def _is_section(path: Sequence[str]) -> bool:
    """Whether ``path`` names a fixed sub-table of the scenario (``radio``, ``run``...), not a value.

    An explicit point may write ``radio.range_m = 350`` unquoted, which TOML turns into a ``radio`` table;
    such tables are entered. A table at a field selected by its ``kind`` (``radio.latency``: a
    :class:`~netswarm.schema.PluginConfig`, or a union) is a value and replaces the base's table as a whole.
    """
    model: Any = Scenario
    for key in path:
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return False
        info = model.model_fields.get(key)
        if info is None:
            return False
        model = info.annotation
    return isinstance(model, type) and issubclass(model, BaseModel) and not issubclass(model, PluginConfig)


def _flatten_point(table: Mapping[str, Any], prefix: tuple[str, ...] = ()) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = (*prefix, *key.split("."))
        if isinstance(value, Mapping) and _is_section(path):
            out.update(_flatten_point(value, path))
        else:
            out[".".join(path)] = value
    return out


class SweepFile(BaseModel):
    """The sweep file's schema, as written; :func:`parse_sweep` resolves it into a :class:`Sweep`."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: Annotated[str, Field(pattern=_NAME, max_length=120)] | None = None
    description: str = ""
    base: str | None = None
    scenario: dict[str, Any] | None = None
    grid: dict[str, list[Any]] = {}
    points: tuple[dict[str, Any], ...] = ()
    seeds: tuple[int, ...]

    @field_validator("grid", mode="before")
    @classmethod
    def _grid(cls, value: Any) -> Any:
        if not isinstance(value, Mapping):
            raise ValueError("must be a table of dotted keys -> lists of values")
        return _flatten_grid(value)

    @field_validator("points", mode="before")
    @classmethod
    def _points(cls, value: Any) -> Any:
        if not isinstance(value, list | tuple) or not all(isinstance(p, Mapping) for p in value):
            raise ValueError("must be a list of tables ([[points]])")
        flat = [_flatten_point(p) for p in value]
        for i, p in enumerate(flat):
            if not p:
                raise ValueError(f"[{i}]: an explicit point needs at least one override")
        return tuple(flat)

    @field_validator("seeds", mode="before")
    @classmethod
    def _seeds(cls, value: Any) -> Any:
        rule = (f"must be a count k in 1..{MAX_SEEDS:,} (seeds 1..k) or a list of at most {MAX_SEEDS:,} "
                f"distinct integers in 0..2**63-1")
        if isinstance(value, bool):
            raise ValueError(rule)
        if isinstance(value, int):
            if not 1 <= value <= MAX_SEEDS:
                raise ValueError(rule)
            return tuple(range(1, value + 1))
        if (not isinstance(value, list | tuple) or not value or len(value) > MAX_SEEDS
                or not all(isinstance(s, int) and not isinstance(s, bool) and 0 <= s <= SEED_MAX
                           for s in value)
                or len(set(value)) != len(value)):
            raise ValueError(rule)
        return tuple(value)

    @model_validator(mode="after")
    def _consistent(self) -> SweepFile:
        if (self.base is None) == (self.scenario is None):
            raise ValueError('base: give exactly one of base = "scenario.toml" or a [scenario] table')
        overrides = [("grid", k) for k in self.grid] + [
            (f"points[{i}]", k) for i, p in enumerate(self.points) for k in p]
        for where, key in overrides:
            if key == "seed" or key.startswith("seed."):
                raise ValueError(f"{where}.seed: set seeds with the sweep's seeds, not an override")
        for i, p in enumerate(self.points):
            both = sorted(set(p) & set(self.grid))
            if both:
                raise ValueError(f"points[{i}].{both[0]}: also in [grid]; a key may be in only one")
        return self


def _format_error(err: ValidationError) -> str:
    first = err.errors()[0]
    loc = ".".join(str(part) for part in first["loc"])
    msg = str(first["msg"])
    if msg.startswith("Value error, "):
        msg = msg.removeprefix("Value error, ")
        head = msg.split(" ")[0]
        # A validator that names a sub-field ("radio.range_m: ...", "[2]: ...") goes after the location.
        if head.endswith(":"):
            sep = "" if head.startswith("[") or not loc else "."
            return f"{loc}{sep}{msg}" if loc else msg
    if first["type"] == "extra_forbidden":
        msg = "unknown key"
    elif first["type"] == "missing":
        msg = "required"
    return f"{loc or '<sweep>'}: {msg}"


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: the resolved base scenario, grid (dotted key -> values), explicit points, seeds."""

    name: str
    base: Scenario
    grid: dict[str, list[Any]] = field(hash=False)
    points: tuple[dict[str, Any], ...] = field(hash=False)
    seeds: tuple[int, ...]
    description: str = ""
    source: Path | None = None


def parse_sweep(data: Mapping[str, Any], *, base_dir: Path | None = None,
                default_name: str | None = None) -> Sweep:
    """Validate a sweep mapping; ``base`` is resolved against ``base_dir`` (the sweep file's directory)."""
    try:
        sf = SweepFile.model_validate(dict(data))
    except ValidationError as err:
        raise ScenarioError(_format_error(err)) from None
    name = sf.name or default_name
    if name is None or not re.match(_NAME, name):
        # The name becomes the default store's file name: no path separators, no leading dot.
        raise ScenarioError(f"name: required (the default, {name!r}, is not a valid name)"
                            if name else "name: required")
    if sf.base is not None:
        path = Path(sf.base)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        try:
            base = load_scenario(path)
        except ScenarioError as err:
            raise ScenarioError(f"base: {err}") from None
    else:
        try:
            base = parse_scenario(sf.scenario or {})
        except ScenarioError as err:
            raise ScenarioError(f"scenario.{err}") from None
    return Sweep(name=name, base=base, grid=dict(sf.grid), points=sf.points, seeds=sf.seeds,
                 description=sf.description)


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep TOML file (its name defaults to the file's stem)."""
    p = Path(path)
    data = read_toml(p, "sweep file")
    return dataclasses.replace(parse_sweep(data, base_dir=p.parent, default_name=p.stem), source=p)


# --------------------------------------------------------------------------------------------- expansion
@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: which point (its overrides), which seed, and the run key identifying it.

    ``scenario`` is the point's complete scenario (base + overrides, ``seed`` set to the run's seed) as a
    JSON-ready dict: all a worker needs. ``overrides`` are as the schema normalises them (``300`` for a
    float field reads back ``300.0``; a loss table gets its defaults), so equal scenarios spelled
    differently share a key.
    """

    sweep: str
    point_index: int
    point_id: str
    overrides: dict[str, Any] = field(hash=False)
    seed: int
    key: str
    scenario: dict[str, Any] = field(hash=False, repr=False)


def value_at(data: Mapping[str, Any], dotted: str) -> Any:
    """The value at a dotted key (``"radio.range_m"``) of a nested mapping; KeyError if there is none."""
    node: Any = data
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise KeyError(dotted)
        node = node[part]
    return node


def _describe(overrides: Mapping[str, Any]) -> str:
    # A label for errors, built before the values are validated: NaN and infinity spell as themselves.
    return ", ".join(f"{k}={json.dumps(v, sort_keys=True, separators=(',', ':'), default=str)}"
                     for k, v in overrides.items()) or "(base)"


def n_runs(sweep: Sweep) -> int:
    """How many runs ``sweep`` expands to, without expanding it."""
    points = max(1, len(sweep.points))
    for values in sweep.grid.values():
        points *= len(values)
    return points * len(sweep.seeds)


def _base_identity(base: Scenario) -> dict[str, Any]:
    # The base's own seed never reaches a run (the sweep's seeds do): leave it out of the key.
    data = key_identity(base.model_dump(mode="json"))
    data.pop("seed", None)
    return data


def _points(sweep: Sweep) -> Iterator[tuple[str, dict[str, Any]]]:
    """(label for errors, overrides) of every point: each explicit point with each grid combination."""
    keys = list(sweep.grid)
    for i, point in enumerate(sweep.points or ({},)):
        for values in itertools.product(*sweep.grid.values()):
            combo = dict(zip(keys, values, strict=True))
            label = f"points[{i}]" if sweep.points else ""
            if combo:
                label = f"{label} with grid ({_describe(combo)})" if label else f"grid ({_describe(combo)})"
            yield label or "base", {**point, **combo}


def expand(sweep: Sweep, *, check: Callable[[Scenario], object] | None = None) -> list[RunSpec]:
    """Every run of ``sweep``, point by point (grid in file order, the first key slowest), then by seed.

    Pure and deterministic. Builds each point's scenario, so an override that makes an invalid scenario is
    a :class:`ScenarioError` naming the point, before any run starts; so is a point that duplicates another,
    and a sweep of more than :data:`MAX_RUNS` runs. ``check`` (e.g.
    :func:`netswarm.budget.check_runnable`) is applied to each point's scenario; its
    :class:`ScenarioError` is reported the same way.
    """
    total = n_runs(sweep)
    if total > MAX_RUNS:
        raise ScenarioError(f"grid: the sweep has {total:,} runs (points x seeds), more than the "
                            f"{MAX_RUNS:,} one sweep may hold; split it into several sweep files")
    base_id = _base_identity(sweep.base)
    specs: list[RunSpec] = []
    seen: dict[str, str] = {}
    for index, (where, overrides) in enumerate(_points(sweep)):
        try:
            scenario = sweep.base.with_overrides(overrides)
            if check is not None:
                check(scenario)
        except ScenarioError as err:
            raise ScenarioError(f"{where}: {err}") from None
        resolved = scenario.model_dump(mode="json")
        normal = {k: value_at(resolved, k) for k in sorted(overrides)}
        point_id = _digest(normal, 12)
        if point_id in seen:
            raise ScenarioError(f"{where}: the same point as {seen[point_id]}")
        seen[point_id] = where
        for seed in sweep.seeds:
            specs.append(RunSpec(
                sweep=sweep.name, point_index=index, point_id=point_id, overrides=normal, seed=seed,
                key=_digest({"base": base_id, "overrides": normal, "seed": seed}, 32),
                scenario={**resolved, "seed": seed}))
    return specs
