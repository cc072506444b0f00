"""Log-distance path loss with log-normal shadowing, as a loss model in netswarm's ``radio.loss`` chain.

The received power at distance d (ns-3's ``LogDistancePropagationLossModel`` plus a shadowing term):

    P_rx(d) = P_tx - L0 - 10 n log10(d / d0) + X,    X ~ Normal(0, sigma_db), drawn per reception,

and a reception survives when P_rx(d) >= the receiver's sensitivity. So the loss probability at d is
``Phi((sens - P_tx + L0 + 10 n log10(d / d0)) / sigma)``: 50 % at the *median range*, where the mean
received power equals the sensitivity. The defaults (ns-3's n = 3 and L0 = 46.6777 dB at d0 = 1 m, 27 dBm,
-94 dBm) put the median range at 300 m, the paper's Rc.

Two simplifications a user should know: X is independent per reception (no correlation in time or
space), and netswarm's medium still delivers nothing beyond ``radio.range_m`` (it decides range at send
time), so this model only removes receptions inside Rc — set ``radio.range_m`` to where the loss is
near 1 (e.g. the median range plus 2 sigma) to let the shadowing decide the edge.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr

from netswarm.plugins import Plugin
from netswarm.radio.loss import LossContext
from netswarm.schema import Float, NonNegativeFloat, PluginConfig, PositiveFloat


class LogNormalShadowing(PluginConfig):
    """``radio.loss`` entry: ``{ kind = "log_normal_shadowing", sigma_db = 4.0 }``."""

    kind: Literal["log_normal_shadowing"] = "log_normal_shadowing"
    exponent: PositiveFloat = 3.0
    reference_loss_db: Float = 46.6777
    reference_distance_m: PositiveFloat = 1.0
    tx_power_dbm: Float = 27.0
    sensitivity_dbm: Float = -94.0
    sigma_db: NonNegativeFloat = 4.0

    def mean_rx_dbm(self, distance_m: NDArray[np.float64]) -> NDArray[np.float64]:
        d = np.maximum(distance_m, self.reference_distance_m)
        return (self.tx_power_dbm - self.reference_loss_db
                - 10.0 * self.exponent * np.log10(d / self.reference_distance_m))

    @property
    def median_range_m(self) -> float:
        """Where the mean received power equals the sensitivity (50 % loss)."""
        budget = self.tx_power_dbm - self.reference_loss_db - self.sensitivity_dbm
        return self.reference_distance_m * 10.0 ** (budget / (10.0 * self.exponent))

    def loss_probability(self, distance_m: NDArray[np.float64]) -> NDArray[np.float64]:
        margin = self.mean_rx_dbm(distance_m) - self.sensitivity_dbm
        if self.sigma_db == 0.0:
            return (margin < 0.0).astype(np.float64)
        return np.asarray(ndtr(-margin / self.sigma_db), dtype=np.float64)


class LogNormalShadowingModel:
    name = "log_normal_shadowing"
    uses_distance = True

    def __init__(self, cfg: LogNormalShadowing, ctx: LossContext) -> None:
        self.cfg = cfg
        self._rng = ctx.rng  # this model's own stream (radio.loss.<index>)

    def keep(self, sender: int, receivers: NDArray[np.int64],
             distance_m: NDArray[np.float64]) -> NDArray[np.bool_]:
        shadow_db = self._rng.normal(0.0, 1.0, receivers.shape[0]) * self.cfg.sigma_db
        return self.cfg.mean_rx_dbm(distance_m) + shadow_db >= self.cfg.sensitivity_dbm


PLUGIN = Plugin(LogNormalShadowing, LogNormalShadowingModel)
