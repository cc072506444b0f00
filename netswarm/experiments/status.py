"""How far a sweep has got in its store and what is left of it: ``netswarm sweep SWEEP --status``.

A paper sweep at the paper's 100 seeds can take longer than one sitting (Fig. 9: about 26 core-hours,
nearly all of them in its egalitarian points at N = 20 and 30), and a store is resumed where it stopped.
Before resuming, a user wants to know what the store holds for this sweep file: per point, how many of
its seeds are finished, how many of the sweep's first seeds are finished without a gap (what a table read
now can stand on: resuming fills every point's earliest missing seeds first, ``runner.submission_order``),
and how long the rest will take. The estimate is each point's mean wall time over its finished runs times
its runs left: runs of one point cost much the same, while points differ by a factor of a hundred. A
point with runs left and none finished has no estimate, and then neither has the whole.
"""

from __future__ import annotations

import math
import sys
from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from netswarm.experiments.sweep import RunSpec

if TYPE_CHECKING:
    from rich.console import Console

__all__ = ["PointStatus", "SweepStatus", "print_status", "report_console", "short_value", "sweep_status"]


def report_console() -> Console:
    """The console the sweep's tables print to: the terminal's width, or, printed to a file or pipe (a
    log), lines as long as a table needs rather than rich's default of 80 columns."""
    from rich.console import Console

    return Console(width=None if sys.stdout.isatty() else 240)


def short_value(value: Any) -> str:
    """A compact spelling of an override for a table: ``[bernoulli(p=0.1)]``, ``uniform(0.0,0.2)``."""
    if isinstance(value, list):
        return "[" + ",".join(short_value(v) for v in value) + "]"
    if isinstance(value, dict):
        rest = {k: v for k, v in value.items() if k != "kind"}
        inner = ",".join(f"{k}={short_value(v)}" for k, v in rest.items())
        return f"{value['kind']}({inner})" if "kind" in value else "{" + inner + "}"
    return str(value)


@dataclass(frozen=True)
class PointStatus:
    """One point of the sweep: its runs in the store, by status, and what is left."""

    index: int
    overrides: dict[str, Any]
    seeds: int           # runs of this point in the sweep (one per seed)
    finished: int
    failed: int          # raised (retried by the next sweep)
    died: int            # its worker died (retried by the next sweep)
    seeds_unbroken: int  # of the sweep's seeds, in its order, how many are finished before the first gap
    wall_mean_s: float   # mean wall time of the finished runs; NaN when none
    left_core_s: float   # wall_mean_s x runs not finished: 0 when none are left, NaN when unknown

    @property
    def left(self) -> int:
        return self.seeds - self.finished


@dataclass(frozen=True)
class SweepStatus:
    """A sweep file's runs in one store."""

    name: str
    total: int
    points: tuple[PointStatus, ...]
    codes: dict[str | None, int]  # code fingerprint -> finished runs (None: before fingerprints)

    @property
    def finished(self) -> int:
        return sum(p.finished for p in self.points)

    @property
    def failed(self) -> int:
        return sum(p.failed for p in self.points)

    @property
    def died(self) -> int:
        return sum(p.died for p in self.points)

    @property
    def left(self) -> int:
        return self.total - self.finished

    @property
    def seeds_unbroken(self) -> int:
        """The seeds every point has finished without a gap (the least over the points)."""
        return min((p.seeds_unbroken for p in self.points), default=0)

    @property
    def left_core_s(self) -> float:
        """Core-seconds the unfinished runs need, from each point's finished ones (NaN if any point with
        runs left has none finished)."""
        return sum(p.left_core_s for p in self.points)


def sweep_status(name: str, specs: Sequence[RunSpec], statuses: Mapping[str, str],
                 finished: Mapping[str, tuple[float, str | None]]) -> SweepStatus:
    """The status of ``specs`` (one sweep file, expanded) given the store's ``statuses`` (run key ->
    status) and, for its finished rows, ``finished`` (run key -> (wall time in s, code fingerprint)).
    Rows of keys the sweep does not produce (stale rows) are not counted."""
    by_point: dict[int, list[RunSpec]] = defaultdict(list)
    for s in specs:
        by_point[s.point_index].append(s)
    seed_rank = {seed: i for i, seed in enumerate(dict.fromkeys(s.seed for s in specs))}
    points = []
    codes: Counter[str | None] = Counter()
    for index in sorted(by_point):
        runs = sorted(by_point[index], key=lambda s: seed_rank[s.seed])
        state = [statuses.get(s.key) for s in runs]
        walls = [finished[s.key][0] for s, st in zip(runs, state, strict=True) if st == "finished"]
        codes.update(finished[s.key][1] for s, st in zip(runs, state, strict=True) if st == "finished")
        unbroken = next((i for i, st in enumerate(state) if st != "finished"), len(state))
        left = len(runs) - len(walls)
        mean = sum(walls) / len(walls) if walls else math.nan
        points.append(PointStatus(
            index=index, overrides=runs[0].overrides, seeds=len(runs), finished=len(walls),
            failed=state.count("failed"), died=state.count("died"), seeds_unbroken=unbroken,
            wall_mean_s=mean, left_core_s=0.0 if left == 0 else left * mean))
    return SweepStatus(name=name, total=len(specs), points=tuple(points), codes=dict(codes))


def _hours(core_s: float) -> str:
    return "unknown" if math.isnan(core_s) else f"{core_s / 3600:.1f}"


def print_status(status: SweepStatus, where: str, *, workers: int, this_code: str,
                 max_points: int = 100) -> None:
    """Print ``status`` (of the store at ``where``): totals, what is left on ``workers`` workers, the codes
    that made the finished runs, and a table of the points."""
    from rich.markup import escape
    from rich.table import Table

    console = report_console()
    s = status
    share = 100.0 * s.finished / s.total if s.total else 0.0
    console.print(f"{escape(s.name)} in {escape(where)}: {s.finished:,} of {s.total:,} runs finished "
                  f"({share:.1f} %), {s.failed} failed, {s.died} died, {s.left:,} to run")
    console.print(f"every point has its first {s.seeds_unbroken} seeds finished")
    if s.left:
        left = s.left_core_s
        wall = "" if math.isnan(left) else f" ({left / 3600 / workers:.1f} h on {workers} workers)"
        console.print(f"left: about {_hours(left)} core-hours{wall}, from each point's mean wall time"
                      + ("; a point with no finished run has no estimate" if math.isnan(left) else ""))
    for code, n in sorted(s.codes.items(), key=lambda kv: (-kv[1], str(kv[0]))):
        mark = " (this code)" if code == this_code else ""
        console.print(f"{n:,} finished runs by {escape(code or 'code from before fingerprints')}{mark}")
    params = list(dict.fromkeys(k for p in s.points for k in p.overrides))
    t = Table(title="per point", title_justify="left")
    t.add_column("#", justify="right")
    for k in params:
        t.add_column(k.rsplit(".", 1)[-1], overflow="fold")
    for head in ("finished", "unbroken", "failed", "died", "wall s", "left core-h"):
        t.add_column(head, justify="right")
    for p in s.points[:max_points]:
        cells = [escape(short_value(p.overrides[k])) if k in p.overrides else "" for k in params]
        wall = "" if math.isnan(p.wall_mean_s) else f"{p.wall_mean_s:.1f}"
        t.add_row(str(p.index), *cells, f"{p.finished}/{p.seeds}", str(p.seeds_unbroken), str(p.failed),
                  str(p.died), wall, _hours(p.left_core_s))
    console.print(t)
    if len(s.points) > max_points:
        console.print(f"... and {len(s.points) - max_points} more points")
