"""Tests for netswarm.control.adaptive: Table II's four rules, clamping, and the weight split."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from netswarm.config import AdaptiveConfig
from netswarm.control.adaptive import neighbour_distance_stats, update_ratios, weights_from_ratio

RD = 260.0
RC = 300.0
# Th1=Th2=10, Th3=15, Th4=Th5=30, Delta1=Delta2=0.02 (defaults); ratios in [0.5, 1.5] (the original
# profile's bound, narrower than the default 3.0, so that clamping is reached in a few steps).
CFG = AdaptiveConfig(ratio_max=1.5)
NAN = float("nan")


def _update(avr, sd, alpha=1.0, beta=1.0, cfg=CFG):
    avr = np.atleast_1d(np.asarray(avr, dtype=float))
    sd = np.atleast_1d(np.asarray(sd, dtype=float))
    a = np.full(avr.shape, alpha, dtype=float)
    b = np.full(avr.shape, beta, dtype=float)
    return update_ratios(avr, sd, a, b, cfg, RD, RC)


def test_default_thresholds_are_those_the_tests_assume():
    assert (CFG.th1_m, CFG.th2_m, CFG.th3_m, CFG.th4_m, CFG.th5_m) == (10.0, 10.0, 15.0, 30.0, 30.0)
    assert (CFG.delta1, CFG.delta2, CFG.ratio_min, CFG.ratio_max) == (0.02, 0.02, 0.5, 1.5)


# ---------------------------------------------------------------------------------------- the rules
def test_neutral_case_changes_no_ratio():
    # Avr = Rd (no alpha rule), SD between Th3 and Th5 (no beta rule)
    a, b = _update(RD, 20.0)
    np.testing.assert_array_equal(a, [1.0])
    np.testing.assert_array_equal(b, [1.0])


def test_rule1_neighbours_too_far_raises_alpha_only():
    a, b = _update(RD + 15.0, 20.0)  # Avr - Rd = 15 > Th1
    np.testing.assert_allclose(a, [1.0 + CFG.delta1])
    np.testing.assert_array_equal(b, [1.0])


def test_rule1_does_not_fire_at_or_below_th1():
    a, _ = _update([RD + 5.0, RD + CFG.th1_m], [20.0, 20.0])
    np.testing.assert_array_equal(a, [1.0, 1.0])


def test_rule2_neighbours_too_close_lowers_alpha_only():
    a, b = _update(RD - 15.0, 20.0)  # Rd - Avr = 15 > Th2
    np.testing.assert_allclose(a, [1.0 - CFG.delta1])
    np.testing.assert_array_equal(b, [1.0])


def test_rule2_does_not_fire_at_or_below_th2():
    a, _ = _update([RD - 5.0, RD - CFG.th2_m], [20.0, 20.0])
    np.testing.assert_array_equal(a, [1.0, 1.0])


def test_rule3_stable_and_strongly_connected_raises_beta_only():
    a, b = _update(RD, 10.0)  # SD = 10 <= Th3 and Rc - Avr = 40 > Th4
    np.testing.assert_allclose(b, [1.0 + CFG.delta2])
    np.testing.assert_array_equal(a, [1.0])


def test_rule3_fires_with_sd_equal_to_th3():
    _, b = _update(RD, CFG.th3_m)
    np.testing.assert_allclose(b, [1.0 + CFG.delta2])


def test_rule3_needs_sd_at_most_th3():
    _, b = _update(RD, CFG.th3_m + 1.0)  # 16: neither stable nor distorted
    np.testing.assert_array_equal(b, [1.0])


RANGE_CFG = AdaptiveConfig(stable_rule="range")


def test_rule3_range_reading_needs_rc_minus_avr_above_th4():
    # Avr = 270: Rc - Avr = 30, not > Th4; Avr - Rd = 10, not > Th1 so alpha is quiet too
    a, b = _update(RC - CFG.th4_m, 5.0, cfg=RANGE_CFG)
    np.testing.assert_array_equal(b, [1.0])
    np.testing.assert_array_equal(a, [1.0])


def test_rule3_desired_reading_holds_within_th4_of_rd_on_either_side():
    # |Avr - Rd| <= Th4: 230 and 290 both count as "maintaining the desired distance"
    _, b = _update([RD - CFG.th4_m, RD + CFG.th4_m], 5.0)
    np.testing.assert_allclose(b, [1.0 + CFG.delta2] * 2)


def test_rule3_desired_reading_does_not_fire_beyond_th4_of_rd():
    # Avr = 225 (35 below Rd): the range reading would fire (Rc - Avr = 75 > Th4), the desired one not
    _, b = _update(RD - CFG.th4_m - 5.0, 5.0)
    np.testing.assert_array_equal(b, [1.0])
    _, b = _update(RD - CFG.th4_m - 5.0, 5.0, cfg=RANGE_CFG)
    np.testing.assert_allclose(b, [1.0 + CFG.delta2])


def test_rule3_and_rule1_can_fire_together_only_if_both_conditions_hold():
    # Avr = 268: alpha quiet (8 <= Th1); Rc - Avr = 32 > Th4 -> beta up
    a, b = _update(268.0, 5.0)
    np.testing.assert_array_equal(a, [1.0])
    np.testing.assert_allclose(b, [1.0 + CFG.delta2])
    # Avr = 275: alpha up (15 > Th1); Rc - Avr = 25 -> beta quiet (range reading)
    a, b = _update(275.0, 5.0, cfg=RANGE_CFG)
    np.testing.assert_allclose(a, [1.0 + CFG.delta1])
    np.testing.assert_array_equal(b, [1.0])


def test_rule4_distorted_topology_lowers_beta_only():
    a, b = _update(RD, 35.0)  # SD > Th5
    np.testing.assert_allclose(b, [1.0 - CFG.delta2])
    np.testing.assert_array_equal(a, [1.0])


def test_rule4_does_not_fire_at_th5():
    _, b = _update(RD, CFG.th5_m)
    np.testing.assert_array_equal(b, [1.0])


def test_rules_apply_independently_per_robot():
    avr = [RD + 15.0, RD - 15.0, RD, RD, RD]
    sd = [20.0, 20.0, 10.0, 35.0, 20.0]
    a, b = _update(avr, sd)
    np.testing.assert_allclose(a, [1.02, 0.98, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(b, [1.0, 1.0, 1.02, 0.98, 1.0])


# ------------------------------------------------------------------------------------------ clamping
def test_ratios_are_clamped_to_ratio_max():
    a, b = _update(RD + 50.0, 0.0, alpha=1.5, beta=1.5)  # rule 1 fires; rule 3 fails (Rc-Avr=-10)
    np.testing.assert_allclose(a, [1.5])
    a, b = _update(RD, 0.0, alpha=1.5, beta=1.49)  # rule 3 fires
    np.testing.assert_allclose(b, [1.5])


def test_ratios_are_clamped_to_ratio_min():
    a, b = _update(RD - 50.0, 100.0, alpha=0.5, beta=0.51)  # rules 2 and 4 fire
    np.testing.assert_allclose(a, [0.5])
    np.testing.assert_allclose(b, [0.5])


def test_clamping_uses_configured_bounds():
    cfg = AdaptiveConfig(ratio_min=0.9, ratio_max=1.01)
    a, b = _update(RD + 50.0, 0.0, cfg=cfg)
    np.testing.assert_allclose(a, [1.01])
    a, b = _update(RD - 50.0, 100.0, alpha=0.91, beta=0.91, cfg=cfg)
    np.testing.assert_allclose(a, [0.9])
    np.testing.assert_allclose(b, [0.9])


# --------------------------------------------------------------------------- undefined statistics
def test_robot_without_neighbours_keeps_its_ratios():
    a, b = _update(NAN, NAN, alpha=1.3, beta=0.7)
    np.testing.assert_allclose(a, [1.3])
    np.testing.assert_allclose(b, [0.7])


def test_single_neighbour_never_raises_beta():
    # one perfect link: Avr = Rd, SD undefined -> rule 3 must not fire
    a, b = _update(RD, NAN)
    np.testing.assert_array_equal(b, [1.0])
    np.testing.assert_array_equal(a, [1.0])


def test_single_neighbour_still_drives_alpha_rules():
    a, b = _update([RD + 20.0, RD - 20.0], [NAN, NAN])
    np.testing.assert_allclose(a, [1.02, 0.98])
    np.testing.assert_array_equal(b, [1.0, 1.0])


def test_stats_give_mean_and_sample_sd_per_robot():
    owner = np.array([0, 0, 1, 3, 3, 3])
    dist = np.array([250.0, 270.0, 200.0, 10.0, 20.0, 30.0])
    mean, sd, count = neighbour_distance_stats(owner, dist, 4)
    np.testing.assert_array_equal(count, [2, 1, 0, 3])
    np.testing.assert_allclose(mean[[0, 1, 3]], [260.0, 200.0, 20.0])
    assert math.isnan(mean[2])
    np.testing.assert_allclose(sd[[0, 3]], [math.sqrt(200.0), 10.0])
    assert math.isnan(sd[1])
    assert math.isnan(sd[2])


def test_stats_of_single_neighbour_feed_update_without_raising_beta():
    owner = np.array([0])
    dist = np.array([RD])
    mean, sd, _ = neighbour_distance_stats(owner, dist, 2)
    a, b = update_ratios(mean, sd, np.ones(2), np.ones(2), CFG, RD, RC)
    np.testing.assert_array_equal(a, [1.0, 1.0])
    np.testing.assert_array_equal(b, [1.0, 1.0])


# ---------------------------------------------------------------------------------------- weights
def test_weights_from_ratio_hand_values():
    w1, w2 = weights_from_ratio(np.array([1.0, 3.0, 0.5]))
    np.testing.assert_allclose(w1, [0.5, 0.75, 1.0 / 3.0])
    np.testing.assert_allclose(w2, [0.5, 0.25, 2.0 / 3.0])


@given(st.lists(st.floats(min_value=1e-3, max_value=1e3), min_size=1, max_size=20))
def test_weights_sum_to_one_and_have_the_ratio(ratios):
    r = np.array(ratios)
    w1, w2 = weights_from_ratio(r)
    np.testing.assert_allclose(w1 + w2, 1.0, rtol=1e-12)
    np.testing.assert_allclose(w1 / w2, r, rtol=1e-9)
    assert ((w1 > 0) & (w2 > 0)).all()


@pytest.mark.parametrize("ratio", [0.5, 1.0, 1.5])
def test_weights_for_config_bounds_are_positive(ratio):
    w1, w2 = weights_from_ratio(np.array([ratio]))
    assert 0.0 < w1[0] < 1.0 and 0.0 < w2[0] < 1.0
