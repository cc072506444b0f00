"""Random deployment around the source, accepted only when the network is biconnected.

Paper §IV-B: "Swarm robots are randomly deployed around the source and are initialized as a biconnected
network by using the algorithm in [27]" — an algorithm the paper does not print. netswarm's method
(docs/paper-notes.md, "initialisation"):

1. draw N positions uniformly in a disc (2-D) or ball (3-D) around S whose radius gives one robot per
   ``spacing^2`` (per ``spacing^3`` in 3-D) on average, spacing defaulting to 0.8 Rd;
2. accept the draw if the true Rc-graph is biconnected (``networkx.is_biconnected``; for N <= 2, if it
   is connected); otherwise redraw, shrinking the spacing by 5 % after every 20 rejections;
3. the simulator then runs a topology-force-only phase (no guidance) until the graph is biconnected and the
   swarm has settled, and only then starts the travel clock.

``deployment = "lattice"`` skips the draws: the N points of a triangular (2-D) or face-centred cubic
(3-D) lattice nearest S, at Rd by default, biconnected for every N (:func:`deploy_lattice`).
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

__all__ = ["deploy", "deploy_lattice", "deployment_radius_m", "is_biconnected", "rc_graph"]

# A random deployment that keeps failing to be biconnected is packed tighter: by 5 % after every 20
# rejected draws (the module docstring's rule).
SHRINK_EVERY = 20
SHRINK_FACTOR = 0.95

FloatArray = NDArray[np.float64]


def rc_graph(positions: FloatArray, range_m: float) -> nx.Graph:
    g = nx.Graph()
    g.add_nodes_from(range(positions.shape[0]))
    if positions.shape[0] > 1:
        g.add_edges_from(cKDTree(positions).query_pairs(range_m, output_type="ndarray").tolist())
    return g


def is_biconnected(positions: FloatArray, range_m: float) -> bool:
    """Biconnected Rc-graph; for one or two robots, simply connected."""
    n = positions.shape[0]
    g = rc_graph(positions, range_m)
    if n <= 2:
        return bool(nx.is_connected(g))
    return bool(nx.is_biconnected(g))


def _sample(n: int, dims: int, radius: float, rng: np.random.Generator) -> FloatArray:
    pts = np.zeros((n, 3))
    direction = rng.normal(size=(n, dims))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    r = radius * rng.random(n) ** (1.0 / dims)
    pts[:, :dims] = direction * r[:, None]
    return pts


def deployment_radius_m(n: int, dims: int, spacing_m: float) -> float:
    """Radius of the disc (2-D) or ball (3-D) holding ``n`` robots at one per ``spacing_m``^dims."""
    return float(spacing_m * (np.sqrt(n / np.pi) if dims == 2 else np.cbrt(3.0 * n / (4.0 * np.pi))))


def deploy(n: int, *, dims: int, source: FloatArray, spacing_m: float, range_m: float,
           rng: np.random.Generator, max_draws: int = 2_000) -> FloatArray:
    """N positions around ``source`` forming a biconnected Rc-graph."""
    spacing = spacing_m
    for draw in range(max_draws):
        radius = deployment_radius_m(n, dims, spacing)
        pts = source + _sample(n, dims, radius, rng)
        if is_biconnected(pts, range_m):
            return pts
        if draw % SHRINK_EVERY == SHRINK_EVERY - 1:
            spacing *= SHRINK_FACTOR
    raise RuntimeError(f"swarm.n_robots: no biconnected deployment of {n} robots in {max_draws} draws")


def deploy_lattice(n: int, *, dims: int, source: FloatArray, spacing_m: float) -> FloatArray:
    """The N lattice points nearest ``source`` at nearest-neighbour distance ``spacing_m``.

    2-D: the triangular lattice. 3-D: the face-centred cubic lattice (every robot has 12 neighbours at
    ``spacing_m`` and none nearer; the next shell is at sqrt(2) spacing). A cubic lattice would not do:
    at spacing Rd its face diagonals (sqrt(2) Rd = 367 m) exceed Rc = 300 m, so each robot keeps only
    its 6 axis neighbours and the N nearest points form a graph with cut vertices for most N (46 of
    N = 3-100). With ``spacing_m`` <= Rc both lattices are biconnected at every N >= 3 (tested up to
    N = 100); above Rc no two robots hear each other.
    """
    if dims == 2:
        k = int(np.ceil(np.sqrt(n))) + 2
        r = np.arange(-k, k + 1, dtype=float)
        i, j = np.meshgrid(r, r, indexing="ij")
        pts = np.zeros((i.size, 3))
        pts[:, 0] = (i + 0.5 * j).ravel() * spacing_m
        pts[:, 1] = (j * np.sqrt(3.0) / 2.0).ravel() * spacing_m
    else:
        # FCC: the integer points with an even coordinate sum, at cube side sqrt(2) spacing. The box
        # half-width, (cbrt(N) + 2) / sqrt(2) spacings, exceeds the radius of the N-point ball
        # (about 0.55 cbrt(N) spacings at the FCC density sqrt(2) / spacing^3).
        k = int(np.ceil(np.cbrt(n))) + 2
        r = np.arange(-k, k + 1, dtype=float)
        i, j, k3 = np.meshgrid(r, r, r, indexing="ij")
        cube = np.stack((i.ravel(), j.ravel(), k3.ravel()), axis=1)
        pts = cube[cube.sum(axis=1) % 2 == 0] * (spacing_m / np.sqrt(2.0))
    d = np.linalg.norm(pts, axis=1)
    # Sort by distance, ties broken by coordinates, so the chosen set is deterministic.
    order = np.lexsort((pts[:, 2], pts[:, 1], pts[:, 0], np.round(d, 6)))
    return source + pts[order[:n]]
