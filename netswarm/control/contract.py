"""The controller contract: what a run asks of a motion strategy (the paper's Thread C, or a plug-in's).

A controller computes, once per control round and for every robot at once, a velocity from that robot's
own believed position and its own neighbour table — nothing else (netswarm's rule: no global knowledge).
The run reads four arrays it keeps per robot and calls :meth:`Controller.step`:

* ``arrived`` — the robot has declared arrival by its own belief. The HELLO advertises it, the run ends
  when every live robot has, and the metrics check it against ground truth (``true_arrivals``);
* ``next_waypoint`` — the index in P of the waypoint the robot heads for (logged; 0 if unused);
* ``alpha_ratio`` / ``beta_ratio`` — the paper's weight ratios alpha_A/alpha_R and beta_G/beta_T (Table
  II), logged for Foxglove; a controller without such weights reports ones.

``step`` returns a :class:`~netswarm.control.motion.ControlOutput`: the velocity each robot commands and,
for the log, the guidance, topology and resultant forces (a controller maps its own terms onto these)
and the robots that declared arrival this round. The built-in ``paper`` controller is the paper's
(``control.motion``, with Tables III and IV from ``control.follower`` and ``control.obstacle_motion``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from netswarm.config import Scenario
from netswarm.control.motion import ControlOutput
from netswarm.geometry.paths import Path
from netswarm.protocol.neighbours import TableView

__all__ = ["Controller", "ControllerContext"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class ControllerContext:
    """What a controller's ``build(config, ctx)`` gets (netswarm.plugins): the whole scenario (Rd, Rc,
    V_max, the control period...) and the preplanned path P (waypoints), which every robot knows
    (paper §II)."""

    scenario: Scenario
    path: Path


class Controller(Protocol):
    arrived: BoolArray
    next_waypoint: IntArray
    alpha_ratio: FloatArray
    beta_ratio: FloatArray

    def step(self, believed: FloatArray, view: TableView, *, travelling: bool | BoolArray,
             active: BoolArray) -> ControlOutput:
        """One round. ``believed``: each robot's own GPS position; ``view``: every robot's table (row k is
        robot ``view.owner[k]``'s entry for ``view.neighbour[k]``); ``travelling``: per robot, past
        initialisation; ``active``: alive (others must get zero velocity)."""
        ...
