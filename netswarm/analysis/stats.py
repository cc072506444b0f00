"""The statistics every netswarm figure and table uses: means with small-sample 95 % confidence intervals.

A point's estimate is the mean over its n seeds plus or minus t * s / sqrt(n), t the 97.5 % quantile of
Student's t with n - 1 degrees of freedom (2.776 at n = 5, 1.984 at n = 100), never the normal 1.96: the
sweeps run 5 to 100 seeds. A metric a run leaves undefined (NaN or None: nobody arrived, nothing sent) is
left out of the mean, and an estimate over no defined value is NaN with n = 0, never a number. Rows are
the store's (``netswarm.experiments.store.results``): a run's overrides in ``params``, its metrics by name.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

__all__ = ["Estimate", "FiguresError", "Row", "case_of", "diff_ci", "group", "isnan_value", "load_store",
           "mean_ci", "p", "rejoin_suffix", "rows_by", "t95", "table_main"]

Row = dict[str, Any]


class FiguresError(Exception):
    """A problem with the input stores; ``str()`` is one line."""


# --------------------------------------------------------------------------------------------- stats
@dataclass(frozen=True)
class Estimate:
    """Mean of one metric over the seeds of one point, with the half-width of its 95 % CI."""

    mean: float
    ci: float
    n: int

    def fmt(self, digits: int = 3) -> str:
        if self.n == 0 or math.isnan(self.mean):
            return "—"
        if math.isnan(self.ci):
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} ± {self.ci:.{digits}f}"


def t95(dof: float) -> float:
    """The two-sided 95 % quantile of Student's t with ``dof`` degrees of freedom (1.96 as dof -> inf)."""
    return float(stats.t.ppf(0.975, dof))


def mean_ci(values: Iterable[Any]) -> Estimate:
    """Mean and t95(n - 1) * standard error (sample std, ddof = 1) of the n finite values; NaN/None skipped.

    One value has no spread estimate: its CI is NaN. No values: mean NaN, n = 0.
    """
    x = np.array([float(v) for v in values if v is not None and not isnan_value(v)], dtype=float)
    x = x[np.isfinite(x)]
    n = int(x.shape[0])
    if n == 0:
        return Estimate(math.nan, math.nan, 0)
    if n == 1:
        return Estimate(float(x[0]), math.nan, 1)
    return Estimate(float(x.mean()), t95(n - 1) * float(x.std(ddof=1)) / math.sqrt(n), n)


def isnan_value(v: Any) -> bool:
    """Whether a metric value is undefined (None or NaN)."""
    return isinstance(v, float) and math.isnan(v)


def group(rows: Iterable[Row], key: Callable[[Row], Any],
          metric: str | Callable[[Row], Any]) -> dict[Any, Estimate]:
    """Rows grouped by ``key(row)``, each group's ``metric`` (a column name or a function) as an Estimate."""
    buckets: dict[Any, list[Any]] = defaultdict(list)
    get = (lambda r: r.get(metric)) if isinstance(metric, str) else metric
    for r in rows:
        buckets[key(r)].append(get(r))
    return {k: mean_ci(v) for k, v in buckets.items()}


def rows_by(rows: Iterable[Row], *keys: Callable[[Row], Any]) -> dict[tuple[Any, ...], list[Row]]:
    """Rows grouped by the tuple of ``key(row)`` for each of ``keys`` (one table line per cell)."""
    out: dict[tuple[Any, ...], list[Row]] = defaultdict(list)
    for r in rows:
        out[tuple(key(r) for key in keys)].append(r)
    return out


def diff_ci(a: Estimate, b: Estimate) -> Estimate:
    """a - b for independent samples (two :func:`mean_ci` estimates): Welch's t interval. The standard
    errors (each CI over its t95(n - 1)) add in quadrature; the degrees of freedom are Welch-Satterthwaite's.
    """
    if math.isnan(a.ci) or math.isnan(b.ci):
        return Estimate(a.mean - b.mean, math.nan, min(a.n, b.n))
    va, vb = (a.ci / t95(a.n - 1)) ** 2, (b.ci / t95(b.n - 1)) ** 2
    if va + vb == 0.0:
        return Estimate(a.mean - b.mean, 0.0, min(a.n, b.n))
    dof = (va + vb) ** 2 / (va**2 / (a.n - 1) + vb**2 / (b.n - 1))
    return Estimate(a.mean - b.mean, t95(dof) * math.sqrt(va + vb), min(a.n, b.n))


# --------------------------------------------------------------------------------------------- input
def load_store(path: Path) -> list[Row]:
    """Finished rows of one store (``netswarm.experiments.store.results``)."""
    from netswarm.experiments.store import StoreError, results

    try:
        return results(path)
    except StoreError as err:
        raise FiguresError(str(err)) from None


def table_main(argv: list[str] | None, doc: str, prog: str,
               tables: Sequence[tuple[str, Callable[[list[Row]], str]]]) -> int:
    """The main of the table scripts (``fidelity.py``, ``robustness.py``): read a directory of stores
    and print each ``(name, table)``'s Markdown from ``<dir>/<name>.sqlite`` under a heading, skipping
    (with a note on stderr) the stores that are missing; exit status 2 if none was found."""
    ap = argparse.ArgumentParser(prog=prog, description=doc.splitlines()[0])
    ap.add_argument("stores", type=Path, help="directory holding the .sqlite stores")
    stores = ap.parse_args(argv).stores
    found = False
    for name, table in tables:
        path = stores / f"{name}.sqlite"
        if not path.is_file():
            print(f"({name}: no store at {path})", file=sys.stderr)
            continue
        found = True
        # The table function's one-line summary names the table when a store feeds several.
        what = " ".join((table.__doc__ or "").strip().split("\n\n")[0].split())
        print(f"### {name} ({path})" + (f": {what}" if what else "") + "\n")
        print(table(load_store(path)))
        print()
    if not found:
        print(f"{prog}: error: no store in {stores}", file=sys.stderr)
        return 2
    return 0


def p(row: Row, key: str, default: Any = None) -> Any:
    """A run's override for dotted ``key`` (its sweep point's parameters)."""
    return row["params"].get(key, default)


def rejoin_suffix(row: Row) -> str:
    """How a robust leader case's label names rejoin: " + rejoin" (``leader.rejoin = "roster"``), then
    " + patience" (``leader.wait_depth_patience_s``); empty for neither."""
    rejoin = " + rejoin" if p(row, "leader.rejoin", "none") == "roster" else ""
    return rejoin + (" + patience" if p(row, "leader.wait_depth_patience_s") is not None else "")


def case_of(row: Row) -> str:
    """Message-loss sweeps: "leaderless", "leader" (hierarchical, the paper's rules), "leader, robust"
    (the robust variant of docs/message-loss.md, depth-paced), "leader, robust (stretch)" (the same,
    stretch-paced), either with " + rejoin" (``leader.rejoin = "roster"``) and " + patience"
    (``leader.wait_depth_patience_s``), or "obstacle" (leaderless + obstacle)."""
    strategy = row.get("strategy") or p(row, "leader.strategy", "leaderless")
    has_obstacle = not math.isnan(row.get("obstacle_clearance_min_m") or math.nan) or bool(
        p(row, "obstacles.shapes", None))
    if strategy == "hierarchical":
        if p(row, "leader.lost_follower", "stop") == "heading":
            stretch = p(row, "leader.leader_wait") == "stretch"
            return ("leader, robust (stretch)" if stretch else "leader, robust") + rejoin_suffix(row)
        return "leader + obstacle" if has_obstacle else "leader"
    return "obstacle" if has_obstacle else "leaderless"
