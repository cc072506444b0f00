"""The Recorder protocol: how a run reports what happens, without knowing any file format.

``netswarm.sim`` hands every event to a Recorder; the default :class:`NullRecorder` drops them, so the
simulation pays nothing when logging is off. The MCAP sink implements the same protocol. The medium's
per-packet hooks (:class:`netswarm.radio.medium.MediumObserver`) are part of it: a recorder that wants
packets returns an observer from :meth:`Recorder.medium_observer`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from netswarm.protocol.neighbours import TableChanges, TableView
from netswarm.radio.medium import MediumObserver

__all__ = ["NullRecorder", "Recorder", "StepSnapshot"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class StepSnapshot:
    """Everything one control step decided, for every robot."""

    t_s: float
    travelling: bool
    true_position: FloatArray
    believed_position: FloatArray
    velocity: FloatArray
    f_guidance: FloatArray
    f_topology: FloatArray
    f_resultant: FloatArray
    alpha_ratio: FloatArray
    beta_ratio: FloatArray
    next_waypoint: IntArray
    role: IntArray
    hop_index: IntArray
    arrived: BoolArray
    alive: BoolArray
    connected: bool
    table: TableView
    true_src: IntArray
    true_dst: IntArray
    # Distance each robot has travelled since the travel clock started (None from older callers).
    odometer_m: FloatArray | None = None


class Recorder(Protocol):
    def medium_observer(self) -> MediumObserver | None: ...

    def on_run_event(self, t_s: float, kind: str, data: dict[str, Any]) -> None: ...

    def on_table_changes(self, t_s: float, changes: TableChanges) -> None: ...

    def on_step(self, snap: StepSnapshot) -> None: ...

    def wants_steps(self) -> bool: ...


class NullRecorder:
    """Records nothing."""

    def medium_observer(self) -> MediumObserver | None:
        return None

    def on_run_event(self, t_s: float, kind: str, data: dict[str, Any]) -> None:
        return None

    def on_table_changes(self, t_s: float, changes: TableChanges) -> None:
        return None

    def on_step(self, snap: StepSnapshot) -> None:
        return None

    def wants_steps(self) -> bool:
        return False
