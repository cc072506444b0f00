"""Paper Fig. 12: a robot failure and the swarm healing, drawn from one recorded run.

The run is the failure point of ``scenarios/paper/sweep_fig12.toml`` (leaderless, line, N = 20, robot 14
fails at travel time 200 s) with seed 1, re-simulated with a recorder (runs are deterministic, so it is
the same run the sweep stored). The figure has six snapshots of the true positions and true Rc links
(t < 200 s, 200, 210, 220, 230, 240 s, the instants of the paper's panels (a)-(f)) and three time series:
connectivity of the live robots' true Rc-graph, the number of table entries still naming the failed robot,
and the mean deviation of the live robots' neighbour distances from Rd. With ``--store`` (the sweep's
store) the figure also states how the ten seeds with and without the failure compare.

    python analysis/fig12_failure.py [--store out/figs/fig12.sqlite] [--out docs/figures]

The run is rebuilt from the sweep file, looked up in the current directory's ``scenarios/paper/`` and
then beside the package (a source checkout); :func:`sweep_file` says where, or None.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

SWEEP_RELATIVE = Path("scenarios") / "paper" / "sweep_fig12.toml"
SNAP_TIMES_S = (190.0, 200.0, 210.0, 220.0, 230.0, 240.0)


@dataclass
class FailureLog:
    """A netswarm Recorder keeping what Fig. 12 needs: snapshots near the failure and per-step series."""

    snap_times_s: tuple[float, ...] = SNAP_TIMES_S
    desired_m: float = 260.0
    travel_start_s: float = math.nan
    failed: dict[int, float] = field(default_factory=dict)
    t: list[float] = field(default_factory=list)
    connected: list[bool] = field(default_factory=list)
    stale_entries: list[int] = field(default_factory=list)
    deviation_m: list[float] = field(default_factory=list)
    snaps: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)

    def medium_observer(self) -> None:
        return None

    def on_run_event(self, t_s: float, kind: str, data: dict[str, Any]) -> None:
        if kind == "travel_start":
            self.travel_start_s = t_s
        elif kind == "failed":
            self.failed[int(data["robot"])] = float(data["travel_time_s"])

    def on_table_changes(self, t_s: float, changes: Any) -> None:
        return None

    def wants_steps(self) -> bool:
        return True

    def on_step(self, snap: Any) -> None:
        if math.isnan(self.travel_start_s):
            return
        tt = snap.t_s - self.travel_start_s
        alive = np.asarray(snap.alive, dtype=bool)
        src, dst = np.asarray(snap.true_src), np.asarray(snap.true_dst)
        keep = alive[src] & alive[dst]
        src, dst = src[keep], dst[keep]
        self.t.append(tt)
        self.connected.append(bool(snap.connected))
        dead = np.flatnonzero(~alive)
        owners_alive = alive[snap.table.owner]
        self.stale_entries.append(int(np.isin(snap.table.neighbour[owners_alive], dead).sum()))
        pos = np.asarray(snap.true_position, dtype=float)
        if src.shape[0]:
            d = np.linalg.norm(pos[src] - pos[dst], axis=1)
            self.deviation_m.append(float(np.abs(d - self.desired_m).mean()))
        else:
            self.deviation_m.append(math.nan)
        for ts in self.snap_times_s:
            if ts not in self.snaps and tt >= ts:
                self.snaps[ts] = (pos.copy(), alive.copy(), src.copy(), dst.copy())


def sweep_file() -> Path | None:
    """The Fig. 12 sweep file: under the current directory, else in the source tree the package sits in."""
    for root in (Path.cwd(), Path(__file__).resolve().parents[2]):
        if (root / SWEEP_RELATIVE).is_file():
            return root / SWEEP_RELATIVE
    return None


def record(seed: int = 1) -> tuple[FailureLog, Any]:
    """Run the failure point of the Fig. 12 sweep with ``seed`` and return its log and result."""
    from netswarm.config import parse_scenario
    from netswarm.experiments.sweep import expand, load_sweep
    from netswarm.sim import run

    path = sweep_file()
    if path is None:
        raise FileNotFoundError(f"{SWEEP_RELATIVE}: not found (run from the repository's root)")
    spec = next(s for s in expand(load_sweep(path))
                if s.overrides.get("faults.failures") and s.seed == seed)
    scenario = parse_scenario(spec.scenario)
    log = FailureLog(desired_m=scenario.motion.desired_distance_m)
    result = run(scenario, seed=seed, recorder=log)
    return log, result


def store_summary(store: Path | None) -> str:
    """One line comparing the seeds with and without the failure in the Fig. 12 sweep's store."""
    if store is None or not store.is_file():
        return ""
    from netswarm.experiments.store import results

    rows = results(store)
    parts = []
    for label, failed in (("no failure", False), ("robot 14 fails", True)):
        sel = [r for r in rows if bool(r["params"].get("faults.failures")) == failed]
        if not sel:
            continue
        loss = max(int(r["member_loss"]) for r in sel)
        conn = float(np.mean([r["connected_fraction"] for r in sel]))
        tt = float(np.mean([r["travel_time_s"] for r in sel]))
        parts.append(f"{label}: {len(sel)} seeds, max member loss {loss}, connected {conn:.3f}, "
                     f"T {tt:.0f} s")
    return "; ".join(parts)


def draw(log: FailureLog, out: Path, summary: str = "") -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(15, 8.5))
    grid = fig.add_gridspec(2, 6, height_ratios=[1.15, 1.0])
    labels = "abcdef"
    dead_ids = set(log.failed)
    for k, ts in enumerate(log.snap_times_s):
        ax = fig.add_subplot(grid[0, k])
        if ts not in log.snaps:
            ax.set_axis_off()
            continue
        pos, alive, src, dst = log.snaps[ts]
        centre = pos[alive, :2].mean(axis=0)
        xy = pos[:, :2] - centre
        for a, b in zip(src, dst, strict=True):
            if a < b:
                ax.plot(xy[[a, b], 0], xy[[a, b], 1], color="0.6", lw=0.7, zorder=1)
        ax.scatter(xy[alive, 0], xy[alive, 1], s=14, color="tab:blue", zorder=2)
        for r in dead_ids:
            if not alive[r]:
                ax.scatter(xy[r, 0], xy[r, 1], s=70, facecolors="none", edgecolors="red", lw=1.5, zorder=3)
            else:
                ax.scatter(xy[r, 0], xy[r, 1], s=14, color="orange", zorder=3)
        ax.set_aspect("equal")
        ax.set_xlim(-900, 900)
        ax.set_ylim(-900, 900)
        name = "t < 200 s" if ts < 200.0 else f"t = {ts:.0f} s"
        ax.set_title(f"({labels[k]}) {name}", fontsize=9)
        ax.tick_params(labelsize=7)
        if k == 0:
            ax.set_ylabel("m from the live robots' centroid", fontsize=8)
    t = np.asarray(log.t)
    window = (t >= 150.0) & (t <= 320.0)
    series = [
        (np.asarray(log.connected, dtype=float), "true Rc-graph of live robots connected"),
        (np.asarray(log.stale_entries, dtype=float), "table entries naming the failed robot"),
        (np.asarray(log.deviation_m), "mean |D - Rd| of true links (m)"),
    ]
    for k, (y, title) in enumerate(series):
        ax = fig.add_subplot(grid[1, 2 * k: 2 * k + 2])
        ax.plot(t[window], y[window], lw=1.0)
        for tf in log.failed.values():
            ax.axvline(tf, color="red", ls="--", lw=0.8)
        ax.set_xlabel("travel time (s)")
        ax.set_title(title, fontsize=9)
    fail_txt = ", ".join(f"robot {r} at {tf:.0f} s" for r, tf in log.failed.items()) or "none"
    fig.suptitle("Fig. 12: robot failure and self-healing (leaderless, line, N = 20, seed 1; failed: "
                 f"{fail_txt}; orange = the robot before it fails, red circle after)", fontsize=10)
    if summary:
        fig.text(0.5, 0.005, summary, ha="center", fontsize=8)
    fig.tight_layout(rect=(0, 0.02, 1, 0.96))
    out.mkdir(parents=True, exist_ok=True)
    path = out / "fig12.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def healing_numbers(log: FailureLog) -> dict[str, float]:
    """When the failure's traces vanish: stale entries gone, connectivity after the failure."""
    t = np.asarray(log.t)
    stale = np.asarray(log.stale_entries)
    conn = np.asarray(log.connected)
    tf = min(log.failed.values()) if log.failed else math.nan
    after = t >= tf
    gone = t[after & (stale == 0)]
    dev = np.asarray(log.deviation_m)
    return {
        "failure_s": tf,
        "stale_entries_gone_s": float(gone[0] - tf) if gone.shape[0] else math.nan,
        "stale_entries_max": float(stale[after].max()) if after.any() else math.nan,
        "connected_after_fraction": float(conn[after].mean()) if after.any() else math.nan,
        "deviation_before_m": float(np.nanmean(dev[(t > tf - 20) & (t < tf)])),
        "deviation_peak_m": float(np.nanmax(dev[after & (t < tf + 60)])),
        "deviation_at_240_m": float(np.nanmean(dev[(t >= 235) & (t <= 245)])),
    }
