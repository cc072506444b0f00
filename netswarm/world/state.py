"""Ground truth: every robot's true position and velocity as numpy arrays; a robot is an index.

Motion is piecewise linear: the integrator sets each robot's velocity at a control step and holds it for
one control period, so the true position at any instant t in the period is ``pos + vel * (t - t0)``.
The medium and the metrics read this; controllers never do (they get believed positions and tables).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["WorldState"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class WorldState:
    def __init__(self, positions: FloatArray) -> None:
        n = positions.shape[0]
        self.n = n
        self.pos = np.array(positions, dtype=float)
        self.vel = np.zeros((n, 3))
        self.t0_s = 0.0
        self.alive = np.ones(n, dtype=bool)
        self.gps_offset = np.zeros((n, 3))
        self.odometer_m = np.zeros(n)

    def position_at(self, t_s: float) -> FloatArray:
        return self.pos + self.vel * (t_s - self.t0_s)

    def advance(self, t_s: float) -> None:
        """Move every robot along its held velocity up to ``t_s``; accumulate distance travelled."""
        dt = t_s - self.t0_s
        if dt > 0.0:
            step = self.vel * dt
            self.pos += step
            self.odometer_m += np.sqrt(np.einsum("ij,ij->i", step, step))
        self.t0_s = t_s

    def believed_positions(self) -> FloatArray:
        """Where each robot thinks it is: the truth plus its current GPS error."""
        return self.pos + self.gps_offset

    def believed_position_at(self, robot: int, t_s: float) -> tuple[float, float, float]:
        # Scalar maths on Python floats: this runs once per HELLO, where numpy's per-call cost dominates.
        dt = t_s - self.t0_s
        px, py, pz = self.pos[robot].tolist()
        vx, vy, vz = self.vel[robot].tolist()
        ex, ey, ez = self.gps_offset[robot].tolist()
        return px + vx * dt + ex, py + vy * dt + ey, pz + vz * dt + ez
