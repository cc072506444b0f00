"""control.kernels: each compiled twin gives its numpy reference's floats bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from netswarm.config import AttractionLaw
from netswarm.control import adaptive, forces, kernels


def _edges(seed: int, n_robots: int, n_edges: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A random table: owners (sorted, as a view's), believed positions, rows' positions; some rows sit on
    their owner (D = 0) and some within a millimetre (the held repulsion)."""
    rng = np.random.default_rng(seed)
    owner = np.sort(rng.integers(0, n_robots, n_edges))
    believed = rng.normal(0.0, 150.0, (n_robots, 3))
    position = believed[owner] + rng.normal(0.0, 90.0, (n_edges, 3))
    if n_edges >= 4:
        position[0] = believed[owner[0]]
        position[1] = believed[owner[1]] + 1e-4
    return owner, believed, position, rng.uniform(0.0, 1.0, n_edges)


@given(seed=st.integers(0, 2**32 - 1), n_robots=st.integers(1, 40), n_edges=st.integers(0, 300),
       law=st.sampled_from(list(AttractionLaw)), gain=st.sampled_from([None, 0.25, 3.0]))
def test_twins_repeat_the_reference_forces_sums_and_statistics(
        seed: int, n_robots: int, n_edges: int, law: AttractionLaw, gain: float | None) -> None:
    owner, believed, position, _ = _edges(seed, n_robots, n_edges)
    diff = kernels._relative_positions(position, believed, owner)
    assert np.array_equal(diff, kernels.relative_positions_numpy(position, believed, owner))
    dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    ref_a, ref_r = forces.edge_pair_forces(diff, dist, desired_m=80.0, range_m=120.0, repulsion_m3=2e4,
                                           law=law, spring_gain=gain)
    spring = law is not AttractionLaw.PAPER
    f_a, f_r = kernels._edge_forces(diff, dist, 80.0, 2e4, forces.repulsion_floor(80.0, 2e4), spring,
                                    forces.spring_gain_for(80.0, 120.0, gain) if spring else 0.0)
    assert np.array_equal(f_a, ref_a) and np.array_equal(f_r, ref_r)
    assert np.array_equal(kernels._sum_by_owner(owner, f_a, n_robots),
                          forces.sum_by_owner(owner, f_a, n_robots))
    got = kernels._distance_stats(owner, dist, n_robots)
    want = adaptive.neighbour_distance_stats(owner, dist, n_robots)
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(g, w, equal_nan=True)


def test_sums_follow_the_edge_order_not_a_sorted_one() -> None:
    """bincount adds edge by edge: the twin must too, whatever order the owners come in."""
    owner = np.array([2, 0, 2, 1, 0, 2])
    vectors = np.array([[1e16, 1.0, -1.0], [3.0, 1e-16, 2.0], [1.0, -1e16, 0.5],
                        [0.1, 0.2, 0.3], [-3.0, 1.0, 1e16], [-1e16, 1e16, 7.0]])
    assert np.array_equal(kernels._sum_by_owner(owner, vectors, 4), forces.sum_by_owner(owner, vectors, 4))


@pytest.mark.parametrize("size", [0, 1, 50, 5000])
def test_public_functions_agree_with_the_reference_at_any_size(size: int) -> None:
    owner, believed, position, _ = _edges(size, 500, size)
    diff = kernels.relative_positions(position, believed, owner)
    dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    f_a, f_r = kernels.edge_forces(diff, dist, desired_m=80.0, range_m=120.0, repulsion_m3=2e4,
                                   law=AttractionLaw.SPRING)
    ref_a, ref_r = forces.pair_forces(believed[owner], position, desired_m=80.0, range_m=120.0,
                                      repulsion_m3=2e4, law=AttractionLaw.SPRING)
    assert np.array_equal(f_a, ref_a) and np.array_equal(f_r, ref_r)
    assert np.array_equal(kernels.sum_by_owner(owner, f_r, 500), forces.sum_by_owner(owner, f_r, 500))
