"""Scenario schema for fault injection: the paper's §IV-D GPS errors and robot failures, plus network faults.

TOML::

    [faults]
    gps = { kind = "uniform", max_m = 5.0 }          # §IV-D: |error| uniform in [0, 5 m], every step
    clock_drift_ppm = 100.0                           # HELLO clocks run fast or slow by up to 100 ppm
    [[faults.failures]]
    at_s = 200.0                                      # Fig. 12: a robot fails 200 s into travel
    robots = [14]                                     # or: count = 2 (drawn at random, never the leader)
    [[faults.loss_bursts]]
    start_s = 300.0                                   # every reception lost in [300 s, 360 s)
    end_s = 360.0
    [[faults.jammed]]
    centre = [5000.0, 0.0, 0.0]                       # nothing is received inside this sphere
    radius_m = 400.0

These models are ``Scenario.faults`` (re-exported by :mod:`netswarm.config`); they use the frozen base of
:mod:`netswarm.schema` and the one-line ``field: rule`` messages of :mod:`netswarm.config`. The cross-field
rule (failed robot ids below ``swarm.n_robots``) is the scenario's. What each fault does to a run is
:mod:`netswarm.world.faults` and :mod:`netswarm.radio.jamming`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from netswarm.schema import Float, Int, NonNegativeFloat, PositiveFloat, Probability, Vector3, _Frozen

__all__ = [
    "FailureConfig",
    "FaultsConfig",
    "GaussianGpsError",
    "GpsErrorConfig",
    "JammedRegionConfig",
    "LossBurstConfig",
    "NoGpsError",
    "UniformGpsError",
]


class NoGpsError(_Frozen):
    kind: Literal["none"] = "none"


class UniformGpsError(_Frozen):
    """The paper's §IV-D: an error of uniform magnitude in [0, max_m], uniform direction, redrawn for
    every robot at every control step."""

    kind: Literal["uniform"] = "uniform"
    max_m: NonNegativeFloat = 5.0


class GaussianGpsError(_Frozen):
    """Independent zero-mean normal error of ``sigma_m`` per axis (per moving axis in 2-D), redrawn for
    every robot at every control step."""

    kind: Literal["gaussian"] = "gaussian"
    sigma_m: NonNegativeFloat = 2.0


GpsErrorConfig = Annotated[NoGpsError | UniformGpsError | GaussianGpsError, Field(discriminator="kind")]


class FailureConfig(_Frozen):
    """Robots that fail at ``at_s`` seconds after the travel clock starts: the listed ``robots``, or
    ``count`` live robots drawn at random (never the leader). A failed robot neither moves, sends nor
    receives."""

    at_s: NonNegativeFloat
    robots: tuple[Annotated[Int, Field(ge=0)], ...] = ()
    count: Annotated[Int, Field(ge=0)] = 0

    @model_validator(mode="after")
    def _which(self) -> FailureConfig:
        if bool(self.robots) == bool(self.count):
            raise ValueError("robots: give exactly one of robots (a list of ids) or count (> 0)")
        return self


class LossBurstConfig(_Frozen):
    """Every reception between ``start_s`` and ``end_s`` (travel clock) is lost with probability ``p``."""

    start_s: NonNegativeFloat
    end_s: PositiveFloat
    p: Probability = 1.0

    @model_validator(mode="after")
    def _window(self) -> LossBurstConfig:
        if self.end_s <= self.start_s:
            raise ValueError(f"end_s: must be after start_s ({self.start_s})")
        return self


class JammedRegionConfig(_Frozen):
    """A sphere (a vertical cylinder in 2-D) of ``radius_m`` around ``centre`` where no robot receives
    anything between ``start_s`` and ``end_s`` (travel clock; ``end_s`` omitted: until the end)."""

    centre: Vector3
    radius_m: PositiveFloat
    start_s: NonNegativeFloat = 0.0
    end_s: PositiveFloat | None = None

    @model_validator(mode="after")
    def _window(self) -> JammedRegionConfig:
        if self.end_s is not None and self.end_s <= self.start_s:
            raise ValueError(f"end_s: must be after start_s ({self.start_s})")
        return self


class FaultsConfig(_Frozen):
    """Fault injection (issue #6; the paper's §IV-D GPS errors and robot failures, plus network faults).

    Times of failures, loss bursts and jamming count from the start of travel (the paper's clock).
    ``clock_drift_ppm``: each robot's HELLO period is scaled by (1 + d), d uniform in +-drift ppm.
    """

    gps: GpsErrorConfig = NoGpsError()
    failures: tuple[FailureConfig, ...] = ()
    loss_bursts: tuple[LossBurstConfig, ...] = ()
    jammed: tuple[JammedRegionConfig, ...] = ()
    clock_drift_ppm: Annotated[Float, Field(ge=0.0, lt=1e6)] = 0.0
