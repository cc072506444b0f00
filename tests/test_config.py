"""Tests for netswarm.config: defaults, shipped scenarios, and one-line validation errors."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from netswarm.config import (
    ConstantLatency,
    Scenario,
    ScenarioError,
    UniformLatency,
    load_scenario,
    parse_scenario,
)

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
# Every scenario file; sweep files (scenarios/sweeps, and sweep grids under scenarios/paper) have their own
# schema and tests.
SCENARIO_FILES = sorted(p for p in SCENARIO_DIR.rglob("*.toml")
                        if "sweeps" not in p.parts and not p.name.startswith("sweep_"))


def _error_message(data: dict) -> str:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    return str(info.value)


def _assert_one_line(message: str) -> None:
    assert message
    assert "\n" not in message


# ------------------------------------------------------------------------------------------ defaults
def test_defaults_match_paper_table_v():
    s = Scenario()
    assert s.radio.range_m == 300.0
    assert s.motion.desired_distance_m == 260.0
    assert s.motion.v_max_mps == 20.0
    assert s.path.length_m == 10_000.0
    assert s.radio.hello_period_s == 1.0


def test_empty_mapping_parses_to_the_defaults():
    assert parse_scenario({}) == Scenario()


# ------------------------------------------------------------------------------------ shipped files
def test_scenario_directory_contains_toml_files():
    assert len(SCENARIO_FILES) >= 2


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: str(p.relative_to(SCENARIO_DIR)))
def test_every_shipped_scenario_loads(path: Path):
    scenario = load_scenario(path)
    assert isinstance(scenario, Scenario)
    assert scenario.motion.desired_distance_m <= scenario.radio.range_m


def test_loaded_scenario_reflects_file_contents(tmp_path: Path):
    f = tmp_path / "s.toml"
    f.write_text('name = "x"\nseed = 9\n[swarm]\nn_robots = 7\n[radio]\nrange_m = 400.0\n', encoding="utf-8")
    s = load_scenario(f)
    assert (s.name, s.seed, s.swarm.n_robots, s.radio.range_m) == ("x", 9, 7, 400.0)


# ---------------------------------------------------------------------------------- invalid inputs
def test_desired_distance_above_range_names_motion_desired_distance():
    msg = _error_message({"motion": {"desired_distance_m": 301.0}})
    _assert_one_line(msg)
    assert "motion.desired_distance_m" in msg


def test_desired_distance_equal_to_range_is_accepted():
    s = parse_scenario({"motion": {"desired_distance_m": 300.0}})
    assert s.motion.desired_distance_m == s.radio.range_m


def test_zero_robots_names_swarm_n_robots():
    msg = _error_message({"swarm": {"n_robots": 0}})
    _assert_one_line(msg)
    assert "swarm.n_robots" in msg


def test_polyline_with_one_waypoint_names_path_waypoints():
    msg = _error_message({"path": {"kind": "polyline", "waypoints": [[0.0, 0.0, 0.0]]}})
    _assert_one_line(msg)
    assert "path.waypoints" in msg


def test_polyline_with_repeated_consecutive_waypoint_is_rejected():
    msg = _error_message({"path": {"kind": "polyline", "waypoints": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]}})
    _assert_one_line(msg)
    assert "path.waypoints" in msg


def test_nan_range_in_toml_names_radio_range(tmp_path: Path):
    f = tmp_path / "nan.toml"
    f.write_text("[radio]\nrange_m = nan\n", encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    msg = str(info.value)
    _assert_one_line(msg)
    assert "radio.range_m" in msg


def test_infinite_value_is_rejected():
    msg = _error_message({"motion": {"v_max_mps": float("inf")}})
    _assert_one_line(msg)
    assert "motion.v_max_mps" in msg


def test_negative_hello_period_names_radio_hello_period():
    msg = _error_message({"radio": {"hello_period_s": -1.0}})
    _assert_one_line(msg)
    assert "radio.hello_period_s" in msg


def test_bernoulli_probability_above_one_names_the_loss_field():
    msg = _error_message({"radio": {"loss": [{"kind": "bernoulli", "p": 1.5}]}})
    _assert_one_line(msg)
    assert msg.startswith("radio.loss")
    assert ".p:" in msg


def test_unknown_top_level_key_is_reported_as_unknown_key():
    msg = _error_message({"colour": "blue"})
    _assert_one_line(msg)
    assert "unknown key" in msg
    assert "colour" in msg


def test_unknown_nested_key_is_reported_with_its_table():
    msg = _error_message({"radio": {"rnage_m": 300.0}})
    _assert_one_line(msg)
    assert "unknown key" in msg
    assert "radio.rnage_m" in msg


def test_malformed_toml_raises_one_line_scenario_error(tmp_path: Path):
    f = tmp_path / "broken.toml"
    f.write_text("[radio\nrange_m = 300\n", encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    msg = str(info.value)
    _assert_one_line(msg)
    assert "malformed TOML" in msg
    assert str(f) in msg


def test_missing_file_raises_one_line_scenario_error(tmp_path: Path):
    missing = tmp_path / "does_not_exist.toml"
    with pytest.raises(ScenarioError) as info:
        load_scenario(missing)
    msg = str(info.value)
    _assert_one_line(msg)
    assert "cannot read" in msg
    assert str(missing) in msg


def test_directory_path_raises_scenario_error(tmp_path: Path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path)
    _assert_one_line(str(info.value))


def test_uniform_latency_high_below_low_is_rejected():
    msg = _error_message({"radio": {"latency": {"kind": "uniform", "low_s": 0.2, "high_s": 0.1}}})
    _assert_one_line(msg)
    assert "high_s" in msg
    assert msg.startswith("radio.latency")


def test_uniform_latency_with_equal_bounds_is_accepted():
    s = parse_scenario({"radio": {"latency": {"kind": "uniform", "low_s": 0.1, "high_s": 0.1}}})
    assert s.radio.latency == UniformLatency(low_s=0.1, high_s=0.1)


def test_jitter_not_below_hello_period_is_rejected():
    msg = _error_message({"radio": {"hello_period_s": 1.0, "hello_jitter_s": 1.0}})
    _assert_one_line(msg)
    assert "radio.hello_jitter_s" in msg


def test_two_dimensional_swarm_rejects_nonzero_z():
    msg = _error_message({"path": {"source": [0.0, 0.0, 5.0]}})
    _assert_one_line(msg)
    assert msg.startswith("path")


def test_initial_ratio_outside_bounds_is_rejected():
    msg = _error_message({"adaptive": {"initial_alpha_ratio": 4.0}})
    _assert_one_line(msg)
    assert "adaptive.initial_alpha_ratio" in msg


# ------------------------------------------------------------------------------------- immutability
def test_scenario_attribute_assignment_raises():
    s = Scenario()
    with pytest.raises(ValidationError):
        s.seed = 5  # type: ignore[misc]
    assert s.seed == 0


def test_nested_config_attribute_assignment_raises():
    s = Scenario()
    with pytest.raises(ValidationError):
        s.radio.range_m = 10.0  # type: ignore[misc]
    assert s.radio.range_m == 300.0


# ------------------------------------------------------------------------------------ with_overrides
def test_with_overrides_applies_dotted_key_and_leaves_original_unchanged():
    base = Scenario()
    new = base.with_overrides({"radio.range_m": 350.0, "swarm.n_robots": 5, "seed": 11})
    assert new.radio.range_m == 350.0
    assert new.swarm.n_robots == 5
    assert new.seed == 11
    assert base.radio.range_m == 300.0
    assert base.swarm.n_robots == 20


def test_with_overrides_can_replace_a_discriminated_union():
    new = Scenario().with_overrides({"radio.latency": {"kind": "constant", "delay_s": 0.01}})
    assert new.radio.latency == ConstantLatency(delay_s=0.01)


def test_with_overrides_revalidates_cross_field_rule():
    with pytest.raises(ScenarioError) as info:
        Scenario().with_overrides({"radio.range_m": 100.0})
    msg = str(info.value)
    _assert_one_line(msg)
    assert "motion.desired_distance_m" in msg


def test_with_overrides_revalidates_field_constraint():
    with pytest.raises(ScenarioError) as info:
        Scenario().with_overrides({"swarm.n_robots": 0})
    assert "swarm.n_robots" in str(info.value)


def test_with_overrides_unknown_table_raises_scenario_error():
    with pytest.raises(ScenarioError) as info:
        Scenario().with_overrides({"nosuch.field": 1})
    assert "nosuch.field" in str(info.value)


def test_with_overrides_unknown_leaf_is_unknown_key():
    with pytest.raises(ScenarioError) as info:
        Scenario().with_overrides({"radio.nosuch": 1})
    assert "unknown key" in str(info.value)


def test_sine_amplitude_too_large_for_length_is_rejected_with_field_name():
    from netswarm.config import ScenarioError, parse_scenario

    with pytest.raises(ScenarioError) as err:
        parse_scenario({"path": {"kind": "sine", "length_m": 10000.0, "amplitude_m": 3000.0}})
    assert str(err.value).startswith("path.amplitude_m:")
    assert "\n" not in str(err.value)
