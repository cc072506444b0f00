"""Building blocks shared by every scenario table: the frozen, strict pydantic base and unit-bearing types.

Split from :mod:`netswarm.config` so that tables defined next to their concept (the obstacles of
:mod:`netswarm.obstacles_config`) and the scenario that gathers them use one base without an import cycle.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["NonNegativeFloat", "PositiveFloat", "Probability", "Vector3", "_Frozen"]


class _Frozen(BaseModel):
    """Frozen (a run can never change its inputs), strict about unknown keys, NaN and infinity."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


Probability = Annotated[float, Field(ge=0.0, le=1.0)]
PositiveFloat = Annotated[float, Field(gt=0.0)]
NonNegativeFloat = Annotated[float, Field(ge=0.0)]
Vector3 = tuple[float, float, float]
