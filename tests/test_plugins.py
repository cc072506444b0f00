"""netswarm.plugins: kinds named in a scenario resolve through registries, built-in and plug-in alike."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any, ClassVar, Literal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netswarm.config import BernoulliLoss, ScenarioError, parse_scenario
from netswarm.experiments.sweep import expand, key_identity, parse_sweep
from netswarm.plugins import LATENCY_MODELS, LOSS_MODELS, Plugin, PluginError, Registry
from netswarm.radio.loss import LossContext
from netswarm.schema import PluginConfig, Probability
from netswarm.sim import run


class DropNear(PluginConfig):
    """A test loss model: loses every reception closer than ``within_m`` with probability ``p``."""

    kind: Literal["drop_near"] = "drop_near"
    within_m: float = 100.0
    p: Probability = 1.0


class DropNearModel:
    name = "drop_near"
    uses_distance = True

    def __init__(self, cfg: DropNear, ctx: LossContext) -> None:
        self.cfg, self.rng = cfg, ctx.rng

    def keep(self, sender: int, receivers: Any, distance_m: Any) -> Any:
        lose = (distance_m < self.cfg.within_m) & (self.rng.random(receivers.shape[0]) < self.cfg.p)
        return ~lose


@pytest.fixture
def drop_near() -> Iterator[None]:
    LOSS_MODELS.register(Plugin(DropNear, DropNearModel))
    yield
    LOSS_MODELS._plugins.pop("drop_near")


def _tiny(loss: list[dict[str, Any]]) -> dict[str, Any]:
    return {"name": "p", "seed": 2, "swarm": {"n_robots": 4}, "path": {"length_m": 800.0},
            "radio": {"loss": loss}}


def test_builtins_are_registered_like_plugins() -> None:
    assert LOSS_MODELS.kinds() == ["bernoulli", "distance", "gilbert_elliott", "none"]
    assert LATENCY_MODELS.kinds() == ["constant", "exponential", "uniform"]
    assert LOSS_MODELS.get("bernoulli").config is BernoulliLoss
    assert LOSS_MODELS.get("bernoulli").origin == "netswarm"


def test_a_registered_loss_model_is_nameable_validated_and_run(drop_near: None) -> None:
    sc = parse_scenario(_tiny([{"kind": "drop_near", "within_m": 1000.0}]))
    assert isinstance(sc.radio.loss[0], DropNear)
    # Its parameters are part of the scenario as dumped: run keys and logs carry them.
    dumped = sc.model_dump(mode="json")["radio"]["loss"]
    assert dumped == [{"kind": "drop_near", "within_m": 1000.0, "p": 1.0}]
    # Every robot is within 1 km of every other: nothing gets through, nobody ever hears anybody.
    r = run(sc)
    assert r.counters.sent > 0 and r.counters.delivered == 0 and r.counters.lost_channel > 0


def test_a_plugins_own_parameters_get_the_one_line_errors(drop_near: None) -> None:
    with pytest.raises(ScenarioError, match=r"^radio\.loss\.0\.drop_near\.p: Input should be less than or "
                                            r"equal to 1$"):
        parse_scenario(_tiny([{"kind": "drop_near", "p": 2.0}]))
    with pytest.raises(ScenarioError, match=r"^radio\.loss\.0\.drop_near\.radius_m: unknown key$"):
        parse_scenario(_tiny([{"kind": "drop_near", "radius_m": 2.0}]))


def test_a_loss_plugin_that_draws_per_packet_is_refused_with_airtime_naming_itself(drop_near: None) -> None:
    # Collisions are decided a period at a time: a model without keep_many cannot take part, and the run
    # says so in one line rather than dropping the physical layer.
    sc = parse_scenario({**_tiny([{"kind": "drop_near"}]), "radio": {"loss": [{"kind": "drop_near"}],
                                                                     "phy": {"kind": "protocol"}}})
    with pytest.raises(ScenarioError) as err:
        run(sc)
    message = str(err.value)
    assert message.startswith("radio.phy.kind: 'protocol' needs the batched medium")
    assert "drop_near" in message and "keep_many" in message and "\n" not in message


def test_an_unknown_kind_is_one_line_naming_the_known_ones() -> None:
    with pytest.raises(ScenarioError) as err:
        parse_scenario(_tiny([{"kind": "shadowing"}]))
    assert str(err.value) == ("radio.loss.0.kind: unknown loss model 'shadowing' (known: bernoulli, "
                              "distance, gilbert_elliott, none; a plug-in adds one through the "
                              "'netswarm.loss' entry-point group)")
    with pytest.raises(ScenarioError, match=r"^radio\.latency\.kind: unknown latency model 'gamma'"):
        parse_scenario({"radio": {"latency": {"kind": "gamma"}}})


def test_a_plugin_kind_in_a_sweep_is_a_value_with_its_own_key(drop_near: None) -> None:
    sweep = parse_sweep({"name": "pl", "scenario": _tiny([]), "seeds": 1,
                         "grid": {"radio.loss": [[{"kind": "drop_near", "p": 0.5}],
                                                 [{"kind": "drop_near", "p": 0.6}]]}})
    a, b = expand(sweep)
    assert a.key != b.key and a.scenario["radio"]["loss"][0]["p"] == 0.5


def test_a_taken_kind_is_refused_unless_replaced(drop_near: None) -> None:
    class Other(PluginConfig):
        kind: Literal["drop_near"] = "drop_near"

    with pytest.raises(PluginError, match="the loss model kind 'drop_near' is taken"):
        LOSS_MODELS.register(Plugin(Other, DropNearModel))


def test_a_config_without_a_kind_default_is_refused() -> None:
    class NoKind(PluginConfig):
        x: float = 1.0

    with pytest.raises(PluginError, match="needs a 'kind' field with a string default"):
        LOSS_MODELS.register(Plugin(NoKind, DropNearModel))


class _FakeDist:
    name, version = "acme-models", "1.2.3"


class _FakeEntryPoint:
    def __init__(self, name: str, obj: Any) -> None:
        self.name, self.value, self._obj, self.dist = name, f"acme:{name}", obj, _FakeDist()

    def load(self) -> Any:
        if isinstance(self._obj, Exception):
            raise self._obj
        return self._obj


def test_entry_points_of_the_group_are_loaded_once_with_their_distribution(
        monkeypatch: pytest.MonkeyPatch) -> None:
    reg: Registry[Any] = Registry("netswarm.test", "test model", "netswarm.radio.packets")
    calls: list[str] = []

    def fake(group: str) -> list[_FakeEntryPoint]:
        calls.append(group)
        return [_FakeEntryPoint("drop_near", Plugin(DropNear, DropNearModel))]

    monkeypatch.setattr("netswarm.plugins.entry_points", fake)
    assert reg.kinds() == ["drop_near"] and reg.get("drop_near").origin == "acme-models 1.2.3"
    reg.get("drop_near")
    assert calls == ["netswarm.test"]


@pytest.mark.parametrize(("obj", "message"), [
    (ImportError("no module named acme"),
     "cannot load plug-in 'x' (acme:x): ImportError: no module named acme"),
    (object(), "entry point 'x' (acme:x) is not a netswarm.plugins.Plugin"),
    (Plugin(DropNear, DropNearModel), "entry point 'x' names kind 'drop_near'"),
])
def test_a_broken_entry_point_is_a_one_line_error(monkeypatch: pytest.MonkeyPatch, obj: Any,
                                                  message: str) -> None:
    reg: Registry[Any] = Registry("netswarm.test", "test model", "netswarm.radio.packets")
    monkeypatch.setattr("netswarm.plugins.entry_points", lambda group: [_FakeEntryPoint("x", obj)])
    with pytest.raises(PluginError) as err:
        reg.kinds()
    assert str(err.value) == f"netswarm.test: {message}"


def test_loss_context_gives_each_model_its_own_stream(drop_near: None) -> None:
    from netswarm.radio.loss import build_loss_chain

    rngs = {f"radio.loss.{i}": np.random.default_rng(i) for i in range(2)}
    chain = build_loss_chain((BernoulliLoss(p=0.1), DropNear(p=0.5)), n_robots=3, range_m=100.0,
                             rng_for=rngs)
    assert [type(m).__name__ for m in chain.models] == ["BernoulliLossModel", "DropNearModel"]
    assert chain.models[1].rng is rngs["radio.loss.1"]


# --------------------------------------------------------------------------------------------- controllers
class Beeline(PluginConfig):
    """A test controller: every travelling robot flies straight at T at ``speed_mps``; no topology."""

    kind: Literal["beeline"] = "beeline"
    speed_mps: float = 10.0


class BeelineController:
    def __init__(self, cfg: Beeline, ctx: Any) -> None:
        n = ctx.scenario.swarm.n_robots
        self.cfg, self.target = cfg, ctx.path.destination
        self.arrived = np.zeros(n, dtype=bool)
        self.next_waypoint = np.zeros(n, dtype=np.int64)
        self.alpha_ratio = np.ones(n)
        self.beta_ratio = np.ones(n)

    def step(self, believed: Any, view: Any, *, travelling: Any, active: Any) -> Any:
        from netswarm.control.motion import ControlOutput

        travelling = np.broadcast_to(travelling, self.arrived.shape)
        off = self.target - believed
        dist = np.linalg.norm(off, axis=1)
        newly = np.flatnonzero(active & travelling & ~self.arrived & (dist < 30.0))
        self.arrived[newly] = True
        vel = np.where((dist > 0)[:, None], off / np.maximum(dist, 1e-9)[:, None], 0.0) * self.cfg.speed_mps
        vel[~travelling | self.arrived | ~active] = 0.0
        zero = np.zeros_like(vel)
        return ControlOutput(vel, vel.copy(), zero, vel.copy(), newly)


@pytest.fixture
def beeline() -> Iterator[None]:
    from netswarm.plugins import CONTROLLERS

    CONTROLLERS.register(Plugin(Beeline, BeelineController))
    yield
    CONTROLLERS._plugins.pop("beeline")


def test_a_registered_controller_steers_the_run(beeline: None) -> None:
    sc = parse_scenario({**_tiny([]), "motion": {"controller": {"kind": "beeline", "speed_mps": 8.0}}})
    r = run(sc)
    # Straight at 8 m/s from a deployment around S: about 100 s for 800 m less the 30 m arrival radius
    # (robots deployed ahead of S arrive sooner); the paper's controller takes its own time.
    assert r.metrics.arrived_fraction == 1.0
    assert 80.0 < r.metrics.travel_time_s < 105.0
    paper = run(parse_scenario(_tiny([])))
    assert paper.metrics.travel_time_s != r.metrics.travel_time_s


def test_a_plugin_controller_is_never_silently_replaced_by_the_papers(beeline: None) -> None:
    base = {**_tiny([]), "motion": {"controller": {"kind": "beeline"}}}
    with pytest.raises(ScenarioError, match=r"^motion\.controller: kind 'beeline' steers a leaderless swarm"):
        parse_scenario({**base, "leader": {"strategy": "hierarchical"}})
    with pytest.raises(ScenarioError, match=r"^motion\.controller: kind 'beeline' cannot bypass obstacles"):
        parse_scenario({**base, "obstacles": {"shapes": [
            {"kind": "sphere", "centre": [500.0, 0.0, 0.0], "radius_m": 20.0}]}})


def test_the_papers_controller_is_the_default_and_leaves_run_keys_alone() -> None:
    sc = parse_scenario(_tiny([]))
    assert sc.motion.controller.kind == "paper" and sc.run.metrics == ()
    spelled = parse_scenario({**_tiny([]), "motion": {"controller": {"kind": "paper"}}})
    a = expand(parse_sweep({"name": "k", "scenario": _tiny([]), "seeds": 1}))[0]
    b = expand(parse_sweep({"name": "k", "scenario": spelled.model_dump(mode="json"), "seeds": 1}))[0]
    assert a.key == b.key
    assert "controller" not in key_identity(sc.model_dump(mode="json"))["motion"]


# --------------------------------------------------------------------------------------------- metrics
def test_the_polarisation_metric_lands_in_the_result_and_the_record() -> None:
    from netswarm.experiments.runner import run_one

    data = {**_tiny([]), "run": {"metrics": [{"kind": "polarisation"}]}}
    r = run(parse_scenario(data))
    phi = r.extra_metrics["polarisation_mean"]
    assert isinstance(phi, float) and 0.9 < phi <= 1.0  # a swarm moving down a line heads one way
    assert r.extra_metrics["polarisation_min"] <= phi  # type: ignore[operator]
    rec = run_one(data, 2)
    assert rec["polarisation_mean"] == phi


def test_polarisation_is_one_when_aligned_zero_when_opposed_and_undefined_when_nobody_moves() -> None:
    from netswarm.metrics.flocking import polarisation

    assert polarisation(np.array([[1.0, 0, 0], [3.0, 0, 0]])) == pytest.approx(1.0)
    assert polarisation(np.array([[1.0, 0, 0], [-1.0, 0, 0]])) == pytest.approx(0.0)
    assert math.isnan(polarisation(np.zeros((3, 3))))
    assert math.isnan(polarisation(np.array([[0.05, 0, 0]]), min_speed_mps=0.1))


@settings(max_examples=50)
@given(st.lists(st.tuples(*[st.floats(-20, 20)] * 3), min_size=1, max_size=30))
def test_polarisation_lies_in_zero_one(rows: list[tuple[float, float, float]]) -> None:
    from netswarm.metrics.flocking import polarisation

    phi = polarisation(np.array(rows))
    assert math.isnan(phi) or -1e-12 <= phi <= 1.0 + 1e-12


class Clash(PluginConfig):
    kind: Literal["clash"] = "clash"


class ClashMetric:
    def __init__(self, cfg: Clash, ctx: Any) -> None:
        pass

    def observe(self, snapshot: Any) -> None:
        pass

    def finish(self) -> dict[str, float]:
        return {"travel_time_s": 1.0}


def test_an_extra_metric_may_not_take_a_built_in_name() -> None:
    from netswarm.plugins import METRICS

    METRICS.register(Plugin(Clash, ClashMetric))
    try:
        with pytest.raises(ValueError, match="metric 'clash' returns 'travel_time_s', a name already taken"):
            run(parse_scenario({**_tiny([]), "run": {"metrics": [{"kind": "clash"}]}}))
    finally:
        METRICS._plugins.pop("clash")


def test_each_metric_kind_at_most_once() -> None:
    with pytest.raises(ScenarioError, match=r"^run\.metrics: each metric kind at most once"):
        parse_scenario({"run": {"metrics": [{"kind": "polarisation"}, {"kind": "polarisation"}]}})


# --------------------------------------------------------------------------------------------- HELLO fields
class Stamp(PluginConfig):
    """A test HELLO field: robot id * 1000 + the step it advertises at, so a row shows where it came from."""

    kind: Literal["stamp"] = "stamp"


class StampField:
    name = "stamp"

    def __init__(self, cfg: Stamp, ctx: Any) -> None:
        self.n = ctx.scenario.swarm.n_robots

    def values(self, state: Any) -> Any:
        return np.arange(self.n) * 1000.0 + state.step


@pytest.fixture
def stamp() -> Iterator[None]:
    from netswarm.plugins import HELLO_FIELDS

    HELLO_FIELDS.register(Plugin(Stamp, StampField))
    yield
    HELLO_FIELDS._plugins.pop("stamp")


def test_a_hello_field_reaches_each_table_row_from_its_sender_and_step(stamp: None) -> None:
    from netswarm.simulation import Simulation

    sc = parse_scenario({**_tiny([{"kind": "bernoulli", "p": 0.3}]),
                         "radio": {"loss": [{"kind": "bernoulli", "p": 0.3}],
                                   "latency": {"kind": "uniform", "low_s": 0.0, "high_s": 0.4},
                                   "hello_fields": [{"kind": "stamp"}, {"kind": "neighbour_count"}]}})
    sim = Simulation(sc, seed=3)
    checked = 0
    for t in (5.0, 20.0, 47.3):
        sim.run(until_s=t)
        view = sim.table()
        got = view.fields["stamp"]
        sent_after_a_round = view.advert_step >= 1
        np.testing.assert_array_equal(got[sent_after_a_round],
                                      view.neighbour[sent_after_a_round] * 1000.0
                                      + view.advert_step[sent_after_a_round])
        assert np.isnan(got[~sent_after_a_round]).all()
        counts = view.fields["neighbour_count"][sent_after_a_round]
        assert ((counts >= 0) & (counts <= 3)).all()
        checked += int(sent_after_a_round.sum())
    assert checked > 20


def test_hello_fields_leave_a_run_without_them_unchanged(stamp: None) -> None:
    base = _tiny([{"kind": "bernoulli", "p": 0.3}])
    plain = run(parse_scenario(base), 2)
    fielded = {**base, "radio": {**base["radio"], "hello_fields": [{"kind": "stamp"}]}}
    with_field = run(parse_scenario(fielded), 2)
    assert plain.metrics.as_dict().keys() == with_field.metrics.as_dict().keys()
    assert np.array_equal(plain.final_positions, with_field.final_positions)  # advertising moves nobody


def test_each_hello_field_kind_at_most_once() -> None:
    with pytest.raises(ScenarioError, match=r"^radio\.hello_fields: each field kind at most once"):
        twice = [{"kind": "neighbour_count"}, {"kind": "neighbour_count"}]
        parse_scenario({"radio": {"hello_fields": twice}})


class ClockWatch(PluginConfig):
    kind: Literal["clock_watch"] = "clock_watch"


class ClockWatchModel:
    name = "clock_watch"
    uses_distance = False
    seen: ClassVar[list[float]] = []

    def __init__(self, cfg: ClockWatch, ctx: LossContext) -> None:
        self.clock = ctx.clock

    def keep(self, sender: int, receivers: Any, distance_m: Any) -> Any:
        ClockWatchModel.seen.append(self.clock())
        return np.ones(receivers.shape[0], dtype=bool)


def test_a_loss_model_reads_the_simulated_clock() -> None:
    LOSS_MODELS.register(Plugin(ClockWatch, ClockWatchModel))
    ClockWatchModel.seen = []
    try:
        r = run(parse_scenario(_tiny([{"kind": "clock_watch"}])), 1)
    finally:
        LOSS_MODELS._plugins.pop("clock_watch")
    seen = np.array(ClockWatchModel.seen)
    assert 0 < seen.shape[0] <= r.counters.sent  # at most one call per broadcast
    # Simulated seconds, in order, from the first HELLOs to the end of the run (not a constant).
    assert (np.diff(seen) >= 0).all() and 0.0 <= seen[0] < 1.0 and seen[-1] > 50.0
