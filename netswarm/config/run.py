"""The ``[run]`` table: run length, initialisation, the travel start rule and the extra metrics.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any

from pydantic import BeforeValidator, Field, SerializeAsAny, model_validator

from netswarm.plugins import METRICS
from netswarm.schema import (
    Bool,
    Float,
    Int,
    NonNegativeFloat,
    PluginConfig,
    PositiveFloat,
    _Frozen,
)


def _metric(value: Any) -> PluginConfig:
    return METRICS.validate(value)



# ``run.metrics``: extra metrics computed beside the built-in ones (netswarm.plugins).
MetricConfig = Annotated[SerializeAsAny[PluginConfig], BeforeValidator(_metric)]


class StartRule(StrEnum):
    """How initialisation ends and travel starts (docs/paper-notes.md, "Travel start").

    ``flood`` (default): the robots decide, from their own tables (``protocol.start``): readiness spreads
    hop by hop in the HELLOs, and the first robot to see its whole neighbourhood ready orders a start
    time that floods back. ``oracle``: the simulator starts everyone at once when the *true* Rc-graph is
    biconnected and every robot has settled — the paper's assumption, kept for reproducing its figures.
    """

    FLOOD = "flood"
    ORACLE = "oracle"


class RunConfig(_Frozen):
    """Run length and initialisation. ``init_repair``: during initialisation a robot with a single
    neighbour in its table closes in to ``init_repair_fraction`` Rd of it, to pick up a second one
    (docs/paper-notes.md, "Initialisation"); off in the ``original`` profile.

    ``init_max_s`` is the mission's deadline for initialisation: every robot holds it (GPS gives them a
    common clock) and starts at it whatever it has heard. ``start_delay_s``: how far ahead of its order a
    ``flood`` start is set, so that the order reaches the whole swarm before anyone moves off;
    ``start_hops``: the readiness count that lets a robot order the start (default N - 1, the most hops any
    robot of a connected swarm can be from another).
    """

    max_time_s: PositiveFloat = 3_600.0
    init_max_s: NonNegativeFloat = 120.0
    init_min_s: NonNegativeFloat = 3.0
    init_repair: Bool = True
    init_repair_fraction: Annotated[Float, Field(gt=0.0, lt=1.0)] = 0.5
    start: StartRule = StartRule.FLOOD
    start_delay_s: NonNegativeFloat = 5.0
    start_hops: Annotated[Int, Field(ge=1, le=1_000_000)] | None = None
    metrics: tuple[MetricConfig, ...] = ()

    @model_validator(mode="after")
    def _init_window(self) -> RunConfig:
        if self.init_min_s > self.init_max_s:
            raise ValueError(f"init_min_s: must not exceed init_max_s ({self.init_max_s})")
        return self
