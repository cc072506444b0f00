"""The temporary-leader election of netswarm.protocol.election (paper Algorithm 4.3) over a lossy network.

Each test drives ``step_election`` round by round on a fixed graph: a robot's table holds what its
neighbours advertised the round before (optionally losing rows), as the HELLO tables would.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from netswarm.protocol.election import NO_LEADER, ElectionState, step_election
from netswarm.radio.packets import NO_HOP

PERIOD_S = 0.5
LEASE_S = 3.0


class Net:
    """A static graph of robots exchanging their advertised election state once per round."""

    def __init__(self, graph: nx.Graph, loss: float = 0.0, seed: int = 0) -> None:
        self.n = graph.number_of_nodes()
        edges = [(a, b) for a, b in graph.edges] + [(b, a) for a, b in graph.edges]
        self.owner = np.array([a for a, _ in edges], dtype=np.int64)
        self.nbr = np.array([b for _, b in edges], dtype=np.int64)
        self.state = ElectionState.empty(self.n)
        self.loss = loss
        self.rng = np.random.default_rng(seed)
        self.t = 0.0
        self.alive = np.ones(self.n, dtype=bool)
        # The last row each robot heard from each neighbour (a table entry, refreshed when not lost).
        self.rows_leader = np.full(self.owner.shape[0], NO_LEADER, dtype=np.int64)
        self.rows_epoch = np.zeros(self.owner.shape[0], dtype=np.int64)
        self.rows_hop = np.full(self.owner.shape[0], NO_HOP, dtype=np.int64)
        self.rows_beat = np.full(self.owner.shape[0], -1, dtype=np.int64)
        self.cut: set[tuple[int, int]] = set()

    def step(self, detects: set[int] = frozenset(), bypassed: set[int] = frozenset()):
        leader, epoch, beat = self.state.advertised()
        heard = self.rng.random(self.owner.shape[0]) >= self.loss
        heard &= self.alive[self.nbr]
        pairs = zip(self.owner.tolist(), self.nbr.tolist(), strict=True)
        heard &= np.array([(a, b) not in self.cut for a, b in pairs])
        self.rows_leader[heard] = leader[self.nbr[heard]]
        self.rows_epoch[heard] = epoch[self.nbr[heard]]
        self.rows_hop[heard] = self.state.hop[self.nbr[heard]]
        self.rows_beat[heard] = beat[self.nbr[heard]]
        det = np.zeros(self.n, dtype=bool)
        det[list(detects)] = True
        byp = np.zeros(self.n, dtype=bool)
        byp[list(bypassed)] = True
        out = step_election(self.state, owner=self.owner, nb_claim_leader=self.rows_leader,
                            nb_claim_epoch=self.rows_epoch, nb_beat=self.rows_beat, nb_hop=self.rows_hop,
                            detects=det,
                            bypassed=byp, alive=self.alive, now_s=self.t, lease_s=LEASE_S,
                            max_index=self.n - 1)
        self.t += PERIOD_S
        return out

    def followed(self) -> set[int]:
        return set(self.state.leader[self.alive & (self.state.epoch > 0)].tolist())


def test_a_single_claim_floods_the_swarm_and_hops_are_graph_distances() -> None:
    g = nx.path_graph(6)
    net = Net(g)
    out = net.step(detects={2})
    assert out.claimed.tolist() == [2]
    for _ in range(5):
        net.step()
    assert (net.state.leader == 2).all()
    assert net.state.hop.tolist() == [2, 1, 0, 1, 2, 3]
    assert net.state.is_leader().tolist() == [False, False, True, False, False, False]


def test_a_robot_that_has_heard_a_claim_does_not_claim() -> None:
    net = Net(nx.path_graph(4))
    net.step(detects={0})
    net.step()  # robot 1 now holds robot 0's claim
    out = net.step(detects={1})
    assert out.claimed.shape[0] == 0
    assert net.state.leader[1] == 0


def test_simultaneous_claims_resolve_to_the_largest_id() -> None:
    net = Net(nx.convert_node_labels_to_integers(nx.grid_2d_graph(4, 4)))
    out = net.step(detects={0, 5, 9})
    assert sorted(out.claimed.tolist()) == [0, 5, 9]
    yielded: set[int] = set()
    for _ in range(10):
        yielded |= set(net.step().yielded.tolist())
    assert (net.state.leader == 9).all()
    assert yielded == {0, 5}
    assert np.flatnonzero(net.state.is_leader()).tolist() == [9]


def test_release_returns_everyone_to_leaderless_and_old_claims_never_restart_it() -> None:
    net = Net(nx.path_graph(5))
    net.step(detects={4})
    for _ in range(6):
        net.step()
    assert (net.state.leader == 4).all()
    out = net.step(bypassed={4})
    assert 4 in out.released.tolist()
    for _ in range(6):
        net.step()
    assert (net.state.epoch == 0).all()
    assert (net.state.leader == NO_LEADER).all()
    assert (net.state.done == 1).all()
    assert (net.state.hop == NO_HOP).all()
    # A stale row still carrying the finished claim changes nothing.
    net.rows_epoch[:] = 1
    net.rows_leader[:] = 4
    net.step()
    assert (net.state.epoch == 0).all()
    # A new obstacle starts a new election, with a newer epoch.
    net.step(detects={0})
    assert net.state.epoch[0] == 2 and net.state.leader[0] == 0


def test_followers_give_up_an_election_nobody_advertises_after_the_lease() -> None:
    net = Net(nx.path_graph(4))
    net.step(detects={0})
    for _ in range(5):
        net.step()
    assert (net.state.leader == 0).all()
    net.alive[0] = False  # the temporary leader fails; tables keep its last rows, but no longer refresh
    t_fail = net.t
    left: dict[int, float] = {}
    expired: set[int] = set()
    for _ in range(40):
        out = net.step()
        expired |= set(out.expired.tolist())
        for r in [*out.expired.tolist(), *out.released.tolist()]:
            left.setdefault(r, net.t)
    # Followers relaying the claim to each other cannot keep it alive: each gives it up by the lease.
    assert set(left) == {1, 2, 3} == expired
    assert max(left.values()) - t_fail <= LEASE_S + 4 * PERIOD_S
    assert (net.state.epoch[1:] == 0).all()


def test_a_follower_that_timed_out_rejoins_when_the_heartbeat_resumes() -> None:
    net = Net(nx.path_graph(3))
    net.step(detects={0})
    for _ in range(4):
        net.step()
    net.cut = {(1, 0), (2, 1)}  # robot 1 stops hearing the leader, robot 2 stops hearing robot 1
    while net.state.epoch[2] != 0:
        net.step()
    assert net.state.leader[0] == 0  # the leader was never told: giving up is not a release
    net.cut = set()
    for _ in range(4):
        net.step()
    assert (net.state.leader == 0).all()


@settings(max_examples=25, deadline=None)
@given(st.integers(min_value=0, max_value=10_000), st.floats(min_value=0.0, max_value=0.4))
def test_property_lossy_claims_converge_to_one_leader_the_largest_claimant(seed: int, loss: float) -> None:
    g = nx.connected_watts_strogatz_graph(14, 4, 0.3, seed=seed)
    rng = np.random.default_rng(seed)
    claimants = set(rng.choice(14, size=3, replace=False).tolist())
    net = Net(g, loss=loss, seed=seed)
    net.step(detects=claimants)
    for _ in range(80):
        net.step()
    assert net.followed() == {max(claimants)}
    assert (net.state.epoch == 1).all()
    dist = nx.single_source_shortest_path_length(g, max(claimants))
    assert net.state.hop.tolist() == [dist[i] for i in range(14)]


def test_a_lost_claim_splits_the_swarm_no_longer_than_the_lease() -> None:
    # Two halves joined by one link that loses everything while both sides claim: two leaders.
    g = nx.barbell_graph(5, 0)  # robots 0-4 and 5-9, bridge 4-5
    net = Net(g)
    net.cut = {(4, 5), (5, 4)}
    net.step(detects={1, 8})
    for _ in range(4):
        net.step()
    assert net.followed() == {1, 8}
    net.cut = set()  # the link comes back: the larger id must win quickly
    rounds_split = 0
    while len(net.followed()) > 1:
        net.step()
        rounds_split += 1
        assert rounds_split * PERIOD_S <= LEASE_S, "two leaders outlived the protocol's timeout"
    assert net.followed() == {8}
