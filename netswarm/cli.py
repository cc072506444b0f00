"""Command line: ``netswarm run SCENARIO [--seed N] [--out DIR]`` and ``netswarm check SCENARIO``.

Exit status: 0 success, 2 bad input (one line on stderr naming the field and the rule), 130 interrupted.
Results are written atomically (temporary file, then rename), so a failed or interrupted run never leaves
a partial ``metrics.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from netswarm import __version__
from netswarm.config import Scenario, ScenarioError, load_scenario

__all__ = ["main"]

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    return value


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same directory and an atomic rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(_json_safe(data), fh, indent=2, sort_keys=True)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


_TABLE_ROWS: list[tuple[str, str, str]] = [
    ("travel_time_s", "Travel time (mean arrival)", "{:.1f} s"),
    ("completion_time_s", "Completion time (last arrival)", "{:.1f} s"),
    ("travel_distance_m", "Travel distance (mean)", "{:.0f} m"),
    ("travel_efficiency", "Travel efficiency E_ff", "{:.3f}"),
    ("travel_variance_index", "Travel variance index L_var", "{:.4f}"),
    ("topology_stability", "Topology stability S_ta", "{:.4f}"),
    ("connected_fraction", "Steps with connected Rc-graph", "{:.3f}"),
    ("member_loss", "Member loss at end", "{}"),
    ("arrived_fraction", "Robots arrived", "{:.2f}"),
    ("neighbour_deviation_mean_m", "|D - Rd| over true links (mean)", "{:.1f} m"),
    ("neighbour_deviation_max_m", "|D - Rd| over true links (worst)", "{:.1f} m"),
    ("closest_approach_m", "Closest approach", "{:.1f} m"),
    ("packet_delivery_ratio", "Packet delivery ratio", "{:.4f}"),
    ("latency_mean_s", "Latency (mean)", "{:.3f} s"),
    ("table_age_mean_s", "Neighbour entry age (mean)", "{:.2f} s"),
    ("table_missing_fraction", "In-range neighbours missing", "{:.4f}"),
    ("table_out_of_range_fraction", "Table entries out of range", "{:.4f}"),
    ("init_time_s", "Initialisation (travel clock start)", "{:.1f} s"),
    ("packets_sent", "HELLOs sent", "{}"),
]


def _print_metrics(metrics: dict[str, Any], title: str, wall_s: float) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title, title_justify="left")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, label, fmt in _TABLE_ROWS:
        v = metrics[key]
        table.add_row(label, "n/a" if isinstance(v, float) and math.isnan(v) else fmt.format(v))
    console = Console()
    console.print(table)
    sim = metrics["sim_time_s"]
    note = " (timed out before every robot arrived)" if metrics["timed_out"] else ""
    rtf = sim / max(wall_s, 1e-9)
    console.print(f"simulated {sim:.0f} s in {wall_s:.2f} s wall ({rtf:.0f}x real time){note}")


def _cmd_run(args: argparse.Namespace) -> int:
    from netswarm.sim import describe, run

    scenario = load_scenario(args.scenario)
    seed = scenario.seed if args.seed is None else args.seed
    out_dir = Path(args.out)
    if out_dir.exists() and not out_dir.is_dir():
        raise ScenarioError(f"--out: {out_dir} exists and is not a directory")
    progress_cb = None
    progress_ctx = None
    if not args.quiet and sys.stderr.isatty():
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        progress_ctx = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                                TextColumn("{task.completed:.0f}/{task.total:.0f} sim s"),
                                TimeElapsedColumn(), transient=True)
        task = progress_ctx.add_task(scenario.name, total=scenario.run.max_time_s)

        def progress_cb(now: float, total: float) -> None:
            progress_ctx.update(task, completed=now)

    if progress_ctx is not None:
        with progress_ctx:
            result = run(scenario, seed, progress=progress_cb)
    else:
        result = run(scenario, seed)
    record = describe(result)
    record["scenario_file"] = str(args.scenario)
    record["command"] = sys.argv
    target = out_dir / f"{scenario.name}-seed{seed}.json"
    write_json_atomic(target, record)
    if not args.quiet:
        _print_metrics(record["metrics"], f"{scenario.name}  (N={scenario.swarm.n_robots}, seed {seed})",
                       result.wall_time_s)
        print(f"metrics written to {target}")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    scenario: Scenario = load_scenario(args.scenario)
    print(f"{args.scenario}: ok ({scenario.name}, N={scenario.swarm.n_robots}, path={scenario.path.kind})")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="netswarm", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"netswarm {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="simulate one scenario and print its metrics")
    r.add_argument("scenario", type=Path)
    r.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    r.add_argument("--out", default="out", help="directory for the metrics JSON (default: out)")
    r.add_argument("--quiet", action="store_true", help="print nothing; just write the JSON")
    r.set_defaults(func=_cmd_run)
    c = sub.add_parser("check", help="validate a scenario file")
    c.add_argument("scenario", type=Path)
    c.set_defaults(func=_cmd_check)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "seed", None) is not None and args.seed < 0:
        print("netswarm: error: --seed: must be >= 0", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return int(args.func(args))
    except ScenarioError as err:
        print(f"netswarm: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("netswarm: interrupted; no results written", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
