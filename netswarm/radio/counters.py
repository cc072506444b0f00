"""The channel's running totals: what happened to every reception, for the network metrics.

Kept apart from the medium so that metrics, results and the log reader can use them without the medium.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["ChannelCounters"]


@dataclass
class ChannelCounters:
    """Running totals the medium keeps for the network metrics (and to check the log against).

    ``delivered`` counts receptions that arrived within the run; ``late`` those that survived range, loss
    and jamming but were due after the run's last control step (a latency longer than what was left of
    the run), which are not delivered. ``latency_sum_s`` and ``latency_max_s`` are over the delivered.
    """

    sent: int = 0
    in_range: int = 0
    delivered: int = 0
    lost_channel: int = 0
    lost_receiver_failed: int = 0
    lost_jammed: int = 0
    lost_half_duplex: int = 0  # the receiver was transmitting (radio.phy = "protocol")
    lost_collision: int = 0  # another audible transmission overlapped (radio.phy = "protocol")
    lost_below_sinr: int = 0  # signal over noise plus interference below threshold (radio.phy = "sinr")
    deferred: int = 0  # HELLOs given up by carrier sense after max_attempts busy attempts (not sent)
    near_out_of_range: int = 0
    latency_sum_s: float = 0.0
    latency_max_s: float = 0.0
    late: int = 0

    def share_of_in_range(self, count: int) -> float:
        """``count`` receptions as a share of those in range; NaN (undefined) when none was in range."""
        return count / self.in_range if self.in_range else math.nan

    @property
    def delivery_ratio(self) -> float:
        """Delivered over in range; NaN (undefined) when no reception was in range."""
        return self.delivered / self.in_range if self.in_range else math.nan

    @property
    def mean_latency_s(self) -> float:
        """Mean latency of the delivered receptions; NaN when none was delivered."""
        return self.latency_sum_s / self.delivered if self.delivered else math.nan

    @property
    def max_latency_s(self) -> float:
        """Largest latency of a delivered reception; NaN when none was delivered."""
        return self.latency_max_s if self.delivered else math.nan

    def settle_late(self, contributions: list[float], count: int) -> None:
        """Move ``count`` late receptions, whose latencies (each broadcast's ``delay * receivers``) are
        ``contributions``, from delivered to late. Summed with ``math.fsum``, so the log's replay, which
        meets them in another order, takes away exactly the same amount."""
        if count:
            self.delivered -= count
            self.late += count
            self.latency_sum_s -= math.fsum(contributions)
