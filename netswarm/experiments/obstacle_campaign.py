"""Randomised obstacle campaign (issue #13): Table IV's walks on layouts no test was written for.

Paper §III-C promises that a swarm "bypass[es] obstacles without partitioning the robot swarm": the
(temporary) leader walks the obstacle's boundary from U to V (Algorithm 4.1), followers are held off it
by the virtual support force (Algorithm 4.2), a leaderless swarm elects the walker (Algorithm 4.3). The
paper shows it for one layout, a 600 m circle on a straight line. This campaign draws layouts at random
and checks the promise on each, for three organisations of the swarm:

* ``leaderless`` — the election of Algorithm 4.3 (Table II for everyone);
* ``hierarchical`` — the paper's leader case as §III-B places it: the leader nearest the deployment's
  centroid (Fig. 5(a)), Table II for the leader (tethered: attracted by all its neighbours), eq. (7)
  for the followers, the robust hop rule;
* ``hierarchical_robust`` — the same leader case after its warm-up, beyond the paper: the leader at the
  front (``leader.choice = "front"``), paced by the longest link in the hierarchy behind it
  (``leader.leader_wait = "stretch"``). ``docs/obstacle-results.md`` says why both changes were needed.


* a **layout** (:func:`layout`) is a pure function of ``(campaign seed, index)``: its numbers come from
  the named stream ``"campaign.layout"`` of :class:`netswarm.rng.Streams`, index by index, so layout 17
  is the same whatever else was drawn. It is a random 2-D or 3-D polyline (2-4 legs of 1.2-2.5 km,
  turning up to 75 degrees per vertex, climbing up to 12 degrees in 3-D), one obstacle — sphere,
  cylinder (infinite, or capped in 3-D) or box (any yaw) of random size — centred near the path at
  30-70 % of its length, off it by at most 0.8 of its half width (so that it blocks the way), and a
  swarm size; the layout is redrawn until the scenario validates and the obstacle keeps D clear of the
  deployment disc and of the destination (:data:`SPACE` holds the ranges);
* a **run** (:func:`run_one`) is one layout with one strategy; it **succeeds** when every robot arrives,
  none is ever inside the obstacle (true positions) and no member is lost (:func:`succeeded`);
* :func:`main` runs ``--layouts`` layouts x the strategies on the sweep engine
  (:func:`netswarm.experiments.runner.execute`) into the store of :mod:`netswarm.experiments.store` (a
  killed campaign resumes where it stopped; rows of other code are refused, ``--other-code``) and
  ``report`` writes the results block of ``docs/obstacle-results.md``: success rate, travel time and
  E_oa distributions and every failure with its layout.

Usage::

    python -m netswarm.experiments.obstacle_campaign run --layouts 500 --n-robots 10 20 \\
        --store out/obstacle_campaign.sqlite
    python -m netswarm.experiments.obstacle_campaign report --store out/obstacle_campaign.sqlite \\
        --doc docs/obstacle-results.md
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import TypeAdapter

from netswarm.config import ScenarioError, parse_scenario
from netswarm.config.obstacles import ObstacleConfig, Sensing
from netswarm.experiments.command import OTHER_CODE, other_code_keys
from netswarm.experiments.runner import execute, result_record
from netswarm.experiments.store import Store, StoreError, results
from netswarm.experiments.sweep import RunSpec, run_fingerprint
from netswarm.rng import Streams

__all__ = [
    "CAMPAIGN",
    "SPACE",
    "STRATEGIES",
    "LayoutSpace",
    "layout",
    "main",
    "report_markdown",
    "run_one",
    "scenario_for",
    "succeeded",
]

CAMPAIGN = "obstacle_campaign"
STRATEGIES = ("leaderless", "hierarchical", "hierarchical_robust")
_BEGIN, _END = "<!-- obstacle-campaign:begin -->", "<!-- obstacle-campaign:end -->"


@dataclass(frozen=True)
class LayoutSpace:
    """The ranges a layout is drawn from (uniformly, unless said otherwise)."""

    legs: tuple[int, int] = (2, 4)  # inclusive
    leg_m: tuple[float, float] = (1_200.0, 2_500.0)
    turn_deg: float = 75.0  # heading change per vertex, either way
    climb_deg: float = 12.0  # 3-D: climb angle of each leg, either way
    radius_m: tuple[float, float] = (100.0, 400.0)  # sphere, cylinder
    box_edge_m: tuple[float, float] = (150.0, 900.0)  # box, horizontal edges
    box_height_m: tuple[float, float] = (100.0, 600.0)
    along: tuple[float, float] = (0.3, 0.7)  # obstacle centre's foot, as a fraction of the path length
    offset: float = 0.8  # lateral offset of the centre, as a fraction of the obstacle's half width
    n_robots: tuple[int, int] = (10, 20)  # inclusive
    seconds_per_metre: float = 1.0  # run.max_time_s = max(3600, this x path length): a 1 m/s crawl
    detection_range_m: float = 260.0


SPACE = LayoutSpace()


def _polyline(rng: np.random.Generator, space: LayoutSpace, dims: int) -> np.ndarray:
    legs = int(rng.integers(space.legs[0], space.legs[1] + 1))
    heading = float(rng.uniform(-math.pi, math.pi))
    points = [np.zeros(3)]
    for k in range(legs):
        if k:
            heading += math.radians(float(rng.uniform(-space.turn_deg, space.turn_deg)))
        climb = math.radians(float(rng.uniform(-space.climb_deg, space.climb_deg))) if dims == 3 else 0.0
        length = float(rng.uniform(*space.leg_m))
        step = length * np.array([math.cos(climb) * math.cos(heading), math.cos(climb) * math.sin(heading),
                                  math.sin(climb)])
        points.append(points[-1] + step)
    return np.round(np.array(points), 1)


def _point_at(points: np.ndarray, fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """The point at ``fraction`` of the polyline's length and the unit direction of its leg there."""
    legs = np.diff(points, axis=0)
    lengths = np.linalg.norm(legs, axis=1)
    target = fraction * float(lengths.sum())
    k = int(np.searchsorted(np.cumsum(lengths), target))
    k = min(k, len(lengths) - 1)
    before = float(lengths[:k].sum())
    d = legs[k] / lengths[k]
    return points[k] + (target - before) * d, d


def _obstacle(rng: np.random.Generator, space: LayoutSpace, dims: int, foot: np.ndarray,
              direction: np.ndarray) -> dict[str, Any]:
    kind = str(rng.choice(["sphere", "cylinder", "box"]))
    side = np.cross([0.0, 0.0, 1.0], direction)
    side = side / max(float(np.linalg.norm(side)), 1e-12)
    u = float(rng.uniform(-space.offset, space.offset))
    w = float(rng.uniform(-space.offset, space.offset))  # 3-D: vertical offset, same fraction
    if kind == "box":
        size = [float(rng.uniform(*space.box_edge_m)), float(rng.uniform(*space.box_edge_m)),
                float(rng.uniform(*space.box_height_m))]
        yaw = float(rng.uniform(0.0, 180.0))
        half_width = 0.5 * min(size[0], size[1])
        centre = foot + u * half_width * side
        if dims == 3:
            centre = centre + np.array([0.0, 0.0, w * 0.5 * size[2]])
        else:
            centre[2] = 0.0
        return {"kind": "box", "centre": [round(float(c), 1) for c in centre],
                "size_m": [round(s, 1) for s in size], "yaw_deg": round(yaw, 1)}
    radius = float(rng.uniform(*space.radius_m))
    centre = foot + u * radius * side
    shape: dict[str, Any] = {"kind": kind, "radius_m": round(radius, 1)}
    if kind == "sphere":
        if dims == 3:
            centre = centre + np.array([0.0, 0.0, w * radius])
        else:
            centre[2] = 0.0
    elif dims == 3 and rng.uniform() < 0.5:
        # A capped cylinder in 3-D (flat ends): a tower the walk may go over, or a slab it may go under.
        low = float(foot[2] - rng.uniform(0.2, 1.0) * 2.0 * radius)
        high = float(foot[2] + rng.uniform(0.2, 1.0) * 2.0 * radius)
        shape.update(z_min_m=round(low, 1), z_max_m=round(high, 1))
    if kind == "cylinder":
        centre[2] = 0.0 if dims == 2 else foot[2]
    shape["centre"] = [round(float(c), 1) for c in centre]
    return shape


def _clear(shape: Mapping[str, Any], points: np.ndarray, margin_m: float) -> bool:
    """The obstacle keeps ``margin_m`` from the source and the destination."""
    geo = _obstacle_config(shape).shape()
    dist = geo.query(points[[0, -1]])[0]
    return bool((dist >= margin_m).all())


_OBSTACLE: TypeAdapter[ObstacleConfig] = TypeAdapter(ObstacleConfig)


def _obstacle_config(shape: Mapping[str, Any]) -> ObstacleConfig:
    return _OBSTACLE.validate_python(dict(shape))


def layout(campaign_seed: int, index: int, space: LayoutSpace = SPACE) -> dict[str, Any]:
    """Layout ``index`` of the campaign: ``{"dimensions", "waypoints", "shape", "n_robots", "seed",
    "max_time_s", "draws"}`` (``draws``: how many draws the validity rules took). Pure: the same
    arguments give the same layout."""
    rng = Streams(campaign_seed).generator("campaign.layout", index)
    for draws in range(1, 1001):
        dims = int(rng.choice([2, 3]))
        points = _polyline(rng, space, dims)
        foot, direction = _point_at(points, float(rng.uniform(*space.along)))
        shape = _obstacle(rng, space, dims, foot, direction)
        n = int(rng.integers(space.n_robots[0], space.n_robots[1] + 1))
        seed = int(rng.integers(0, 2**31))
        length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
        out = {"dimensions": dims, "waypoints": points.tolist(), "shape": shape, "n_robots": n,
               "seed": seed, "max_time_s": max(3600.0, round(space.seconds_per_metre * length)),
               "draws": draws}
        try:
            sc = parse_scenario(scenario_for(out, "leaderless", space))
        except ScenarioError:
            continue
        # Beyond the scenario's own rule (no obstacle over the deployment disc or the destination):
        # D clear of both, so that the swarm starts and stops outside the detection range.
        if _clear(shape, points, sc.deployment_radius_m() + space.detection_range_m):
            return out
    raise RuntimeError(f"layout {index}: no valid draw in 1000 tries")  # the ranges are wrong


def scenario_for(lay: Mapping[str, Any], strategy: str, space: LayoutSpace = SPACE,
                 sensing: str = "shape") -> dict[str, Any]:
    """The scenario (a plain dict for :func:`netswarm.config.parse_scenario`) of a layout and strategy;
    ``sensing`` is ``obstacles.sensing``."""
    leader: dict[str, Any] = {"strategy": "leaderless" if strategy == "leaderless" else "hierarchical"}
    if strategy != "leaderless":
        leader["hop_rule"] = "robust"
    if strategy == "hierarchical_robust":
        leader.update(choice="front", leader_wait="stretch")
    return {
        "name": f"{CAMPAIGN}_{strategy}",
        "seed": int(lay["seed"]),
        "swarm": {"n_robots": int(lay["n_robots"]), "dimensions": int(lay["dimensions"])},
        "path": {"kind": "polyline", "waypoints": lay["waypoints"]},
        "leader": leader,
        "run": {"max_time_s": float(lay["max_time_s"])},
        "obstacles": {"detection_range_m": space.detection_range_m, "shapes": [dict(lay["shape"])],
                      **({"sensing": sensing} if sensing != "shape" else {})},
    }


def succeeded(record: Mapping[str, Any]) -> bool:
    """Every robot arrived, none was ever inside the obstacle, no member was lost."""
    return (record.get("arrived_fraction") == 1.0 and record.get("robots_inside_obstacle") == 0
            and record.get("member_loss") == 0)


def run_one(scenario: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """One campaign run: every metric, plus the walk events counted by kind (``walk_hit`` ...)."""
    from netswarm.sim import run

    result = run(parse_scenario(dict(scenario)), seed)
    counts: dict[str, int] = {}
    for _, kind, _ in result.events:
        if kind.startswith("walk_") or kind in ("claim", "election_timeout"):
            counts[kind] = counts.get(kind, 0) + 1
    return {**result_record(result), "walk_events": counts}


def _spec(campaign_seed: int, index: int, strategy: str, lay: Mapping[str, Any],
          space: LayoutSpace, sensing: str = "shape") -> RunSpec:
    scenario = scenario_for(lay, strategy, space, sensing)
    overrides = {"layout": index, "campaign_seed": campaign_seed, "strategy": strategy,
                 "dimensions": lay["dimensions"], "shape": lay["shape"], "n_robots": lay["n_robots"]}
    return RunSpec(sweep=CAMPAIGN, point_index=index, point_id=f"{strategy}/{index}", overrides=overrides,
                   seed=int(lay["seed"]), key=run_fingerprint(scenario), scenario=scenario)


# --------------------------------------------------------------------------------------------- report
def _pct(values: Sequence[float], qs: Sequence[float] = (0, 5, 50, 95, 100)) -> str:
    v = [x for x in values if isinstance(x, (int, float)) and math.isfinite(x)]
    if not v:
        return "—"
    return " / ".join(f"{q:.3g}" if abs(q) < 10 else f"{q:.0f}" for q in np.percentile(v, qs))


def _failure_kind(r: Mapping[str, Any]) -> str:
    if r.get("status", "finished") != "finished":
        return f"{r['status']}: {r.get('error')}"
    why = []
    if r.get("robots_inside_obstacle"):
        why.append(f"{r['robots_inside_obstacle']} inside")
    if r.get("member_loss"):
        why.append(f"member loss {r['member_loss']}")
    if r.get("arrived_fraction") != 1.0:
        why.append(f"arrived {r.get('arrived_fraction', 0.0):.2f}" + (" (timed out)" if r.get("timed_out")
                                                                      else ""))
    return ", ".join(why)


def report_markdown(rows: Sequence[Mapping[str, Any]], *, title: str, command: str) -> str:
    """The campaign's results block: per strategy, success rate and distributions; every failure."""
    out = [f"### {title}", "", f"`{command}`", ""]
    layouts = sorted({int(r["params"]["layout"]) for r in rows})
    crashed = [r for r in rows if r["status"] != "finished"]
    out.append(f"{len(rows)} runs: {len(layouts)} layouts x {len(STRATEGIES)} strategies. Success = every "
               "robot arrived, none ever inside the obstacle (true positions), no member lost. Travel "
               "time: travel_time_s, the mean arrival time, s; E_oa: the walker reading (eqs. 10-11, "
               "cylinders only). "
               "Distributions: min / p5 / median / p95 / max.")
    out += ["", "| strategy | runs | success | 2-D | 3-D | sphere | cylinder | box | travel time (s) | "
            "E_oa (cylinders) | clearance min (m) | wall (s/run) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for strategy in STRATEGIES:
        sub = [r for r in rows if r["params"]["strategy"] == strategy]
        if not sub:
            continue

        def rate(rs: Sequence[Mapping[str, Any]]) -> str:
            return f"{sum(succeeded(r) for r in rs)}/{len(rs)}" if rs else "—"

        by = {k: [r for r in sub if r["params"]["shape"]["kind"] == k]
              for k in ("sphere", "cylinder", "box")}
        dims = {d: [r for r in sub if r["params"]["dimensions"] == d] for d in (2, 3)}
        ok = sum(succeeded(r) for r in sub)
        out.append(
            f"| {strategy} | {len(sub)} | {ok}/{len(sub)} ({100.0 * ok / len(sub):.1f} %) | "
            f"{rate(dims[2])} | {rate(dims[3])} | {rate(by['sphere'])} | {rate(by['cylinder'])} | "
            f"{rate(by['box'])} | "
            f"{_pct([r['travel_time_s'] for r in sub])} | "
            f"{_pct([r['obstacle_efficiency'] for r in sub])} | "
            f"{_pct([r['obstacle_clearance_min_m'] for r in sub])} | "
            f"{np.mean([r['wall_time_s'] or 0.0 for r in sub]):.1f} |")
    failures = [r for r in rows if not succeeded(r)]
    out += ["", f"**Failures: {len(failures)}** (of which {len(crashed)} raised)." if failures
            else "**Failures: none.**", ""]
    if failures:
        out += ["| strategy | layout | N | seed | dims | obstacle | waypoints | outcome | walk events |",
                "|---|---|---|---|---|---|---|---|---|"]
        for r in sorted(failures, key=lambda r: (r["params"]["strategy"],
                                                 r["params"]["layout"])):
            p = r["params"]
            sc = r["scenario"]
            extra = r.get("extra") or {}
            shape = json.dumps(p["shape"], separators=(",", ":"))
            wps = json.dumps(sc["path"]["waypoints"], separators=(",", ":"))
            events = ", ".join(f"{k} {v}" for k, v in sorted(extra.get("walk_events", {}).items()))
            out.append(f"| {p['strategy']} | {p['layout']} | {p['n_robots']} | {r['seed']} | "
                       f"{p['dimensions']} | `{shape}` | `{wps}` | {_failure_kind(r)} | {events} |")
    return "\n".join(out) + "\n"


def _write_block(doc: Path, block: str) -> None:
    text = doc.read_text() if doc.exists() else ""
    wrapped = f"{_BEGIN}\n{block}{_END}"
    if _BEGIN in text and _END in text:
        text = re.sub(re.escape(_BEGIN) + r".*?" + re.escape(_END), lambda _: wrapped, text, flags=re.S)
    else:
        text = text.rstrip("\n") + "\n\n" + wrapped + "\n"
    doc.write_text(text)


# --------------------------------------------------------------------------------------------- CLI
def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m netswarm.experiments.obstacle_campaign",
                                 description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run layouts x strategies, one at a time, into the store (resumable)")
    r.add_argument("--layouts", type=int, default=500)
    r.add_argument("--first", type=int, default=0, help="first layout index")
    r.add_argument("--campaign-seed", type=int, default=13)
    r.add_argument("--n-robots", type=int, nargs=2, default=list(SPACE.n_robots), metavar=("MIN", "MAX"))
    r.add_argument("--strategies", nargs="+", choices=STRATEGIES, default=list(STRATEGIES))
    r.add_argument("--sensing", choices=[s.value for s in Sensing], default="shape",
                   help="obstacles.sensing of every run (default: shape; use a store of its own)")
    r.add_argument("--store", type=Path, default=Path("out/obstacle_campaign.sqlite"))
    r.add_argument("--workers", type=int, default=1, help="local Dask workers (default 1)")
    r.add_argument("--other-code", choices=OTHER_CODE, default="refuse",
                   help="finished rows made by other simulator code: refuse (default), keep or rerun")
    r.add_argument("--quiet", action="store_true", help=argparse.SUPPRESS)
    w = sub.add_parser("report", help="write the results block into the results page")
    w.add_argument("--store", type=Path, default=Path("out/obstacle_campaign.sqlite"))
    w.add_argument("--doc", type=Path, default=Path("docs/obstacle-results.md"))
    w.add_argument("--title", default="Randomised obstacle campaign")
    w.add_argument("--command-line", default="python -m netswarm.experiments.obstacle_campaign run")
    args = ap.parse_args(argv)
    if args.command == "report":
        rows = results(args.store, sweep=CAMPAIGN, status=None)
        _write_block(args.doc, report_markdown(rows, title=args.title, command=args.command_line))
        print(f"{args.doc}: {len(rows)} runs reported")
        return 0
    space = LayoutSpace(n_robots=(args.n_robots[0], args.n_robots[1]))
    specs = [_spec(args.campaign_seed, index, strategy, lay, space, args.sensing)
             for index in range(args.first, args.first + args.layouts)
             for lay in (layout(args.campaign_seed, index, space),) for strategy in args.strategies]
    try:
        return _run_campaign(specs, args)
    except StoreError as err:
        print(f"netswarm: error: {err}", file=sys.stderr)
        return 2


def _print_run(spec: RunSpec, status: str, rec: dict[str, Any] | None) -> None:
    o = spec.overrides
    if rec is None:
        print(f"{spec.point_id}: {status.upper()}", flush=True)
        return
    print(f"{spec.point_id:>18} N={o['n_robots']:2d} {o['dimensions']}-D {o['shape']['kind']:8s} "
          f"ok={succeeded(rec)!s:5} T={rec['travel_time_s']:7.1f} arr={rec['arrived_fraction']:.2f} "
          f"in={rec['robots_inside_obstacle']} loss={rec['member_loss']} "
          f"Eoa={rec['obstacle_efficiency']:.3f} wall={rec['wall_time_s']:.1f}s", flush=True)


def _run_campaign(specs: list[RunSpec], args: argparse.Namespace) -> int:
    """The runs on the sweep engine (:func:`netswarm.experiments.runner.execute`, ``--workers`` local
    workers), each row committed as it finishes; rows of other code are refused as ``netswarm sweep``
    refuses them (``--other-code``)."""
    keys = {s.key for s in specs}
    with Store(args.store) as store:
        rerun = other_code_keys(store.finished_codes(), keys, args, args.store, CAMPAIGN)
        report = execute(specs, store, n_workers=args.workers, run_fn=run_one, on_result=_print_run,
                         rerun=rerun)
    print(f"{report.finished} runs in {report.wall_s:.0f} s ({report.skipped} already in the store, "
          f"{report.failed + report.died} failed)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
