"""Tests for netswarm.control.follower: eq. (7) for followers, Table II for the leader, egalitarian."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netswarm.config import Strategy, parse_scenario
from netswarm.control.follower import FollowerController, attraction_mask
from netswarm.geometry.paths import build_path
from netswarm.protocol.neighbours import TableView
from netswarm.protocol.roster import Roster
from netswarm.radio.packets import NO_HOP

RD, RC = 260.0, 300.0


def _table(owner, neighbour, position, hop, arrived=None) -> TableView:
    k = len(owner)
    return TableView(
        owner=np.asarray(owner, dtype=np.int64), neighbour=np.asarray(neighbour, dtype=np.int64),
        position=np.asarray(position, dtype=float).reshape(k, 3), heard_at_s=np.zeros(k),
        sent_at_s=np.zeros(k), seq=np.zeros(k, dtype=np.int64), role=np.zeros(k, dtype=np.int64),
        hop_index=np.asarray(hop, dtype=np.int64),
        arrived=np.zeros(k, dtype=bool) if arrived is None else np.asarray(arrived, dtype=bool),
    )


def _controller(n: int, strategy: str, hop: list[int], leader: int = 0, adaptive: bool = True,
                leader_attraction: str = "all", **motion: Any) -> FollowerController:
    scenario = parse_scenario({
        "swarm": {"n_robots": n},
        "path": {"kind": "polyline", "waypoints": [[0.0, 0.0, 0.0], [5000.0, 0.0, 0.0]]},
        "leader": {"strategy": strategy, "leader_id": leader, "leader_attraction": leader_attraction},
        "motion": motion,
        "adaptive": {"enabled": adaptive},
    })
    return FollowerController(scenario, build_path(scenario.path), leader,
                              np.asarray(hop, dtype=np.int64))


def _step(ctrl: FollowerController, believed, view: TableView, travelling: bool = True):
    return ctrl.step(np.asarray(believed, dtype=float), view, travelling=travelling,
                     active=np.ones(ctrl.n, dtype=bool))


# ----------------------------------------------------------------------------------- attraction set
def test_hierarchical_followers_are_attracted_only_by_strictly_lower_indices():
    owner = np.array([1, 1, 1, 1])
    nbr_hop = np.array([0, 1, 2, NO_HOP])
    own = np.array([0, 1])
    mask = attraction_mask(owner, nbr_hop, own, leader=0, strategy=Strategy.HIERARCHICAL)
    np.testing.assert_array_equal(mask, [True, False, False, False])


def test_follower_without_an_index_is_attracted_by_any_indexed_neighbour():
    mask = attraction_mask(np.array([1, 1]), np.array([4, NO_HOP]), np.array([0, NO_HOP]), leader=0,
                           strategy=Strategy.HIERARCHICAL)
    np.testing.assert_array_equal(mask, [True, False])


def test_leader_and_egalitarian_followers_are_attracted_by_every_neighbour():
    owner = np.array([0, 0, 1, 1])
    hop = np.array([1, 2, 0, 5])
    own = np.array([0, 1])
    np.testing.assert_array_equal(
        attraction_mask(owner, hop, own, leader=0, strategy=Strategy.HIERARCHICAL)[:2], [True, True])
    assert attraction_mask(owner, hop, own, leader=0, strategy=Strategy.EGALITARIAN).all()


@settings(max_examples=60, deadline=None)
@given(own_hop=st.integers(1, 6), hops=st.lists(st.integers(-1, 8), min_size=1, max_size=6),
       seed=st.integers(0, 2**16))
def test_followers_never_feel_attraction_from_neighbours_with_equal_or_higher_index(own_hop, hops, seed):
    # Moving every equal-or-higher-index neighbour to another place beyond Rd (where it could only
    # attract) must not change the follower's force at all. (Adaptation off: Avr(i), and so alpha_A,
    # rightly counts every neighbour.)
    rng = np.random.default_rng(seed)
    k = len(hops)

    def placed() -> np.ndarray:
        ang = rng.uniform(0.0, 2.0 * np.pi, k)
        r = rng.uniform(RD + 1.0, RC + 200.0, k)
        return np.column_stack([r * np.cos(ang), r * np.sin(ang), np.zeros(k)])

    base = placed()
    moved = base.copy()
    higher = np.array([h == NO_HOP or h >= own_hop for h in hops])
    moved[higher] = placed()[higher]
    forces = []
    for pos in (base, moved):
        ctrl = _controller(2, "hierarchical", [0, own_hop], leader=0, adaptive=False)
        believed = np.zeros((2, 3))
        believed[0] = [1e5, 1e5, 0.0]  # the leader, far away and out of the picture
        out = _step(ctrl, believed, _table([1] * k, list(range(k)), pos, hops))
        forces.append(out.f_resultant[1])
    np.testing.assert_allclose(forces[0], forces[1], atol=1e-9)
    if higher.all():
        np.testing.assert_allclose(forces[0], 0.0, atol=1e-12)


# ----------------------------------------------------------------------------------- motion
def test_follower_ignores_a_distant_higher_index_neighbour_but_follows_a_lower_one():
    believed = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [400.0, 0.0, 0.0]]
    pos = [[290.0, 0.0, 0.0]]
    ctrl = _controller(3, "hierarchical", [0, 2, 3], leader=2)
    still = _step(ctrl, believed, _table([1], [0], pos, [3]))
    np.testing.assert_allclose(still.velocity[1], 0.0)
    ctrl = _controller(3, "hierarchical", [0, 2, 3], leader=2)
    pulled = _step(ctrl, believed, _table([1], [0], pos, [1]))
    assert pulled.velocity[1, 0] > 0.0
    np.testing.assert_allclose(pulled.velocity[1, 1:], 0.0, atol=1e-12)


def test_egalitarian_follower_follows_any_neighbour():
    believed = [[400.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    ctrl = _controller(2, "egalitarian", [0, 1], leader=0)
    out = _step(ctrl, believed, _table([1], [0], [[0.0, 290.0, 0.0]], [5]))
    assert out.velocity[1, 1] > 0.0


@pytest.mark.parametrize("strategy", ["hierarchical", "egalitarian"])
def test_leader_with_the_lower_attraction_set_is_not_pulled_back_by_a_follower(strategy: str):
    # The leader at x = 0, a follower 290 m behind it (beyond Rd): under "all" the spring pulls the leader
    # back toward it; under "lower" (eq. (7) for l = 0: nobody is lower) only guidance acts, whatever the
    # followers' strategy.
    believed = [[0.0, 0.0, 0.0], [-290.0, 0.0, 0.0]]
    view = _table([0], [1], [[-290.0, 0.0, 0.0]], [1])
    tethered = _step(_controller(2, strategy, [0, 1]), believed, view)
    free = _step(_controller(2, strategy, [0, 1], leader_attraction="lower"), believed, view)
    assert tethered.f_topology[0, 0] < 0.0
    np.testing.assert_allclose(free.f_topology[0], 0.0)
    assert free.velocity[0, 0] > tethered.velocity[0, 0]


def test_followers_repel_from_every_neighbour_whatever_its_index():
    believed = [[5000.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    ctrl = _controller(2, "hierarchical", [0, 1], leader=0)
    out = _step(ctrl, believed, _table([1], [0], [[100.0, 0.0, 0.0]], [7]))
    assert out.velocity[1, 0] < 0.0  # pushed away from the too-close higher-index neighbour


def test_only_the_leader_feels_the_guidance_force():
    believed = [[0.0, 0.0, 0.0], [0.0, 500.0, 0.0]]
    ctrl = _controller(2, "hierarchical", [0, 1], leader=0)
    out = _step(ctrl, believed, _table([], [], np.zeros((0, 3)), []))
    assert np.linalg.norm(out.f_guidance[0]) > 0.0
    np.testing.assert_allclose(out.f_guidance[1], 0.0)
    np.testing.assert_allclose(out.velocity[1], 0.0)  # no neighbours, no path: a follower stands still
    assert out.velocity[0, 0] > 0.0


def test_followers_keep_their_beta_ratio_while_the_leader_adapts_its_own():
    # Leader and follower each have two neighbours at exactly Rd: "stable and strongly connected".
    believed = np.array([[0.0, 0.0, 0.0], [0.0, -RD, 0.0], [0.0, RD, 0.0], [-RD, -RD, 0.0]])
    view = _table([0, 0, 1, 1], [1, 2, 0, 3], [believed[1], believed[2], believed[0], believed[3]],
                  [1, 1, 0, 2])
    ctrl = _controller(4, "hierarchical", [0, 1, 1, 2], leader=0)
    _step(ctrl, believed, view)
    assert ctrl.beta_ratio[0] > 1.0
    assert ctrl.beta_ratio[1] == 1.0


@pytest.mark.parametrize("floor", [None, 1.0])
def test_a_leader_beta_floor_keeps_the_leaders_guidance_from_falling_below_it(floor):
    # The leader's neighbours stand at 100 and 250 m, a distorted topology (SD > Th5): Table II lowers
    # beta_G/beta_T every round, to adaptive.ratio_min unless leader.leader_beta_min holds it.
    scenario = parse_scenario({
        "swarm": {"n_robots": 3},
        "path": {"kind": "polyline", "waypoints": [[0.0, 0.0, 0.0], [5000.0, 0.0, 0.0]]},
        "leader": {"strategy": "hierarchical", "leader_id": 0, "leader_beta_min": floor},
    })
    ctrl = FollowerController(scenario, build_path(scenario.path), 0, np.array([0, 1, 1]))
    believed = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [0.0, 250.0, 0.0]])
    view = _table([0, 0, 1, 2], [1, 2, 0, 0], [believed[1], believed[2], believed[0], believed[0]],
                  [1, 1, 0, 0])
    lowest = np.inf
    for _ in range(40):
        _step(ctrl, believed, view)
        lowest = min(lowest, float(ctrl.beta_ratio[0]))
    if floor is None:
        assert lowest == scenario.adaptive.ratio_min
    else:
        assert lowest >= floor


def test_a_leader_beta_floor_outside_the_ratio_bounds_is_refused():
    with pytest.raises(ValueError, match=r"leader\.leader_beta_min: must lie in \[adaptive\.ratio_min"):
        parse_scenario({"leader": {"strategy": "hierarchical", "leader_beta_min": 5.0}})


def test_during_initialisation_every_neighbour_attracts():
    believed = [[5000.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    ctrl = _controller(2, "hierarchical", [0, 1], leader=0)
    out = _step(ctrl, believed, _table([1], [0], [[290.0, 0.0, 0.0]], [9]), travelling=False)
    assert out.velocity[1, 0] > 0.0


# ----------------------------------------------------------------------------------- stopping
def test_a_follower_at_the_destination_does_not_know_it_has_arrived():
    believed = [[0.0, 0.0, 0.0], [5000.0, 0.0, 0.0]]
    ctrl = _controller(2, "hierarchical", [0, 1], leader=0)
    ctrl.next_waypoint[:] = 1
    out = _step(ctrl, believed, _table([], [], np.zeros((0, 3)), []))
    assert not ctrl.arrived[1]
    assert out.newly_arrived.shape[0] == 0


def test_the_leader_arrives_at_the_destination():
    believed = [[5000.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    ctrl = _controller(2, "hierarchical", [0, 1], leader=0)
    _step(ctrl, believed, _table([], [], np.zeros((0, 3)), []))
    assert ctrl.arrived[0] and not ctrl.arrived[1]


@pytest.mark.parametrize(("gap_m", "stops"), [(RD + 5.0, True), (RD + 15.0, False)])
def test_a_follower_stops_within_rd_plus_th1_of_an_arrived_neighbour(gap_m, stops):
    believed = [[5000.0, 0.0, 0.0], [5000.0 - gap_m, 0.0, 0.0]]
    ctrl = _controller(2, "hierarchical", [0, 1], leader=0)
    _step(ctrl, believed, _table([1], [0], [believed[0]], [0], arrived=[True]))
    assert bool(ctrl.arrived[1]) is stops


def _midway(gap_m: float, **leader: Any) -> tuple[FollowerController, list[list[float]], TableView]:
    """Follower 3 (index 2) between followers 1 and 2 (index 1), both arrived, ``gap_m`` from each."""
    scenario = parse_scenario({
        "swarm": {"n_robots": 4},
        "path": {"kind": "polyline", "waypoints": [[0.0, 0.0, 0.0], [5000.0, 0.0, 0.0]]},
        "leader": {"strategy": "hierarchical", "leader_id": 0, **leader},
        "adaptive": {"enabled": False},
    })
    ctrl = FollowerController(scenario, build_path(scenario.path), 0, np.array([0, 1, 1, 2]))
    believed = [[5000.0, 0.0, 0.0], [4000.0, -gap_m, 0.0], [4000.0, gap_m, 0.0], [4000.0, 0.0, 0.0]]
    return ctrl, believed, _table([3, 3], [1, 2], [believed[1], believed[2]], [1, 1], arrived=[True, True])


@pytest.mark.parametrize(("follower_stop", "stops"), [("paper", False), ("settled", True)])
def test_a_follower_held_still_between_arrived_guides_stops_only_by_the_settled_rule(follower_stop, stops):
    # Their pulls cancel: it stands 272 m from each, beyond Rd + Th1, and nothing will move it.
    ctrl, believed, view = _midway(RD + 12.0, follower_stop=follower_stop)
    for _ in range(3):
        out = _step(ctrl, believed, view)
    assert np.linalg.norm(out.velocity[3]) < 1e-9
    assert bool(ctrl.arrived[3]) is stops


def test_the_settled_rule_leaves_a_follower_that_is_still_closing_in():
    ctrl, believed, _ = _midway(RD + 12.0, follower_stop="settled")
    view = _table([3], [1], [believed[1]], [1], arrived=[True])  # one guide: its pull is not cancelled
    for _ in range(3):
        out = _step(ctrl, believed, view)
    assert np.linalg.norm(out.velocity[3]) > 1.0
    assert not ctrl.arrived[3]


def test_controller_refuses_a_leaderless_scenario():
    scenario = parse_scenario({})
    with pytest.raises(ValueError, match="strategy"):
        FollowerController(scenario, build_path(scenario.path), 0, np.zeros(20, dtype=np.int64))


# ----------------------------------------------------------------------------------- beyond the paper
def _variant(n: int, hop: list[int], tail: list[int] | None = None, stretch: list[float] | None = None,
             roster: Roster | None = None, **leader: Any) -> FollowerController:
    scenario = parse_scenario({
        "swarm": {"n_robots": n},
        "path": {"kind": "polyline", "waypoints": [[0.0, 0.0, 0.0], [5000.0, 0.0, 0.0]]},
        "leader": {"strategy": "hierarchical", "leader_id": 0, **leader},
        "adaptive": {"enabled": False},
    })
    return FollowerController(scenario, build_path(scenario.path), 0, np.asarray(hop, dtype=np.int64),
                              tail=None if tail is None else np.asarray(tail, dtype=np.int64),
                              stretch=None if stretch is None else np.asarray(stretch, dtype=float),
                              roster=roster)


def _leader_rows(k: int) -> tuple[list[list[float]], TableView]:
    """The leader at the origin with k followers at Rd behind it, each heard by the leader."""
    believed = [[0.0, 0.0, 0.0]] + [[-RD, RD * (j - k / 2), 0.0] for j in range(k)]
    view = _table([0] * k, list(range(1, k + 1)), believed[1:], [1] * k)
    return believed, view


@pytest.mark.parametrize(("k", "share"), [(1, 0.0), (2, 0.5), (3, 1.0), (4, 1.0)])
def test_a_waiting_leader_scales_its_guidance_by_the_neighbours_it_hears(k: int, share: float):
    believed, view = _leader_rows(k)
    free = _step(_variant(k + 1, [0] + [1] * k), believed, view).f_guidance[0]
    waiting = _step(_variant(k + 1, [0] + [1] * k, leader_wait="table"), believed, view).f_guidance[0]
    np.testing.assert_allclose(waiting, share * free)


@pytest.mark.parametrize(("depth", "share"), [(3, 1.0), (5, 1.0), (6, 0.5), (7, 0.0)])
def test_a_depth_paced_leader_slows_as_the_swarm_behind_it_deepens(depth: int, share: float):
    believed, view = _leader_rows(3)
    tail = [depth, 1, 1, 1]
    free = _step(_variant(4, [0, 1, 1, 1]), believed, view).f_guidance[0]
    paced = _step(_variant(4, [0, 1, 1, 1], tail=tail, leader_wait="depth", wait_depth=5),
                  believed, view).f_guidance[0]
    np.testing.assert_allclose(paced, share * free)


@pytest.mark.parametrize(("stretch_m", "share"), [(200.0, 1.0), (285.0, 1.0), (291.0, 0.5), (297.0, 0.0),
                                               (400.0, 0.0)])
def test_a_stretch_paced_leader_slows_as_the_longest_link_behind_it_nears_the_radio_range(
        stretch_m: float, share: float):
    # Rc = 300 m: full guidance up to 0.95 Rc (285 m), none from 0.99 Rc (297 m), linear between.
    believed, view = _leader_rows(3)
    free = _step(_variant(4, [0, 1, 1, 1]), believed, view).f_guidance[0]
    paced = _step(_variant(4, [0, 1, 1, 1], stretch=[stretch_m, 0.0, 0.0, 0.0], leader_wait="stretch"),
                  believed, view).f_guidance[0]
    np.testing.assert_allclose(paced, share * free, atol=1e-12)


@pytest.mark.parametrize(("depth", "stretch_m", "share"), [(5, 200.0, 1.0), (6, 200.0, 0.5), (5, 291.0, 0.5),
                                                       (6, 291.0, 0.25), (7, 200.0, 0.0), (5, 297.0, 0.0)])
def test_a_leader_paced_by_depth_and_stretch_takes_the_product_of_both_shares(depth: int, stretch_m: float,
                                                                              share: float):
    believed, view = _leader_rows(3)
    free = _step(_variant(4, [0, 1, 1, 1]), believed, view).f_guidance[0]
    paced = _step(_variant(4, [0, 1, 1, 1], tail=[depth, 1, 1, 1], stretch=[stretch_m, 0.0, 0.0, 0.0],
                           leader_wait="depth_stretch", wait_depth=5), believed, view).f_guidance[0]
    np.testing.assert_allclose(paced, share * free, atol=1e-12)


def test_a_stretch_paced_leader_that_hears_nobody_waits():
    believed, _ = _leader_rows(3)
    alone = _table([], [], np.zeros((0, 3)), [])
    out = _step(_variant(4, [0, 1, 1, 1], leader_wait="stretch"), believed, alone)
    np.testing.assert_allclose(out.f_guidance[0], 0.0)


def test_a_depth_paced_leader_takes_the_first_depth_it_hears_plus_two_as_its_limit():
    believed, view = _leader_rows(3)
    tail = np.array([3, 1, 1, 1])
    ctrl = _variant(4, [0, 1, 1, 1], tail=list(tail), leader_wait="depth")
    _step(ctrl, believed, view)
    assert ctrl.wait_depth == 5


def test_a_lost_follower_keeps_heading_where_its_guides_were_the_paper_one_stands_still():
    # Round 1: follower 1 hears its guide (index 0) 290 m ahead along +x. Round 2: the entry is gone.
    believed = [[5000.0, 3000.0, 0.0], [0.0, 0.0, 0.0]]
    heard = _table([1], [0], [[290.0, 0.0, 0.0]], [0])
    alone = _table([], [], np.zeros((0, 3)), [])
    for rule, moves in (("stop", False), ("heading", True)):
        ctrl = _variant(2, [0, 1], lost_follower=rule)
        _step(ctrl, believed, heard)
        out = _step(ctrl, believed, alone)
        assert bool(out.velocity[1, 0] > 1.0) is moves, rule
        np.testing.assert_allclose(out.velocity[1, 1:], 0.0, atol=1e-9)


def test_a_lost_followers_heading_fades_with_the_time_it_has_been_lost():
    believed = [[5000.0, 3000.0, 0.0], [0.0, 0.0, 0.0]]
    ctrl = _variant(2, [0, 1], lost_follower="heading", lost_heading_s=10.0)
    _step(ctrl, believed, _table([1], [0], [[290.0, 0.0, 0.0]], [0]))
    alone = _table([], [], np.zeros((0, 3)), [])
    speeds = [float(_step(ctrl, believed, alone).velocity[1, 0]) for _ in range(40)]
    assert speeds[0] > speeds[19] > speeds[39] > 0.0


@pytest.mark.parametrize(("weight", "pulled"), [(0.0, False), (0.3, True)])
def test_rear_attraction_lets_a_follower_feel_the_robots_behind_it(weight: float, pulled: bool):
    # Follower 1 (index 1) with a robot of index 2 at 290 m behind it, in range but beyond Rd.
    believed = [[5000.0, 3000.0, 0.0], [0.0, 0.0, 0.0], [-290.0, 0.0, 0.0]]
    out = _step(_variant(3, [0, 1, 2], rear_attraction=weight), believed,
                _table([1], [2], [[-290.0, 0.0, 0.0]], [2]))
    assert bool(out.velocity[1, 0] < -0.1) is pulled


def _roster(n: int, now_s: float, heard_s: list[float]) -> Roster:
    """A roster in which the leader (0) last heard of member j at ``heard_s[j - 1]``."""
    roster = Roster(n, leader=0, horizon_steps=4)
    roster.heard_s[0, 1:] = heard_s
    roster.t_s = now_s
    return roster


@pytest.mark.parametrize(("silent_s", "waits"), [(5.0, False), (12.0, True), (300.0, True), (320.0, False)])
def test_a_rejoining_leader_waits_for_a_member_gone_silent_until_it_gives_it_up(silent_s: float, waits: bool):
    # member_timeout_s 10 s, rejoin_wait_s 300 s: the leader waits for a member silent 10-310 s.
    believed, view = _leader_rows(3)
    now = 1000.0
    roster = _roster(4, now, [now - 1.0, now - 1.0, now - silent_s])
    out = _step(_variant(4, [0, 1, 1, 1], roster=roster, rejoin="roster"), believed, view)
    free = _step(_variant(4, [0, 1, 1, 1]), believed, view).f_guidance[0]
    np.testing.assert_allclose(out.f_guidance[0], 0.0 if waits else free)


def test_a_lost_follower_with_a_roster_heads_for_the_leaders_last_known_position():
    # Follower 1 hears nobody; its roster's fix of the leader is 1 km away along +y.
    believed = [[5000.0, 3000.0, 0.0], [0.0, 0.0, 0.0]]
    roster = Roster(2, leader=0, horizon_steps=4)
    roster.leader_position[1] = [0.0, 1000.0, 0.0]
    roster.leader_heard_s[1] = 10.0
    roster.t_s = 20.0
    alone = _table([], [], np.zeros((0, 3)), [])
    ctrl = _variant(2, [0, NO_HOP], roster=roster, rejoin="roster")
    speeds = [_step(ctrl, believed, alone).velocity[1] for _ in range(50)]
    # Towards the fix, and no fading: as fast after 25 s lost as at once.
    assert speeds[0][1] > 1.0 and abs(speeds[0][0]) < 1e-9
    np.testing.assert_allclose(speeds[-1], speeds[0])
    # Without a roster (the paper) it stands still.
    still = _step(_variant(2, [0, NO_HOP]), believed, alone).velocity[1]
    np.testing.assert_allclose(still, 0.0, atol=1e-12)


def test_a_patient_depth_limit_gives_way_one_hop_after_holding_the_leader_still_that_long():
    # wait_depth 5, depth 7: stopped. With 2 s of patience (4 rounds of 0.5 s) the limit becomes 6, and
    # the leader moves on at half guidance; without patience it waits for ever.
    believed, view = _leader_rows(3)
    free = _step(_variant(4, [0, 1, 1, 1]), believed, view).f_guidance[0]
    for patience, after in ((None, 0.0), (2.0, 0.5)):
        ctrl = _variant(4, [0, 1, 1, 1], tail=[7, 1, 1, 1], leader_wait="depth", wait_depth=5,
                        wait_depth_patience_s=patience)
        shares = [float(np.linalg.norm(_step(ctrl, believed, view).f_guidance[0]) / np.linalg.norm(free))
                  for _ in range(6)]
        assert shares[:4] == [0.0] * 4
        assert shares[-1] == pytest.approx(after)
        assert ctrl.wait_depth == (5 if patience is None else 6)
