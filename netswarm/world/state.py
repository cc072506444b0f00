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
    """True state of all robots. Change ``vel`` with :meth:`set_velocity` and ``pos``/``gps_offset``
    through methods (or call :meth:`invalidate`): per-HELLO reads use a row cache of them."""

    def __init__(self, positions: FloatArray) -> None:
        n = positions.shape[0]
        self.n = n
        self.pos = np.array(positions, dtype=float)
        self.vel = np.zeros((n, 3))
        self.t0_s = 0.0
        self.alive = np.ones(n, dtype=bool)
        self.gps_offset = np.zeros((n, 3))
        self.odometer_m = np.zeros(n)
        self._rows: list[list[float]] | None = None

    def advance(self, t_s: float) -> None:
        """Move every robot along its held velocity up to ``t_s``; accumulate distance travelled."""
        dt = t_s - self.t0_s
        if dt > 0.0:
            step = self.vel * dt
            self.pos += step
            self.odometer_m += np.sqrt(np.einsum("ij,ij->i", step, step))
            self._rows = None
        self.t0_s = t_s

    def stop(self, robot: int, t_s: float) -> None:
        """Halt ``robot`` where it is at ``t_s`` (inside the current period), for good.

        Its held segment is cut at ``t_s``: the position becomes the one reached then, and the distance
        covered so far this period goes to the odometer now, since :meth:`advance` will see zero speed.
        """
        step = self.vel[robot] * (t_s - self.t0_s)
        self.pos[robot] += step
        self.odometer_m[robot] += float(np.sqrt(step @ step))
        self.vel[robot] = 0.0
        self._rows = None

    def set_velocity(self, vel: FloatArray) -> None:
        """Hold ``vel`` from now until the next :meth:`advance`."""
        self.vel = vel
        self._rows = None

    def invalidate(self) -> None:
        """Call after changing ``pos``, ``vel`` or ``gps_offset`` in place."""
        self._rows = None

    def believed_positions(self) -> FloatArray:
        """Where each robot thinks it is: the truth plus its current GPS error."""
        return self.pos + self.gps_offset

    def believed_position_at(self, robot: int, t_s: float) -> tuple[float, float, float]:
        """Robot's believed position at ``t_s`` within the current period (used once per HELLO)."""
        rows = self._rows
        if rows is None:
            # One conversion per period; then each HELLO is scalar maths on Python floats, where
            # numpy's per-call cost would dominate.
            rows = self._rows = np.hstack((self.pos + self.gps_offset, self.vel)).tolist()
        dt = t_s - self.t0_s
        px, py, pz, vx, vy, vz = rows[robot]
        return px + vx * dt, py + vy * dt, pz + vz * dt
