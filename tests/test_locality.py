"""The house rule, checked: a robot acts only on what it holds — its own table and its own state.

Every controller and protocol round is vectorised over all robots, so nothing in the types stops robot i's
row from reading robot j's data. These properties do: change every *other* robot's believed position,
speed, hop index and table rows arbitrarily (even the number of rows), and robot i's command and state
after the round are bit-for-bit the same. And a static check: nothing under ``control/`` or ``protocol/``
imports the modules that hold ground truth (the world state, the medium, the metrics, the simulator).
"""

from __future__ import annotations

import ast
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import netswarm
from netswarm.config import HopRule, parse_scenario
from netswarm.control.follower import FollowerController
from netswarm.control.motion import LeaderlessController
from netswarm.geometry.paths import build_path
from netswarm.protocol.hierarchy import HopIndexProtocol
from netswarm.protocol.neighbours import TableView
from netswarm.protocol.roster import Roster
from netswarm.protocol.start import StartProtocol
from netswarm.radio.packets import NO_HOP

N = 6
coord = st.floats(-400.0, 400.0, allow_nan=False)
point = st.tuples(coord, coord, st.floats(-50.0, 50.0, allow_nan=False))
# Speeds either side of the start protocol's settle speed (2 m/s below).
SPEEDS = st.sampled_from([0.0, 0.5, 1.9, 2.1, 15.0])


@st.composite
def tables(draw: Any, n: int = N) -> dict[int, list[dict[str, Any]]]:
    """Rows per owner: some neighbours, each with an advertised position, hop index, arrival, counts."""
    out: dict[int, list[dict[str, Any]]] = {}
    for i in range(n):
        others = [j for j in range(n) if j != i]
        nbrs = sorted(draw(st.lists(st.sampled_from(others), unique=True, max_size=n - 1)))
        out[i] = [{"nbr": j, "pos": draw(point), "hop": draw(st.integers(NO_HOP, n)),
                   "arrived": draw(st.booleans()), "ready": draw(st.integers(0, n)),
                   "start_at": draw(st.sampled_from([np.inf, 15.0, 30.0])), "lseq": draw(st.integers(-1, 5)),
                   "tail": draw(st.integers(NO_HOP, n)), "stretch": draw(st.floats(0.0, 400.0))}
                  for j in nbrs]
    return out


def _view(rows: dict[int, list[dict[str, Any]]]) -> TableView:
    flat = [(i, r) for i in sorted(rows) for r in rows[i]]
    k = len(flat)

    def col(name: str, dtype: Any) -> np.ndarray:
        return np.array([r[name] for _, r in flat], dtype=dtype).reshape(k, *(() if name != "pos" else (3,)))

    return TableView(
        owner=np.array([i for i, _ in flat], dtype=np.int64), neighbour=col("nbr", np.int64),
        position=col("pos", float), heard_at_s=np.zeros(k), sent_at_s=np.zeros(k),
        seq=np.zeros(k, dtype=np.int64), role=np.zeros(k, dtype=np.int64), hop_index=col("hop", np.int64),
        arrived=col("arrived", bool), leader_seq=col("lseq", np.int64),
        claim_leader=np.full(k, -1, dtype=np.int64), claim_epoch=np.zeros(k, dtype=np.int64),
        ready_hops=col("ready", np.int64), start_at_s=col("start_at", float),
        velocity=np.zeros((k, 3)), tail_hops=col("tail", np.int64), stretch_m=col("stretch", float))


def _mixed(mine: dict[int, list[dict[str, Any]]], theirs: dict[int, list[dict[str, Any]]],
           i: int) -> dict[int, list[dict[str, Any]]]:
    """Robot i's rows from ``mine``, everyone else's from ``theirs``."""
    return {j: (mine[j] if j == i else theirs[j]) for j in mine}


def _scenario(strategy: str = "leaderless", **kw: Any) -> Any:
    return parse_scenario({
        "swarm": {"n_robots": N},
        "path": {"kind": "polyline", "waypoints": [[0.0, 0.0, 0.0], [300.0, 100.0, 0.0], [3000.0, 0.0, 0.0]]},
        "leader": {"strategy": strategy, "leader_id": 0, "leader_attraction": "lower"}, **kw})


def _controller(strategy: str, hop: np.ndarray) -> LeaderlessController:
    sc = _scenario(strategy)
    path = build_path(sc.path)
    if strategy == "leaderless":
        return LeaderlessController(sc, path)
    return FollowerController(sc, path, 0, hop)


@settings(max_examples=60)
@given(i=st.integers(0, N - 1), strategy=st.sampled_from(["leaderless", "hierarchical", "egalitarian"]),
       rows=tables(), others=tables(), believed=st.lists(point, min_size=N, max_size=N),
       fake=st.lists(point, min_size=N, max_size=N),
       hop=st.lists(st.integers(NO_HOP, N), min_size=N, max_size=N),
       fake_hop=st.lists(st.integers(NO_HOP, N), min_size=N, max_size=N),
       travelling=st.lists(st.booleans(), min_size=N, max_size=N))
def test_a_robots_command_depends_only_on_its_own_table_and_state(
        i, strategy, rows, others, believed, fake, hop, fake_hop, travelling):
    own_pos = np.array(believed, dtype=float)
    other_pos = np.array(fake, dtype=float)
    other_pos[i] = own_pos[i]
    own_hop = np.array(hop, dtype=np.int64)
    other_hop = np.array(fake_hop, dtype=np.int64)
    other_hop[i] = own_hop[i]
    trav = np.array(travelling)
    trav_other = ~trav
    trav_other[i] = trav[i]
    a, b = _controller(strategy, own_hop), _controller(strategy, other_hop)
    alive = np.ones(N, dtype=bool)
    for _ in range(3):  # a few rounds: per-robot state (ratios, waypoints, arrival) must stay local too
        out_a = a.step(own_pos, _view(rows), travelling=trav, active=alive)
        out_b = b.step(other_pos, _view(_mixed(rows, others, i)), travelling=trav_other, active=alive)
        np.testing.assert_array_equal(out_a.velocity[i], out_b.velocity[i])
        for name in ("alpha_ratio", "beta_ratio", "next_waypoint", "arrived"):
            assert getattr(a, name)[i] == getattr(b, name)[i], name
        own_pos = own_pos + out_a.velocity * 0.5
        other_pos = other_pos + out_b.velocity * 0.5
        other_pos[i] = own_pos[i]


@settings(max_examples=60)
@given(i=st.integers(0, N - 1), rows=tables(), others=tables(),
       speed=st.lists(SPEEDS, min_size=N, max_size=N), fake_speed=st.lists(SPEEDS, min_size=N, max_size=N),
       now=st.sampled_from([2.0, 10.0, 20.0, 40.0, 120.0]))
def test_a_robots_start_decision_depends_only_on_its_own_table_and_speed(i, rows, others, speed, fake_speed,
                                                                        now):
    def proto() -> StartProtocol:
        return StartProtocol(N, settle_speed_mps=2.0, min_s=3.0, deadline_s=120.0, delay_s=5.0, hops=N - 1)

    a, b = proto(), proto()
    own, other = np.array(speed), np.array(fake_speed)
    other[i] = own[i]
    alive = np.ones(N, dtype=bool)
    for k in range(3):
        a.update(_view(rows), own, alive, now + k)
        b.update(_view(_mixed(rows, others, i)), other, alive, now + k)
        assert a.ready_hops[i] == b.ready_hops[i]
        assert a.start_at_s[i] == b.start_at_s[i]
        assert a.started[i] == b.started[i]


@settings(max_examples=60)
@given(i=st.integers(0, N - 1), rule=st.sampled_from(list(HopRule)), rows=tables(), others=tables(),
       believed=st.lists(point, min_size=N, max_size=N), fake=st.lists(point, min_size=N, max_size=N))
def test_a_robots_hop_index_tail_and_stretch_depend_only_on_its_own_table(i, rule, rows, others, believed,
                                                                          fake):
    def proto() -> HopIndexProtocol:
        return HopIndexProtocol(N, 0, rule, control_period_s=0.5, timeout_s=3.0, window_s=2.0, max_index=N,
                                range_m=300.0)

    mine = np.array(believed, dtype=float)
    theirs = np.array(fake, dtype=float)
    theirs[i] = mine[i]  # others' beliefs about themselves change; robot i's own does not
    a, b = proto(), proto()
    for k in range(4):
        a.update(_view(rows), 0.5 * k, mine)
        b.update(_view(_mixed(rows, others, i)), 0.5 * k, theirs)
        assert a.hop[i] == b.hop[i]
        assert a.epoch[i] == b.epoch[i]
        assert a.tail[i] == b.tail[i]
        assert a.stretch_m[i] == b.stretch_m[i]


@settings(max_examples=60)
@given(i=st.integers(0, N - 1), first=tables(), rows=tables(), others=tables(),
       believed=st.lists(point, min_size=N, max_size=N), fake=st.lists(point, min_size=N, max_size=N))
def test_a_robots_roster_and_fix_of_the_leader_depend_only_on_its_own_table(i, first, rows, others, believed,
                                                                         fake):
    def heard(view: TableView, step: int) -> TableView:
        # Rows sent at their hop index's time, from the previous round's advertised roster.
        return replace(view, sent_at_s=view.hop_index.astype(float) + 1.0,
                       advert_step=np.full(view.size, step, dtype=np.int64))

    mine = np.array(believed, dtype=float)
    theirs = np.array(fake, dtype=float)
    theirs[i] = mine[i]
    a, b = Roster(N, 0, horizon_steps=4), Roster(N, 0, horizon_steps=4)
    # The same first round for both (what everyone advertised), then a round in which only robot i's
    # rows are the same: robot i's roster and fix come out the same.
    a.update(heard(_view(first), -1), 5.0, 1, mine)
    b.update(heard(_view(first), -1), 5.0, 1, mine)
    a.update(heard(_view(rows), 1), 10.0, 2, mine)
    b.update(heard(_view(_mixed(rows, others, i)), 1), 10.0, 2, theirs)
    np.testing.assert_array_equal(a.heard_s[i], b.heard_s[i])
    assert a.leader_heard_s[i] == b.leader_heard_s[i]
    np.testing.assert_array_equal(a.leader_position[i], b.leader_position[i])


# Modules that hold or compute ground truth: a robot's code must not import them.
GROUND_TRUTH = ("netswarm.world", "netswarm.radio.medium", "netswarm.metrics", "netswarm.metrics.hierarchy",
                "netswarm.metrics.obstacles", "netswarm.metrics.observer", "netswarm.metrics.extra",
                "netswarm.metrics.flocking", "netswarm.sim", "netswarm.simulation", "netswarm.api",
                "netswarm.record", "netswarm.experiments")


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def test_nothing_a_robot_runs_imports_ground_truth():
    root = Path(netswarm.__file__).parent
    offenders = []
    for package in ("control", "protocol"):
        for path in sorted((root / package).glob("*.py")):
            for name in _imports(path):
                if any(name == g or name.startswith(g + ".") for g in GROUND_TRUTH):
                    offenders.append(f"{package}/{path.name} imports {name}")
    assert offenders == []


def test_robot_control_code_never_imports_simpy():
    root = Path(netswarm.__file__).parent
    assert [p.name for p in sorted((root / "control").glob("*.py")) if "simpy" in _imports(p)] == []
