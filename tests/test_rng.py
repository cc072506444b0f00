"""Tests for netswarm.rng: named, seeded, independent streams."""

from __future__ import annotations

import numpy as np
import pytest

from netswarm.rng import Streams


def _draws(seed: int, name: str, index: int | None = None, n: int = 16) -> np.ndarray:
    return Streams(seed).generator(name, index).random(n)


def test_same_seed_and_name_give_identical_draws():
    np.testing.assert_array_equal(_draws(42, "radio.loss"), _draws(42, "radio.loss"))


def test_same_seed_name_and_index_give_identical_draws():
    np.testing.assert_array_equal(_draws(42, "hello.phase", 3), _draws(42, "hello.phase", 3))


def test_different_names_give_different_streams():
    assert not np.array_equal(_draws(42, "radio.loss"), _draws(42, "hello.phase"))


def test_different_seeds_give_different_streams():
    assert not np.array_equal(_draws(1, "radio.loss"), _draws(2, "radio.loss"))


def test_index_distinguishes_per_robot_streams():
    streams = [_draws(7, "deploy", i) for i in range(5)]
    for i in range(5):
        for j in range(i + 1, 5):
            assert not np.array_equal(streams[i], streams[j])


def test_indexed_stream_differs_from_unindexed_stream():
    assert not np.array_equal(_draws(7, "deploy", 0), _draws(7, "deploy"))


def test_stream_does_not_depend_on_creation_order():
    s = Streams(5)
    first = s.generator("a").random(8)
    s.generator("b").random(100)
    again = Streams(5)
    again.generator("b").random(3)
    np.testing.assert_array_equal(first, again.generator("a").random(8))


def test_negative_seed_is_rejected():
    with pytest.raises(ValueError, match="seed"):
        Streams(-1)
