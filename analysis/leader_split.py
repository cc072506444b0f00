"""How a hierarchical swarm breaks under message loss (docs/message-loss.md, "Why the leader case breaks").

Re-simulates the leader-case runs of the message-loss sweeps (``scenarios/sweeps/loss_bernoulli.toml`` and
``loss_bursty.toml``, the points with ``leader.strategy = "hierarchical"``; runs are deterministic, so
these are the runs the stores hold) and watches each one for the first control step at which the true
Rc-graph is split. At that step it notes which robots are cut off from the leader, how many of them
still have a hop index and how fast they move, and whether the leader's own table was empty in the
10 s before; 60 s later it notes how far the leader and the cut-off robots have moved and how many of
the cut-off robots are left without a hop index. It prints one Markdown row per run that split, and
totals.

    python analysis/leader_split.py [--sweep FILE ...] [--seeds 1,2,3]
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from netswarm.config import BernoulliLoss, GilbertElliottLoss, Scenario, Strategy, parse_scenario
from netswarm.experiments.sweep import RunSpec, expand, load_sweep
from netswarm.metrics import components
from netswarm.radio.packets import NO_HOP, Role
from netswarm.record.recorder import NullRecorder, StepSnapshot
from netswarm.sim import run

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = (ROOT / "scenarios" / "sweeps" / "loss_bernoulli.toml",
          ROOT / "scenarios" / "sweeps" / "loss_bursty.toml")
EMPTY_WINDOW_S = 10.0
FOLLOW_S = 60.0


class _Done(Exception):
    """Raised from the recorder to end a run once the split has been followed for FOLLOW_S."""


@dataclass
class Split:
    t_s: float
    with_leader: int
    cut_off: int
    cut_off_without_index: int
    cut_off_speed_mps: float
    leader_speed_mps: float
    leader_table_emptied: bool
    leader_moved_m: float = float("nan")
    cut_off_moved_m: float = float("nan")
    cut_off_without_index_later: int = -1


class SplitWatch(NullRecorder):
    """A recorder that finds the first split of the true graph and follows it for FOLLOW_S."""

    def __init__(self) -> None:
        self.last_empty_s = -np.inf
        self.split: Split | None = None
        self._cut = np.zeros(0, dtype=np.int64)
        self._x0 = (0.0, 0.0)

    def wants_steps(self) -> bool:
        return True

    def on_step(self, snap: StepSnapshot) -> None:
        if not snap.travelling:
            return
        leader = int(np.flatnonzero(snap.role == int(Role.LEADER))[0])
        if not np.any(snap.table.owner == leader):
            self.last_empty_s = snap.t_s
        along = snap.true_position[:, 0]  # the loss sweeps' path is the x axis
        if self.split is None:
            if snap.connected:
                return
            # The graph snap.connected was decided on: the medium's true Rc pairs among live robots.
            _, label = components(snap.alive.shape[0], snap.true_src, snap.true_dst, snap.alive)
            cut = np.flatnonzero(snap.alive & (label != label[leader]))
            head = np.flatnonzero(snap.alive & (label == label[leader]))
            if cut.size == 0:
                return
            speed = np.linalg.norm(snap.velocity, axis=1)
            self._cut = cut
            self._x0 = (float(along[leader]), float(along[cut].mean()))
            self.split = Split(
                t_s=snap.t_s, with_leader=int(head.size), cut_off=int(cut.size),
                cut_off_without_index=int(np.sum(snap.hop_index[cut] == NO_HOP)),
                cut_off_speed_mps=float(speed[cut].mean()), leader_speed_mps=float(speed[leader]),
                leader_table_emptied=snap.t_s - self.last_empty_s <= EMPTY_WINDOW_S)
        elif snap.t_s >= self.split.t_s + FOLLOW_S:
            self.split.leader_moved_m = float(along[leader]) - self._x0[0]
            self.split.cut_off_moved_m = float(along[self._cut].mean()) - self._x0[1]
            self.split.cut_off_without_index_later = int(np.sum(snap.hop_index[self._cut] == NO_HOP))
            raise _Done


def leader_runs(sweeps: list[Path], seeds: set[int] | None) -> list[RunSpec]:
    specs = [s for f in sweeps for s in expand(load_sweep(f))
             if s.scenario["leader"]["strategy"] == Strategy.HIERARCHICAL.value]
    return [s for s in specs if seeds is None or s.seed in seeds]


def watch(scenario: Scenario, seed: int) -> Split | None:
    rec = SplitWatch()
    with contextlib.suppress(_Done):
        run(scenario, seed, recorder=rec)
    return rec.split


def _label(scenario: Scenario) -> str:
    loss = scenario.radio.loss
    if not loss:
        return "no loss"
    m = loss[0]
    if isinstance(m, BernoulliLoss):
        return f"Bernoulli {m.p:.0%}"
    if isinstance(m, GilbertElliottLoss):
        return f"bursty {m.stationary_loss:.0%}"
    return m.kind


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", type=Path, action="append", help="sweep file (default: the two loss sweeps)")
    ap.add_argument("--seeds", help="comma-separated seeds (default: every seed of the sweep)")
    args = ap.parse_args(argv)
    seeds = {int(s) for s in args.seeds.split(",")} if args.seeds else None
    specs = leader_runs(args.sweep or list(SWEEPS), seeds)
    print("| loss | seed | split at (s) | with leader / cut off | cut off: no index, speed (m/s) | "
          "leader speed (m/s) | leader table empty in the 10 s before | 60 s later: leader moved / cut off "
          "moved (m) | cut off without index |")
    print("|---|---|---|---|---|---|---|---|---|")
    splits: list[Split] = []
    for spec in specs:
        scenario = parse_scenario(spec.scenario)
        sp = watch(scenario, spec.seed)
        if sp is None:
            continue
        splits.append(sp)
        print(f"| {_label(scenario)} | {spec.seed} | {sp.t_s:.0f} | {sp.with_leader} / {sp.cut_off} | "
              f"{sp.cut_off_without_index}, {sp.cut_off_speed_mps:.1f} | {sp.leader_speed_mps:.1f} | "
              f"{'yes' if sp.leader_table_emptied else 'no'} | "
              f"{sp.leader_moved_m:.0f} / {sp.cut_off_moved_m:.0f} | "
              f"{sp.cut_off_without_index_later} of {sp.cut_off} |", flush=True)
    n = len(splits)
    all_lost = sum(s.cut_off_without_index_later == s.cut_off for s in splits)
    still = sum(abs(s.cut_off_moved_m) <= 10.0 for s in splits)
    print(f"\n{len(specs)} leader runs, {n} split. 60 s after the split: every cut-off robot without a hop "
          f"index in {all_lost}; the cut-off robots moved <= 10 m on average in {still}; the leader moved "
          f"{_range([s.leader_moved_m for s in splits], '.0f')} m.")
    for emptied in (True, False):
        part = [s for s in splits if s.leader_table_emptied is emptied]
        if not part:
            continue
        speeds = [s.cut_off_speed_mps for s in part]
        leader = _range([s.leader_speed_mps for s in part], ".1f")
        print(f"Leader's table {'empty' if emptied else 'never empty'} in the 10 s before the split: "
              f"{len(part)} runs; robots cut off {_range([s.cut_off for s in part], 'd')}; their mean speed "
              f"at the split {_range(speeds, '.1f')} m/s (median {float(np.median(speeds)):.1f}, 0 in "
              f"{sum(v < 0.05 for v in speeds)}); the leader's speed {leader} m/s.")
    return 0


def _range(values: list[float] | list[int], fmt: str) -> str:
    return f"{format(min(values), fmt)}-{format(max(values), fmt)}" if values else "-"


if __name__ == "__main__":
    sys.exit(main())
