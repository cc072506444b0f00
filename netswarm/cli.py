"""Command line: ``netswarm run SCENARIO [--seed N] [--out DIR] [--mcap FILE] [--live]``, ``netswarm check
SCENARIO``, and ``netswarm metrics FILE.mcap`` / ``netswarm info FILE.mcap`` for recorded runs,
``netswarm recover FILE [-o OUT]`` for a recording cut short, ``netswarm sweep FILE`` and
``netswarm figures STORE_DIR``.

Exit status: 0 success, 1 the log could not be written (e.g. full disk), 2 bad input (one line on stderr
naming the field and the rule), 130 interrupted (Ctrl-C or SIGTERM). Results are written atomically
(temporary file, then rename), so a failed or interrupted run never leaves a partial ``metrics.json``;
an interrupted ``--mcap`` recording is finished and kept as ``<stem>.incomplete.mcap``; a killed one
leaves its hidden temporary file, which ``netswarm recover`` turns into a readable, incomplete log.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import sys
import threading
from pathlib import Path
from typing import IO, Any

from netswarm.config import ProtocolPhy, Scenario, ScenarioError, SinrPhy, load_scenario
from netswarm.version import __version__

__all__ = ["main"]

EXIT_WRITE_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    return value


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same directory and an atomic rename.

    The directory is created if it is missing, but not its parent (the output rule of
    :mod:`netswarm.outputs`, checked before the run)."""
    from netswarm.outputs import write_atomic

    with contextlib.suppress(FileExistsError):
        path.parent.mkdir()

    def write(fh: IO[str]) -> None:
        json.dump(_json_safe(data), fh, indent=2, sort_keys=True)
        fh.write("\n")

    write_atomic(path, write)


_TABLE_ROWS: list[tuple[str, str, str]] = [
    ("travel_time_s", "Travel time (mean arrival)", "{:.1f} s"),
    ("completion_time_s", "Completion time (last arrival)", "{:.1f} s"),
    ("travel_distance_m", "Travel distance (mean)", "{:.0f} m"),
    ("travel_efficiency", "Travel efficiency E_ff", "{:.3f}"),
    ("travel_variance_index", "Travel variance index L_var", "{:.4f}"),
    ("travel_efficiency_progress", "E_ff on progress along P", "{:.4f}"),
    ("travel_distance_to_t_m", "Distance travelled + left to T", "{:.0f} m"),
    ("topology_stability", "Topology stability S_ta", "{:.4f}"),
    ("connected_fraction", "Steps with connected Rc-graph", "{:.3f}"),
    ("ever_split", "Rc-graph ever split", "{}"),
    ("longest_split_s", "Longest split (consecutive steps)", "{:.1f} s"),
    ("member_loss", "Member loss at end", "{}"),
    ("arrived_fraction", "Robots arrived (true)", "{:.2f}"),
    ("false_arrivals", "Stopped short (arrival only believed)", "{}"),
    ("velocity_change_mean_mps", "Chatter: mean |dv| per control round", "{:.3f} m/s"),
    ("neighbour_deviation_mean_m", "|D - Rd| over true links (mean)", "{:.1f} m"),
    ("neighbour_deviation_max_m", "|D - Rd| over true links (worst)", "{:.1f} m"),
    ("closest_approach_m", "Closest approach", "{:.1f} m"),
    ("packet_delivery_ratio", "Packet delivery ratio", "{:.4f}"),
    ("lost_channel_fraction", "Lost to the loss model (of in range)", "{:.4f}"),
    ("lost_collision_fraction", "Lost to collisions (of in range)", "{:.4f}"),
    ("lost_half_duplex_fraction", "Lost to half-duplex (of in range)", "{:.4f}"),
    ("lost_below_sinr_fraction", "Lost below SINR (of in range)", "{:.4f}"),
    ("latency_mean_s", "Latency (mean)", "{:.3f} s"),
    ("table_age_mean_s", "Neighbour entry age (mean)", "{:.2f} s"),
    ("table_missing_fraction", "In-range neighbours missing", "{:.4f}"),
    ("table_out_of_range_fraction", "Table entries out of range", "{:.4f}"),
    ("init_time_s", "Initialisation (travel clock start)", "{:.1f} s"),
    ("start_skew_s", "Start skew (first to last robot)", "{:.1f} s"),
    ("packets_sent", "HELLOs sent", "{}"),
]

# Shown for runs with a leader (paper §III-B); leaderless runs have no hop indices to report.
_HIERARCHY_ROWS: list[tuple[str, str, str]] = [
    ("strategy", "Strategy", "{}"),
    ("leader_id", "Leader (robot id)", "{}"),
    ("hop_correct_fraction", "Hop indices equal to true hops", "{:.4f}"),
    ("hop_settle_s", "Hop indices first all correct", "{:.1f} s"),
    ("lost_leader_max", "Followers without index (worst step)", "{}"),
    ("lost_leader_final", "Followers without index (end)", "{}"),
    ("hop_phantom_steps", "Steps with an index cut off from leader", "{}"),
    ("hop_index_max", "Largest hop index", "{}"),
    ("leader_front_s", "Leader frontmost along P after", "{:.1f} s"),
]


# Shown for runs with obstacles (paper §III-C); the clearance is NaN exactly when there were none.
_OBSTACLE_ROWS: list[tuple[str, str, str]] = [
    ("robots_inside_obstacle", "Robots ever inside an obstacle", "{}"),
    ("obstacle_clearance_min_m", "Closest approach to an obstacle", "{:.1f} m"),
    ("bypasses", "Bypasses completed", "{}"),
    # obstacle_efficiency is obstacle_efficiency_walker (netswarm.metrics.obstacles): shown once.
    ("obstacle_efficiency_walker", "Obstacle-avoidance efficiency E_oa (walker U->V)", "{:.3f}"),
    ("obstacle_efficiency_swarm", "E_oa over the whole-swarm window", "{:.3f}"),
    ("topology_stability_bypass", "Topology stability S_ta in bypasses", "{:.4f}"),
    ("election_claims", "Temporary-leader claims", "{}"),
    ("election_competing_max", "Competing leaders (most at once)", "{}"),
    ("election_converge_s", "Election converged after", "{:.1f} s"),
    ("election_return_s", "Back to leaderless after release", "{:.1f} s"),
]

_EVENTS_SHOWN = 25


def _print_events(events: list[dict[str, Any]]) -> None:
    """The run's protocol events (claims, walks, releases, failures), one line each, capped."""
    if not events:
        return
    print("events:")
    for ev in events[:_EVENTS_SHOWN]:
        detail = ", ".join(f"{k}={v}" for k, v in ev.items() if k not in ("t_s", "kind", "point", "along"))
        print(f"  {ev['t_s']:8.1f} s  {ev['kind']:<16s} {detail}")
    if len(events) > _EVENTS_SHOWN:
        print(f"  ... {len(events) - _EVENTS_SHOWN} more in the JSON record")


def _print_metrics(metrics: dict[str, Any], title: str, wall_s: float) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title, title_justify="left")
    table.add_column("metric")
    table.add_column("value", justify="right")
    rows = _TABLE_ROWS + (_HIERARCHY_ROWS if metrics.get("strategy", "leaderless") != "leaderless" else [])
    clearance = metrics.get("obstacle_clearance_min_m", math.nan)
    if isinstance(clearance, float) and not math.isnan(clearance):
        rows = rows + _OBSTACLE_ROWS
    for key, label, fmt in rows:
        v = metrics[key]
        undefined = v is None or (isinstance(v, float) and math.isnan(v))
        table.add_row(label, "n/a" if undefined else fmt.format(v))
    console = Console()
    console.print(table)
    sim = metrics["sim_time_s"]
    note = " (timed out before every robot arrived)" if metrics["timed_out"] else ""
    if wall_s <= 0.0:  # recomputed from a log: there is no wall time to report
        console.print(f"simulated {sim:.0f} s{note}")
        return
    rtf = sim / max(wall_s, 1e-9)
    console.print(f"simulated {sim:.0f} s in {wall_s:.2f} s wall ({rtf:.0f}x real time){note}")


def _check_run_options(args: argparse.Namespace) -> None:
    """The flags of ``run`` that are not paths: one-line errors before anything is read or written."""
    from netswarm.schema import SEED_MAX

    if args.seed is not None and not 0 <= args.seed <= SEED_MAX:
        raise ScenarioError("--seed: must be in 0..2**63-1 (a store's integer range)")
    if not (math.isfinite(args.scene_rate) and args.scene_rate >= 0.0):
        raise ScenarioError(f"--scene-rate: must be a finite number >= 0 (0: no scene), "
                            f"got {args.scene_rate}")
    if not (math.isfinite(args.speed) and args.speed >= 0.0):
        raise ScenarioError(f"--speed: must be a finite number >= 0 (0: unpaced), got {args.speed}")
    if not 0 <= args.port <= 65535:
        raise ScenarioError(f"--port: must be in 0..65535 (0: any free port), got {args.port}")


def _progress(scenario: Scenario) -> tuple[Any, Any]:
    """A transient rich bar with the time left (simulated seconds against ``run.max_time_s``, the most a
    run can take), and the ``sim.run`` progress hook that feeds it; (None, None) when stderr is not a
    terminal."""
    if not sys.stderr.isatty():
        return None, None
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    ctx = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                   TextColumn("{task.completed:.0f}/{task.total:.0f} sim s"), TimeElapsedColumn(),
                   TextColumn("at most"), TimeRemainingColumn(), transient=True,
                   console=Console(stderr=True))
    task = ctx.add_task(scenario.name, total=scenario.run.max_time_s)

    def progress_cb(now: float, total: float) -> None:
        ctx.update(task, completed=now)

    return ctx, progress_cb


def _cmd_run(args: argparse.Namespace) -> int:
    from netswarm.budget import check_runnable
    from netswarm.outputs import check_output_dir, check_output_file
    from netswarm.sim import describe, run

    _check_run_options(args)
    scenario = load_scenario(args.scenario)
    check_runnable(scenario)
    seed = scenario.seed if args.seed is None else args.seed
    out_dir = Path(args.out)
    # Every output place is checked before the run: a bad one costs nothing and writes nothing.
    check_output_dir(out_dir, "--out")
    if args.mcap is not None:
        check_output_file(args.mcap, "--mcap")
    progress_ctx, progress_cb = (None, None) if args.quiet else _progress(scenario)
    recorder = _build_recorder(args, scenario, seed)
    if recorder is not None:
        try:
            with recorder:
                result = _run_with_progress(run, scenario, seed, progress_ctx, progress_cb, recorder)
        except KeyboardInterrupt:
            if recorder.final_path is not None:
                print(f"netswarm: incomplete log kept as {recorder.final_path}", file=sys.stderr)
            raise
        if recorder.final_path is not None and not args.quiet:
            print(f"log written to {recorder.final_path}")
    else:
        result = _run_with_progress(run, scenario, seed, progress_ctx, progress_cb, None)
    record = describe(result)
    record["scenario_file"] = str(args.scenario)
    record["command"] = sys.argv
    target = out_dir / f"{scenario.name}-seed{seed}.json"
    write_json_atomic(target, record)
    if not args.quiet:
        _print_metrics(record["metrics"], f"{scenario.name}  (N={scenario.swarm.n_robots}, seed {seed})",
                       result.wall_time_s)
        _print_events(record["events"])
        print(f"metrics written to {target}")
    return 0


def _run_with_progress(run: Any, scenario: Scenario, seed: int, progress_ctx: Any, progress_cb: Any,
                       recorder: Any) -> Any:
    if progress_ctx is not None:
        with progress_ctx:
            return run(scenario, seed, progress=progress_cb, recorder=recorder)
    return run(scenario, seed, recorder=recorder)


def _build_recorder(args: argparse.Namespace, scenario: Scenario, seed: int) -> Any:
    """The MCAP recorder for ``--mcap`` / ``--live``, or None when neither is asked for."""
    if args.mcap is None and not args.live:
        return None
    from netswarm.record.mcap_sink import LiveOptions, McapRecorder

    live = None
    if args.live:
        live = LiveOptions(host=args.host, port=args.port, speed=args.speed)
    rec = McapRecorder(scenario, seed, path=args.mcap, scene_rate_hz=args.scene_rate,
                       command=sys.argv, live=live)
    if live is not None and not args.quiet:
        print(f"live view: ws://{args.host}:{rec.live_port} (Foxglove or Lichtblick: open connection, "
              f"Foxglove WebSocket), paced at {args.speed:g}x", file=sys.stderr)
    return rec


def _cmd_metrics(args: argparse.Namespace) -> int:
    from netswarm.record.replay import metrics_from_log

    lm = metrics_from_log(args.log)
    metrics = lm.as_dict()
    record = {"scenario": lm.metadata.get("scenario_name"), "seed": int(lm.metadata.get("seed", "0")),
              "complete": lm.complete, "metrics": metrics}
    if not lm.complete:
        record["end_reason"] = lm.metadata.get("end_reason")
        print(f"netswarm: warning: {args.log} is marked incomplete "
              f"({lm.metadata.get('end_reason')}); metrics cover the recorded part only", file=sys.stderr)
    if lm.unknown:
        print(f"netswarm: warning: the log ends at {lm.recorded_until_s:.1f} s, before the run did: "
              "arrivals, travel time and the run's end state are unknown (null)", file=sys.stderr)
    if args.json:
        print(json.dumps(_json_safe(record), indent=2, sort_keys=True))
    else:
        _print_metrics(metrics, f"{args.log}  (recomputed from the log, {lm.steps} steps)", 0.0)
        if lm.unknown:
            print(f"the log ends at {lm.recorded_until_s:.1f} s of simulated time, before the run's end: "
                  "n/a marks what it cannot know")
    return 0


def _cmd_recover(args: argparse.Namespace) -> int:
    from netswarm.outputs import check_output_file
    from netswarm.record.errors import LogError
    from netswarm.record.recover import default_output, recover

    out = args.output if args.output is not None else default_output(args.file)
    if not args.file.is_file():
        raise LogError(f"{args.file}: no such file")
    if out.exists():
        raise LogError(f"-o: {out} exists; remove it or name another output")
    check_output_file(out, "-o")  # the output rule every command shares
    rep = recover(args.file, out)
    lost = f"; stopped at {rep.stopped}, {rep.lost_bytes:,} bytes unread" if rep.stopped else ""
    salvaged = f" ({rep.salvaged:,} from an unfinished chunk)" if rep.salvaged else ""
    dropped = f"; {rep.dropped:,} dropped (their channel was never recorded)" if rep.dropped else ""
    print(f"recovered {rep.messages:,} messages{salvaged} on {rep.channels} channels into {out}"
          f"{lost}{dropped}")
    if not rep.identified:
        print("netswarm: warning: no netswarm.start record (not a netswarm run, or written by an older "
              "netswarm): netswarm info/metrics will not read it", file=sys.stderr)
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    from netswarm.record.replay import format_info, info

    print(format_info(info(args.log)))
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from netswarm.budget import check_runnable

    scenario: Scenario = load_scenario(args.scenario)
    est = check_runnable(scenario)
    print(f"{args.scenario}: ok ({scenario.name}, N={scenario.swarm.n_robots}, path={scenario.path.kind}; "
          f"at most ~{est.memory_bytes / 2**20:,.0f} MiB and ~{est.events:.2g} events)")
    phy = scenario.radio.phy
    if isinstance(phy, ProtocolPhy | SinrPhy):
        # What the physical layer comes to, so that a link budget's range is seen before a run.
        reach = (f"; the link budget reaches {phy.reach_m:.1f} m against radio.range_m = "
                 f"{scenario.radio.range_m:g} m" if isinstance(phy, SinrPhy) else "")
        print(f"  radio.phy = {phy.kind}: {phy.airtime_s * 1e3:.3g} ms of airtime per HELLO{reach}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from netswarm.experiments.command import sweep_command

    return sweep_command(args)


def _cmd_figures(args: argparse.Namespace) -> int:
    from netswarm.analysis.figures import run_command

    return run_command(args)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="netswarm", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"netswarm {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="simulate one scenario and print its metrics")
    r.add_argument("scenario", type=Path)
    r.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    r.add_argument("--out", default="out", help="directory for the metrics JSON (default: out)")
    r.add_argument("--quiet", action="store_true", help="print nothing; just write the JSON")
    r.add_argument("--mcap", type=Path, default=None, metavar="FILE",
                   help="record every event to FILE (MCAP, opens in Foxglove)")
    r.add_argument("--scene-rate", type=float, default=2.0, metavar="HZ",
                   help="3-D scene updates per simulated second (default 2; 0: none)")
    r.add_argument("--live", action="store_true", help="serve a live Foxglove WebSocket view")
    r.add_argument("--host", default="127.0.0.1", help="live view address (default 127.0.0.1)")
    r.add_argument("--port", type=int, default=8765, help="live view port (default 8765; 0: any free)")
    r.add_argument("--speed", type=float, default=1.0,
                   help="live view pace in simulated seconds per second (default 1; 0: unpaced)")
    r.set_defaults(func=_cmd_run)
    m = sub.add_parser("metrics", help="recompute a recorded run's metrics from its MCAP log")
    m.add_argument("log", type=Path)
    m.add_argument("--json", action="store_true", help="print the metrics as JSON")
    m.set_defaults(func=_cmd_metrics)
    i = sub.add_parser("info", help="summarise an MCAP log: topics, counts, duration, scenario")
    i.add_argument("log", type=Path)
    i.set_defaults(func=_cmd_info)
    rc = sub.add_parser("recover", help="make a recording cut short (killed run's .tmp file) readable")
    rc.add_argument("file", type=Path, help="the interrupted temporary file or a truncated MCAP")
    rc.add_argument("-o", "--output", type=Path, default=None, metavar="OUT",
                    help="where to write (default: <name>.recovered.mcap beside FILE)")
    rc.set_defaults(func=_cmd_recover)
    c = sub.add_parser("check", help="validate a scenario file")
    c.add_argument("scenario", type=Path)
    c.set_defaults(func=_cmd_check)
    from netswarm.experiments.command import add_arguments as add_sweep_arguments

    w = sub.add_parser("sweep", help="run a sweep file on Dask into an SQLite store, or export it as CSV")
    add_sweep_arguments(w)
    w.set_defaults(func=_cmd_sweep)
    f = sub.add_parser("figures", help="draw the paper's and the message-loss figures from sweep stores")
    f.add_argument("stores", type=Path, metavar="STORE_DIR", help="directory of <sweep name>.sqlite stores")
    f.add_argument("--out", type=Path, default=Path("docs/figures"), help="output directory (docs/figures)")
    f.add_argument("--no-fig12-rerun", action="store_true", help="skip the recorded re-run behind fig12.png")
    f.set_defaults(func=_cmd_figures)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from netswarm.record.errors import LogError, RecordingError

    # SIGTERM ends a run the way Ctrl-C does, so an MCAP recording is finished and kept.
    on_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_interrupt) if on_main_thread else None
    try:
        return int(args.func(args))
    except (ScenarioError, LogError) as err:
        print(f"netswarm: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RecordingError as err:
        print(f"netswarm: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT if err.bad_input else EXIT_WRITE_FAILED
    except KeyboardInterrupt:
        print("netswarm: interrupted; no results written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader went away (``netswarm info run.mcap | head``): not an error of ours. Point stdout
        # at /dev/null so the interpreter's final flush does not raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        if on_main_thread:
            signal.signal(signal.SIGTERM, previous)


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


if __name__ == "__main__":
    sys.exit(main())
