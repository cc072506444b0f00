"""Plug-in HELLO fields: extra values a robot advertises in its HELLO, read back from its neighbours' tables.

The HELLO of Tables II-III carries position, role and hop index; netswarm's protocols add their own fields
(leader epoch, election claim, start order, velocity, tails). A ``radio.hello_fields`` entry adds one more,
named by its ``kind`` through the ``netswarm.hello_field`` registry (:mod:`netswarm.plugins`) — built in:
``neighbour_count``; a plug-in's by entry point. Its build returns a :class:`HelloField`: a ``name`` and
``values(state)``, one float per robot, computed once per control step from what each robot itself knows
(:class:`AdvertState`: its own GPS fix, velocity, role, hop index, arrival and its own table rows — never
another robot's state). Every HELLO a robot sends until the next step carries that value, and a receiver's
table row holds the value of the HELLO it last accepted: ``TableView.fields[name]``, which a controller
(a plug-in's) reads like any other column.

How it is carried: the HELLO names the control step it advertises (``Hello.advert_step``, set for every
HELLO) and :class:`AdvertisedValues` keeps each step's values while some table still holds a HELLO from
it, so a row's value is exactly what its sender advertised — the same as a field in the packet, without
widening every packet of runs that use no extra field.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from netswarm.config import Scenario
from netswarm.plugins import HELLO_FIELDS, Plugin
from netswarm.protocol.neighbours import TableView
from netswarm.schema import PluginConfig

__all__ = ["AdvertState", "AdvertisedValues", "HelloField", "HelloFieldContext", "NeighbourCount",
           "NeighbourCountField", "first_step_kept"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class HelloFieldContext:
    """What a HELLO field's ``build(config, ctx)`` gets: the scenario."""

    scenario: Scenario


@dataclass(frozen=True)
class AdvertState:
    """What every robot knows of itself at a control step, for computing what it advertises. ``table``
    holds every robot's table (row k is robot ``table.owner[k]``'s): robot i's value may use its own rows
    only."""

    t_s: float
    step: int
    believed_position: FloatArray
    velocity: FloatArray
    role: IntArray
    hop_index: IntArray
    arrived: BoolArray
    table: TableView


class HelloField(Protocol):
    name: str  # the key of TableView.fields (unique in a scenario)

    def values(self, state: AdvertState) -> FloatArray:
        """One value per robot (shape (N,)), from each robot's own knowledge."""
        ...


class AdvertisedValues:
    """Each control step's advertised values of every field, kept while a table may still refer to them."""

    def __init__(self, fields: Sequence[HelloField], n_robots: int, horizon_steps: int) -> None:
        self.fields = list(fields)
        self.names = tuple(f.name for f in self.fields)
        self.n = n_robots
        # A step stays while a table row refers to it, or while HELLOs from it may still be in flight
        # (``horizon_steps``: a neighbour timeout's worth of rounds and two more).
        self.horizon_steps = horizon_steps
        self._steps: dict[int, FloatArray] = {}  # step -> (N, K)
        self._last = 0

    def __bool__(self) -> bool:
        return bool(self.fields)

    def advertise(self, state: AdvertState) -> None:
        """Compute and keep this step's values (call once per step, before any HELLO of the step)."""
        cols = [np.asarray(f.values(state), dtype=np.float64).reshape(self.n) for f in self.fields]
        self._steps[state.step] = np.stack(cols, axis=1)
        self._last = state.step

    def attach(self, view: TableView) -> TableView:
        """``view`` with ``fields`` filled from the step each row's HELLO advertised (NaN for a HELLO sent
        before the first round, or delayed beyond the horizon). Changes nothing: looking is free."""
        if not self.fields:
            return view
        steps = view.advert_step
        values = np.full((steps.shape[0], len(self.fields)), np.nan)
        for step in np.unique(steps).tolist():
            table = self._steps.get(step)
            if table is not None:
                rows = steps == step
                values[rows] = table[view.neighbour[rows]]
        return replace(view, fields={name: values[:, k] for k, name in enumerate(self.names)})

    def forget(self, view: TableView) -> None:
        """Drop the steps no row of ``view`` (every table, after a round's arrivals) refers to and older
        than the horizon: a table only ever replaces a neighbour's HELLO by a newer one."""
        keep_from = first_step_kept(view.advert_step, self._last, self.horizon_steps)
        for step in [s for s in self._steps if s < keep_from]:
            del self._steps[step]


def first_step_kept(steps: IntArray, last_step: int, horizon_steps: int) -> int:
    """The oldest control step whose advertised state must still be kept: the oldest a table row refers
    to (``steps``, -1 for a HELLO from before the first round, which refers to none), and never younger
    than ``horizon_steps`` before ``last_step`` (HELLOs from those steps may still be in flight)."""
    referred = steps[steps >= 0]
    oldest = int(referred.min()) if referred.shape[0] else last_step
    return min(oldest, last_step - horizon_steps)


# --------------------------------------------------------------------------------------------- built in
class NeighbourCount(PluginConfig):
    """``radio.hello_fields`` entry: the number of entries in the sender's own table (its degree as it
    knows it)."""

    kind: Literal["neighbour_count"] = "neighbour_count"


class NeighbourCountField:
    name = "neighbour_count"

    def __init__(self, cfg: NeighbourCount, ctx: HelloFieldContext) -> None:
        self.n = ctx.scenario.swarm.n_robots

    def values(self, state: AdvertState) -> FloatArray:
        return np.bincount(state.table.owner, minlength=self.n).astype(np.float64)


HELLO_FIELDS.register(Plugin(NeighbourCount, NeighbourCountField), origin="netswarm")
