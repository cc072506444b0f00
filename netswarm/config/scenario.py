"""The scenario: every table gathered, the profiles (readings of the paper), the cross-table rules, and
:func:`parse_scenario`, which turns a plain mapping into a validated :class:`Scenario` or a one-line
:class:`ScenarioError`.
"""

from __future__ import annotations

import contextlib
from enum import StrEnum
from typing import Annotated, Any

from pydantic import Field, ValidationError, model_validator

from netswarm.config.base import ScenarioError
from netswarm.config.faults import FaultsConfig
from netswarm.config.leader import LeaderConfig, Strategy
from netswarm.config.motion import AdaptiveConfig, MotionConfig, PathConfig, SwarmConfig
from netswarm.config.obstacles import ObstaclesConfig, check_obstacles
from netswarm.config.radio import RadioConfig
from netswarm.config.run import RunConfig
from netswarm.geometry.paths import build_path
from netswarm.schema import (
    Seed,
    _Frozen,
    format_validation_error,
)


class Profile(StrEnum):
    """A named set of readings of the paper (docs/paper-notes.md, "Profiles").

    ``fidelity`` (default): the readings that reproduce the paper's own timing under ideal information.
    ``original``: netswarm's first readings, with which every result before the paper-fidelity work was
    made; a scenario naming it runs as those did. Fields a scenario sets itself win over its profile.
    """

    FIDELITY = "fidelity"
    ORIGINAL = "original"


# The fields each profile sets (dotted keys). The field declarations' defaults are the fidelity values.
PROFILES: dict[Profile, dict[str, Any]] = {
    Profile.FIDELITY: {
        "motion.stop_slack": "all",
        "adaptive.ratio_max": 3.0,
        "adaptive.stable_rule": "desired",
        "run.init_repair": True,
    },
    Profile.ORIGINAL: {
        "motion.stop_slack": "followers",
        "adaptive.ratio_max": 1.5,
        "adaptive.stable_rule": "range",
        "run.init_repair": False,
    },
}


def _apply_profile(data: dict[str, Any], profile: Profile, *, force: bool) -> dict[str, Any]:
    """``data`` with ``profile``'s fields filled in: only where unset, or (``force``) everywhere."""
    out = dict(data)
    for dotted, value in PROFILES[profile].items():
        table, key = dotted.split(".")
        node = out.get(table, {})
        if not isinstance(node, dict):
            continue  # a model instance: set explicitly by the caller
        if force or key not in node:
            out[table] = {**node, key: value}
    return out


class Scenario(_Frozen):
    """A complete run description. Frozen: a run can never change its own inputs."""

    # Names become file names (``<name>-seed<seed>.json``): no path separators, no leading dot.
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$", max_length=120)] = "unnamed"
    description: str = ""
    seed: Seed = 0
    profile: Profile = Profile.FIDELITY
    swarm: SwarmConfig = SwarmConfig()
    path: PathConfig = PathConfig()
    radio: RadioConfig = RadioConfig()
    motion: MotionConfig = MotionConfig()
    adaptive: AdaptiveConfig = AdaptiveConfig()
    leader: LeaderConfig = LeaderConfig()
    faults: FaultsConfig = FaultsConfig()
    obstacles: ObstaclesConfig = ObstaclesConfig()
    run: RunConfig = RunConfig()

    def deployment_spacing_m(self) -> float:
        """Mean spacing of the initial swarm: ``swarm.deploy_spacing_m``, else Rd on the lattice and
        0.8 Rd for a random deployment (docs/paper-notes.md, "Initialisation")."""
        sw = self.swarm
        rd = self.motion.desired_distance_m
        return sw.deploy_spacing_m or (rd if sw.deployment == "lattice" else 0.8 * rd)

    def deployment_radius_m(self) -> float:
        """Radius around ``path.source`` the initial swarm occupies, with one spacing to spare."""
        from netswarm.world.deployment import deployment_radius_m  # imports networkx: only when asked

        spacing = self.deployment_spacing_m()
        # Lattice points fill the same density; one spacing more covers the outermost ring.
        return deployment_radius_m(self.swarm.n_robots, self.swarm.dimensions, spacing) + spacing

    @model_validator(mode="before")
    @classmethod
    def _profile_defaults(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        try:
            profile = Profile(data.get("profile", Profile.FIDELITY))
        except ValueError:
            return data  # the field's own validation names the bad value
        return _apply_profile(data, profile, force=False)

    @model_validator(mode="after")
    def _cross_fields(self) -> Scenario:
        if self.motion.desired_distance_m > self.radio.range_m:
            raise ValueError(
                f"motion.desired_distance_m: must not exceed radio.range_m ({self.radio.range_m})"
            )
        if self.radio.phy.kind != "range" and (self.faults.jammed or self.faults.loss_bursts):
            # Both are decided packet by packet, at send time; airtime and collisions a period at a time.
            which = "faults.jammed" if self.faults.jammed else "faults.loss_bursts"
            raise ValueError(f"{which}: not available with radio.phy.kind = '{self.radio.phy.kind}' "
                             "(use radio.loss for loss, or the paper's 'range' radio)")
        if self.motion.control_period_s > self.run.max_time_s:
            raise ValueError(
                f"motion.control_period_s: must not exceed run.max_time_s ({self.run.max_time_s})")
        n = self.swarm.n_robots
        # A random failure never takes the leader: with one, N - 1 robots can fail.
        can_fail = n - (0 if self.leader.strategy is Strategy.LEADERLESS else 1)
        listed: set[int] = set()
        drawn = 0
        for k, failure in enumerate(self.faults.failures):
            bad = [r for r in failure.robots if r >= n]
            if bad:
                raise ValueError(f"faults.failures.{k}.robots: ids must be < swarm.n_robots ({n}), got {bad}")
            listed.update(failure.robots)
            drawn += failure.count
            if failure.count and len(listed) + drawn > can_fail:
                raise ValueError(f"faults.failures.{k}.count: the failures up to here take "
                                 f"{len(listed) + drawn} robots, more than the {can_fail} that can fail "
                                 f"(swarm.n_robots = {n}{', less the leader' if can_fail < n else ''})")
        if self.obstacles.shapes:
            check_obstacles(self.obstacles.shapes, self.path.source, self.deployment_radius_m(),
                            destination=tuple(build_path(self.path).destination))
        spacing = self.swarm.deploy_spacing_m
        if spacing is not None and spacing > self.radio.range_m:
            # Robots further apart than Rc on average cannot form the biconnected network travel starts from.
            raise ValueError(f"swarm.deploy_spacing_m: must not exceed radio.range_m ({self.radio.range_m})")
        kind = self.motion.controller.kind
        if kind != "paper":
            # Tables III and IV are the paper's controller's: never swap a user's controller for them.
            if self.leader.strategy is not Strategy.LEADERLESS:
                raise ValueError(f"motion.controller: kind {kind!r} steers a leaderless swarm; the "
                                 f"{self.leader.strategy} strategy's followers are the paper's "
                                 "(kind 'paper')")
            if self.obstacles.shapes:
                raise ValueError(f"motion.controller: kind {kind!r} cannot bypass obstacles (Table IV drives "
                                 "the paper's controller); remove obstacles.shapes or use kind 'paper'")
        kinds = [m.kind for m in self.run.metrics]
        if len(set(kinds)) < len(kinds):
            raise ValueError("run.metrics: each metric kind at most once (their values share one namespace)")
        floor = self.leader.leader_beta_min
        if floor is not None and not self.adaptive.ratio_min <= floor <= self.adaptive.ratio_max:
            raise ValueError("leader.leader_beta_min: must lie in [adaptive.ratio_min, adaptive.ratio_max] "
                             f"= [{self.adaptive.ratio_min}, {self.adaptive.ratio_max}]")
        if self.leader.leader_id is not None and self.leader.leader_id >= self.swarm.n_robots:
            raise ValueError(
                f"leader.leader_id: must be < swarm.n_robots ({self.swarm.n_robots})")
        if self.swarm.dimensions == 2:
            z = [self.path.source[2], self.path.direction[2], *(w[2] for w in self.path.waypoints)]
            if any(v != 0.0 for v in z):
                raise ValueError("path: swarm.dimensions = 2 needs every z coordinate to be 0")
        return self

    def with_overrides(self, overrides: dict[str, Any]) -> Scenario:
        """A new scenario with dotted-key overrides applied (``{"radio.range_m": 350}``), re-validated."""
        data = self.model_dump(mode="json")
        if "profile" in overrides:
            # A new profile brings its own readings, except those the overrides name themselves.
            with contextlib.suppress(ValueError):  # validation below reports a bad profile name
                data = _apply_profile(data, Profile(overrides["profile"]), force=True)
        for dotted, value in overrides.items():
            node = data
            *parents, leaf = dotted.split(".")
            for key in parents:
                if not isinstance(node.get(key), dict):
                    raise ScenarioError(f"{dotted}: no such field")
                node = node[key]
            node[leaf] = value
        return parse_scenario(data)


def parse_scenario(data: dict[str, Any]) -> Scenario:
    """Validate a plain mapping into a :class:`Scenario`, raising a one-line :class:`ScenarioError`."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(format_validation_error(err)) from None
