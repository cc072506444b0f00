"""Initial deployments: the lattice and the random draw give a biconnected Rc-graph around the source."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from netswarm.world.deployment import deploy, deploy_lattice, is_biconnected

RD, RC = 260.0, 300.0  # the paper's Rd and Rc (Table V): the lattice's default spacing and the range


@pytest.mark.parametrize("dims", [2, 3])
def test_lattice_at_rd_is_biconnected_for_every_swarm_size_up_to_100(dims: int) -> None:
    source = np.array([0.0, 0.0, 0.0])
    not_biconnected = [n for n in range(1, 101)
                       if not is_biconnected(deploy_lattice(n, dims=dims, source=source, spacing_m=RD), RC)]
    assert not_biconnected == []


@pytest.mark.parametrize("dims", [2, 3])
def test_lattice_robots_are_spacing_apart_around_the_source_in_its_dimensions(dims: int) -> None:
    source = np.array([100.0, -50.0, 20.0])
    pts = deploy_lattice(60, dims=dims, source=source, spacing_m=RD)
    assert pts.shape == (60, 3)
    assert pdist(pts).min() == pytest.approx(RD)
    assert np.allclose(pts[0], source)  # the nearest lattice point is the source itself
    spread = np.ptp(pts, axis=0)
    assert (spread > 0).sum() == dims
    assert np.array_equal(pts, deploy_lattice(60, dims=dims, source=source, spacing_m=RD))


def test_3d_lattice_gives_each_inner_robot_twelve_neighbours_within_range() -> None:
    pts = deploy_lattice(100, dims=3, source=np.zeros(3), spacing_m=RD)
    d = np.linalg.norm(pts - pts[0], axis=1)
    assert int(((d > 0) & (d <= RC)).sum()) == 12  # face-centred cubic: 12 at Rd, the next at 367 m


@pytest.mark.parametrize("dims", [2, 3])
def test_random_deployment_is_biconnected(dims: int) -> None:
    rng = np.random.default_rng(5)
    for n in (3, 10, 30):
        pts = deploy(n, dims=dims, source=np.zeros(3), spacing_m=0.8 * RD, range_m=RC, rng=rng)
        assert is_biconnected(pts, RC)
