"""The candidate-pair index of netswarm.radio.pairs: a Verlet list equal to a fresh search every step."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from netswarm.radio.pairs import PairIndex, PairSet, candidate_pairs
from tests.twins import twins


def _same(a: PairSet, b: PairSet) -> bool:
    fields = ("indptr", "src", "dst", "a", "b", "c")
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in fields) and a.t0_s == b.t0_s


@settings(max_examples=25, deadline=None)
@given(st.integers(65, 400), st.integers(0, 2**32 - 1), st.floats(10.0, 60.0))
def test_property_kept_pair_list_equals_a_fresh_search_every_step(n, seed, speed) -> None:
    """Robots wander for 40 steps (rebuilds included: the skin is small against their speed); the
    index's pairs are candidate_pairs' own at every step, bit for bit."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-1500.0, 1500.0, (n, 3)) * np.array([1.0, 1.0, 0.2])
    index = PairIndex(radius_m=320.0, skin_m=75.0)
    for k in range(40):
        vel = rng.normal(0.0, speed, (n, 3))
        assert _same(index.pairs(pos, vel, 0.5 * k), candidate_pairs(pos, vel, 0.5 * k, 320.0))
        pos = pos + 0.5 * vel
    assert index.rebuilds > 1


def test_pair_list_is_rebuilt_only_once_some_robot_has_moved_half_the_skin() -> None:
    rng = np.random.default_rng(3)
    pos = rng.uniform(-1000.0, 1000.0, (100, 3))
    vel = np.zeros((100, 3))
    index = PairIndex(radius_m=320.0, skin_m=80.0)
    index.pairs(pos, vel, 0.0)
    moved = pos.copy()
    moved[7, 0] += 39.9
    index.pairs(moved, vel, 0.5)
    assert index.rebuilds == 1
    moved[7, 0] += 0.2
    index.pairs(moved, vel, 1.0)
    assert index.rebuilds == 2


@settings(max_examples=15, deadline=None)
@given(st.integers(65, 300), st.integers(0, 2**32 - 1))
def test_property_compiled_twins_give_the_numpy_pair_sets(n, seed) -> None:
    """The index's gathers and selection as compiled twins (netswarm.compiled): the same pairs and the same
    coefficients as numpy's, step after step."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-1500.0, 1500.0, (n, 3))
    with_twins, reference = PairIndex(radius_m=320.0, skin_m=75.0), PairIndex(radius_m=320.0, skin_m=75.0)
    for k in range(5):
        vel = rng.normal(0.0, 30.0, (n, 3))
        with twins(True):
            got = with_twins.pairs(pos, vel, 0.5 * k)
        with twins(False):
            want = reference.pairs(pos, vel, 0.5 * k)
        assert _same(got, want)
        pos = pos + 0.5 * vel
