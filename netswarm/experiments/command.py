"""``netswarm sweep``: run a sweep file with a progress bar, or export a store as CSV, Parquet or an archive.

``netswarm sweep SWEEP.toml [--store PATH] [--scheduler tcp://HOST:PORT] [--workers N] [--quiet]`` expands
the sweep (every point validated first: a bad file or value exits with status 2 and runs nothing), skips
the runs the store (default ``out/<name>.sqlite``) holds as finished, runs the rest on Dask with a progress
bar (runs done / total, failures, time left) and prints a summary. A failed or died run does not stop the
sweep or change the exit status; the next invocation retries it. Ctrl-C (or SIGTERM) cancels the
outstanding runs and exits with 130; every finished row stays.

Run keys hash the resolved base scenario, so after the sweep file or the scenario model changes the old
rows no longer match; the sweep says how many such stale rows of its name the store holds, and
``--prune`` deletes them before running (figures and exports read every row of a store).

``--reuse OTHER.sqlite`` (repeatable) first copies, for each run not yet finished, a finished row of
OTHER with the same scenario and seed (:func:`~netswarm.experiments.sweep.run_fingerprint`): runs are
deterministic, so it is the same run, provided OTHER was made by the same simulator code.

Results of different code are never mixed silently. Every row records the fingerprint of the code that
ran it (:mod:`netswarm.fingerprint`). A store holding finished runs of this sweep made by other code is
refused (one line naming how many), unless ``--other-code keep`` (count them as done: the results mix
two simulators, knowingly) or ``--other-code rerun`` (run them again and replace their rows). ``--reuse``
skips rows of other code, and says how many, unless ``--other-code keep``.

``--only KEY=VALUE`` (repeatable) and ``--seeds 1-20,31`` run part of the sweep now — one strategy, the
first seeds — under the whole sweep's run keys, into its store (:mod:`netswarm.experiments.selection`);
the rest is there for the next invocation, and a run left out is not a stale row.

``netswarm sweep SWEEP.toml --status [--store PATH] [--workers N] [--only ...] [--seeds ...]`` runs
nothing: it prints how far the store has got with the sweep file (or the selection) and what is left
(:mod:`netswarm.experiments.status`).

``netswarm sweep [SWEEP.toml] --export FILE.csv|FILE.parquet|FILE.sqlite.gz [--store PATH]`` runs
nothing: it writes the store (that sweep's rows, or every row without a sweep file) as a flat table, one
line per run, or as a compressed copy of the store itself, to keep (:mod:`netswarm.experiments.export`).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import sqlite3
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

from netswarm.budget import check_runnable
from netswarm.config import ScenarioError
from netswarm.experiments.export import EXPORT_FORMATS, export, export_format
from netswarm.experiments.runner import SweepReport, connect, execute, runs_per_minute
from netswarm.experiments.selection import parse_only, parse_seeds, select
from netswarm.experiments.status import print_status, report_console, short_value, sweep_status
from netswarm.experiments.store import Store, StoreError
from netswarm.experiments.sweep import RunSpec, Sweep, expand, load_sweep, run_fingerprint
from netswarm.fingerprint import code_fingerprint
from netswarm.outputs import check_output_dir, check_output_file

__all__ = ["OTHER_CODE", "add_arguments", "check_scheduler", "other_code_keys", "sweep_command"]

EXIT_WRITE_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

# Per-point means in the summary: (metric, column heading, format).
_SUMMARY_METRICS = [
    ("travel_time_s", "T s", "{:.0f}"),
    ("travel_efficiency", "E_ff", "{:.3f}"),
    ("travel_variance_index", "L_var", "{:.4f}"),
    ("topology_stability", "S_ta", "{:.3f}"),
    ("connected_fraction", "conn", "{:.3f}"),
    ("packet_delivery_ratio", "PDR", "{:.3f}"),
]
_MAX_POINT_ROWS = 40

OTHER_CODE = ("refuse", "keep", "rerun")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``sweep`` subcommand's arguments."""
    p.add_argument("sweep", type=Path, nargs="?", help="sweep file (TOML)")
    p.add_argument("--store", type=Path, default=None, help="results store (default: out/<name>.sqlite)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="use the Dask cluster at ADDR (tcp://HOST:PORT) instead of a local one")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--export", type=Path, default=None, metavar="FILE",
                   help="write the store as FILE.csv or FILE.parquet (one line per run), or as "
                        "FILE.sqlite.gz (the store itself, compressed, to keep), and run nothing")
    p.add_argument("--reuse", type=Path, action="append", default=[], metavar="STORE",
                   help="copy a finished row of STORE (repeatable) for any run with the same scenario and "
                        "seed instead of simulating it; only for stores made by the same code")
    p.add_argument("--other-code", choices=OTHER_CODE, default="refuse",
                   help="finished rows made by other simulator code: refuse the store (default), keep "
                        "them as done, or rerun them and replace their rows")
    p.add_argument("--prune", action="store_true",
                   help="first delete this sweep's rows that the file no longer produces (stale rows)")
    p.add_argument("--status", action="store_true",
                   help="print how far the store has got with the sweep file (per point: seeds finished, "
                        "core-hours left) and run nothing")
    p.add_argument("--only", action="append", default=[], metavar="KEY=VALUE",
                   help="run (or report on) only the sweep's runs with VALUE at the dotted scenario KEY "
                        "(repeatable: a key repeated takes any of its values, different keys all must "
                        "match), e.g. --only leader.strategy=hierarchical")
    p.add_argument("--seeds", default=None, metavar="LIST",
                   help="run (or report on) only these of the sweep's seeds, e.g. 1-20,31")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")


def sweep_command(args: argparse.Namespace) -> int:
    try:
        if args.export is not None:
            if args.status:
                raise ScenarioError("--status: not with --export (each runs nothing of its own)")
            if args.only or args.seeds is not None:
                raise ScenarioError(f"{'--only' if args.only else '--seeds'}: not with --export (an "
                                    "export writes every row of the store, or of the sweep)")
            return _export(args)
        if args.status:
            return _status(args)
        return _run(args)
    except StoreError as err:
        print(f"netswarm: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except sqlite3.Error as err:  # e.g. a full disk: the rows committed so far stay
        print(f"netswarm: error: cannot write the store ({err})", file=sys.stderr)
        return EXIT_WRITE_FAILED


_SCHEDULER = re.compile(r"^(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})$")


def check_scheduler(address: str) -> None:
    """Refuse a ``--scheduler`` that is not ``tcp://HOST:PORT`` (or ``tls://``) with a port in 1..65535."""
    m = _SCHEDULER.match(address)
    if m is None or not 1 <= int(m.group(3)) <= 65535:
        raise ScenarioError(f"--scheduler: must be tcp://HOST:PORT (port 1..65535), got {address!r}")


def _export(args: argparse.Namespace) -> int:
    name = None
    store_path = args.store
    if args.sweep is not None:
        name = load_sweep(args.sweep).name
        store_path = store_path or Path("out") / f"{name}.sqlite"
    if store_path is None:
        raise ScenarioError("--store: give the store to export (or the sweep file)")
    check_output_file(args.export, "--export")
    if export_format(args.export) is None:
        raise ScenarioError(f"--export: the file name must end in {', '.join(EXPORT_FORMATS)}, "
                            f"not {args.export}")
    n = export(store_path, args.export, sweep=name)
    if not args.quiet:
        print(f"{n} runs written to {args.export}")
    return 0


def _check_workers(args: argparse.Namespace) -> None:
    if args.workers is not None and args.workers < 1:
        raise ScenarioError("--workers: must be >= 1")


def _status(args: argparse.Namespace) -> int:
    if args.sweep is None:
        raise ScenarioError("--status: give the sweep file whose runs to look for")
    _check_workers(args)
    sweep = load_sweep(args.sweep)
    every = expand(sweep)
    specs = _selected(args, sweep, every)
    store_path = args.store or Path("out") / f"{sweep.name}.sqlite"
    if not store_path.is_file():
        raise StoreError(f"--store: {store_path}: no such store")
    with Store(store_path) as store:
        statuses, finished = store.statuses(sweep.name), store.finished_costs(sweep.name)
    if len(specs) < len(every):
        print(f"the selection (--only, --seeds): {len(specs):,} of the sweep's {len(every):,} runs")
    print_status(sweep_status(sweep.name, specs, statuses, finished), str(store_path),
                 workers=args.workers or os.cpu_count() or 1, this_code=code_fingerprint())
    return 0


def _run(args: argparse.Namespace) -> int:
    if args.sweep is None:
        raise ScenarioError("sweep: a sweep file is required (or --export CSV --store PATH)")
    _check_workers(args)
    if args.workers is not None and args.scheduler is not None:
        raise ScenarioError("--workers: only for the local cluster, not with --scheduler")
    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    sweep = load_sweep(args.sweep)
    # Validates every point, and that this machine can run it, before the store or the cluster is touched.
    every = expand(sweep, check=check_runnable)
    specs = _selected(args, sweep, every)
    store_path = args.store or Path("out") / f"{sweep.name}.sqlite"
    # Pruning and stale rows are judged against the whole sweep: a run left out by --only is not stale.
    every_key = {s.key for s in every}
    keys = {s.key for s in specs}
    already = 0
    rerun: set[str] = set()
    if args.store is None and not store_path.parent.is_dir():
        # The default place, out/, is created (one level, by Store) like run's --out; a given --store's
        # parent never is (checked here, before the store or the cluster is touched).
        check_output_dir(store_path.parent, "--store (default out/<name>.sqlite)")
    else:
        check_output_file(store_path, "--store")
    if store_path.is_file():
        with Store(store_path) as peek:
            if args.prune:
                gone = peek.prune(sweep.name, every_key)
                if gone and not args.quiet:
                    print(f"{sweep.name}: pruned {gone} stale rows", file=sys.stderr)
            already = len(peek.finished_keys() & keys)
            rerun = other_code_keys(peek.finished_codes(), keys, args, store_path, sweep.name)
            already -= len(rerun)
            stale = sum(1 for k in peek.statuses(sweep.name) if k not in every_key)
            if stale and not args.quiet:
                print(f"{sweep.name}: {stale} rows of this sweep in {store_path} are not runs of this file "
                      "(an older sweep file or scenario model); --prune deletes them", file=sys.stderr)
    for other in args.reuse:
        if not other.is_file():
            raise StoreError(f"--reuse: {other}: no such store")
    t0 = time.perf_counter()
    if args.reuse and already < len(specs):
        with Store(store_path) as store:
            copied, skipped = _reuse(specs, store, args.reuse, keep_other_code=args.other_code == "keep")
        already += copied
        if not args.quiet:
            print(f"{sweep.name}: {copied} runs copied from {', '.join(map(str, args.reuse))}",
                  file=sys.stderr)
            if skipped:
                print(f"{sweep.name}: {skipped} matching rows skipped: made by other code "
                      "(--other-code keep copies them)", file=sys.stderr)
    with contextlib.ExitStack() as stack:
        client = None
        if already < len(specs):
            if not args.quiet:
                where = args.scheduler or f"a local cluster of {args.workers or os.cpu_count()} workers"
                part = f" selected of the sweep's {len(every)}" if len(specs) < len(every) else ""
                print(f"{sweep.name}: {len(specs) - already} of {len(specs)} runs{part} to do, on {where}",
                      file=sys.stderr)
            # Connect (or start the local cluster) before creating the store: a bad --scheduler
            # writes nothing.
            client = stack.enter_context(connect(args.scheduler, args.workers))
        store = stack.enter_context(Store(store_path))
        store.put_sweep(sweep.name, {"file": str(args.sweep), "base": sweep.base.model_dump(mode="json"),
                                     "grid": sweep.grid, "points": list(sweep.points),
                                     "seeds": list(sweep.seeds)}, len(every), str(args.sweep))
        progress = _Progress(sweep.name, len(specs), already, not args.quiet and sys.stderr.isatty())
        try:
            with progress:
                report = execute(specs, store, client=client, on_result=progress.advance, rerun=rerun)
        except KeyboardInterrupt:
            print(f"netswarm: interrupted after {progress.done_now} runs; every finished run is kept in "
                  f"{store_path} (run the sweep again to continue)", file=sys.stderr)
            return EXIT_INTERRUPTED
        if not args.quiet:
            _summary(report, specs, store, store_path, time.perf_counter() - t0, sweep_runs=len(every))
    return 0


def _selected(args: argparse.Namespace, sweep: Sweep, specs: list[RunSpec]) -> list[RunSpec]:
    if not args.only and args.seeds is None:
        return specs
    seeds = parse_seeds(args.seeds) if args.seeds is not None else None
    return select(specs, sweep, only=parse_only(args.only), seeds=seeds)


def _code_label(code: str | None) -> str:
    return code if code is not None else "code from before fingerprints"


def other_code_keys(codes: dict[str, str | None], keys: set[str], args: argparse.Namespace, store_path: Path,
                    name: str) -> set[str]:
    """The keys of this sweep's finished rows made by other code that are to be run again: refuses the
    store unless ``--other-code`` says what to do with them (``args.other_code``, ``args.quiet``; the
    obstacle campaign shares the rule); empty unless ``rerun``."""
    mine = code_fingerprint()
    other = {k for k in keys if k in codes and codes[k] != mine}
    if not other:
        return other
    by_code: dict[str | None, int] = defaultdict(int)
    for k in other:
        by_code[codes[k]] += 1
    top, count = max(by_code.items(), key=lambda kv: (kv[1], str(kv[0])))
    more = f" and {len(other) - count} by {len(by_code) - 1} other versions" if len(by_code) > 1 else ""
    if args.other_code == "refuse":
        raise StoreError(
            f"--store: {len(other)} finished runs of this sweep in {store_path} were made by other code "
            f"({count} by {_code_label(top)}{more}; this is {mine}); --other-code keep counts them as done "
            "(mixing results of two simulators), --other-code rerun runs them again")
    if not args.quiet:
        what = "kept as done" if args.other_code == "keep" else "to be run again, their rows replaced"
        print(f"{name}: {len(other)} finished runs made by other code, {what} (--other-code "
              f"{args.other_code})", file=sys.stderr)
    return other if args.other_code == "rerun" else set()


def _reuse(specs: list[RunSpec], store: Store, others: list[Path], *,
           keep_other_code: bool = False) -> tuple[int, int]:
    """Copy into ``store`` every run of ``specs`` it lacks that another store holds as finished under the
    same fingerprint (scenario and seed) and made by this code (any code with ``keep_other_code``); the
    copy's ``extra`` names the row it came from. Returns (copied, skipped as other code)."""
    done = store.finished_keys()
    wanted = {run_fingerprint(s.scenario): s for s in specs if s.key not in done}
    mine = code_fingerprint()
    copied = skipped = 0
    for path in others:
        with Store(path) as other:
            for row in other.rows(status="finished"):
                fp = run_fingerprint(row["scenario"])
                if fp not in wanted:
                    continue
                if row.get("code") != mine and not keep_other_code:
                    skipped += 1
                    continue
                spec = wanted.pop(fp)
                record = {m: row[m] for m in other.metrics}
                record.update(wall_time_s=row["wall_time_s"], events=row["events"], version=row["version"],
                              code=row.get("code"), **row["extra"], reused_from=f"{path}#{row['run_key']}")
                store.put_result(spec, record)
                copied += 1
    return copied, skipped


class _Progress:
    """A rich progress bar on stderr (when it is a terminal) fed by :func:`execute`'s result hook."""

    def __init__(self, name: str, total: int, already: int, show: bool) -> None:
        self.done_now = 0
        self.failures = 0
        self._bar: Any = None
        if show:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("runs  [red]{task.fields[failures]} failed"),
                                 TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                                 transient=False)
            self._task = self._bar.add_task(name, total=total, completed=already, failures=0)

    def advance(self, spec: RunSpec, status: str, result: dict[str, Any] | None) -> None:
        self.done_now += 1
        if status != "finished":
            self.failures += 1
        if self._bar is not None:
            self._bar.update(self._task, advance=1, failures=self.failures)

    def __enter__(self) -> _Progress:
        if self._bar is not None:
            self._bar.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()


def _fmt(value: float, fmt: str) -> str:
    return "n/a" if math.isnan(value) else fmt.format(value)


def _summary(report: SweepReport, specs: list[RunSpec], store: Store, path: Path,
             wall_s: float, *, sweep_runs: int) -> None:
    """The summary table of the runs ``specs`` (the sweep's, or the part ``--only``/``--seeds`` took:
    every count below is of those; ``sweep_runs`` is the whole sweep's size)."""
    from rich.markup import escape
    from rich.table import Table

    console = report_console()
    keys = {s.key for s in specs}
    statuses = {k: v for k, v in store.statuses(specs[0].sweep if specs else None).items() if k in keys}
    counts = {st: sum(1 for v in statuses.values() if v == st) for st in ("finished", "failed", "died")}
    ran = report.finished + report.failed + report.died
    t = Table(title=f"sweep {specs[0].sweep if specs else ''}", title_justify="left")
    t.add_column("runs")
    t.add_column("count", justify="right")
    if len(specs) < sweep_runs:
        t.add_row("selected (--only, --seeds)", f"{len(specs)} of the sweep's {sweep_runs}")
    else:
        t.add_row("in the sweep", str(len(specs)))
    t.add_row("finished before (skipped)", str(report.skipped))
    t.add_row("ran now", str(ran))
    t.add_row("finished (in the store)", str(counts["finished"]))
    t.add_row("failed (raised)", str(counts["failed"]))
    t.add_row("died (worker lost)", str(counts["died"]))
    t.add_row("missing", str(len(specs) - sum(counts.values())))
    if ran:
        workers = f" on {report.workers} workers" if report.workers else ""
        t.add_row(f"throughput{workers}", f"{runs_per_minute(ran, wall_s):.1f}/min")
    console.print(t)

    rows = store.rows(sweep=specs[0].sweep if specs else None, status="finished", keys=keys)
    by_point: dict[int, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        by_point[r["point_index"]].append(r)
    points = sorted({(s.point_index, s.point_id): s for s in specs}.items())
    pt = Table(title="per point (means over finished seeds)", title_justify="left")
    pt.add_column("#", justify="right")
    # One column per overridden key, headed by its last part (``radio.loss`` -> ``loss``).
    params = list(dict.fromkeys(k for s in specs for k in s.overrides))
    for k in params:
        pt.add_column(k.rsplit(".", 1)[-1], overflow="fold")
    pt.add_column("runs", justify="right")
    for _, head, _ in _SUMMARY_METRICS:
        pt.add_column(head, justify="right")
    per_point = len(specs) // max(1, len(points))
    for (index, _), spec in points[:_MAX_POINT_ROWS]:
        got = by_point.get(index, [])
        means = []
        for name, _, fmt in _SUMMARY_METRICS:
            vals = [float(r[name]) for r in got if r[name] is not None and not math.isnan(float(r[name]))]
            means.append(_fmt(sum(vals) / len(vals) if vals else math.nan, fmt))
        cells = [escape(short_value(spec.overrides[k])) if k in spec.overrides else "" for k in params]
        pt.add_row(str(index), *cells, f"{len(got)}/{per_point}", *means)
    console.print(pt)
    if len(points) > _MAX_POINT_ROWS:
        console.print(f"... and {len(points) - _MAX_POINT_ROWS} more points")
    failed = [(k, v) for k, v in statuses.items() if v != "finished"]
    if failed:
        errs = {r["run_key"]: r for r in store.rows(sweep=specs[0].sweep, status=None, keys=dict(failed))}
        for key, _ in failed[:5]:
            r = errs[key]
            console.print(f"[red]{r['status']}[/red] point {r['point_index']} seed {r['seed']}: "
                          f"{escape(r['error'])}")
    console.print(f"results in {escape(str(path))}")
