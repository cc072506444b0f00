"""Building blocks shared by every scenario table: the frozen, strict pydantic base and unit-bearing types.

Split from :mod:`netswarm.config` so that tables defined next to their concept (the obstacles of
:mod:`netswarm.obstacles_config`) and the scenario that gathers them use one base without an import cycle.

Numbers are strict: a number field takes an integer or a float, never a string (``"5"``) or a boolean
(``true`` is not 1); an integer field takes no float; a boolean field only ``true`` or ``false``.
Enumerations still take their names as strings, and lists stand for tuples (TOML has no tuples).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, Strict

__all__ = [
    "SEED_MAX",
    "Bool",
    "Float",
    "Int",
    "NonNegativeFloat",
    "PositiveFloat",
    "Probability",
    "Seed",
    "Vector3",
    "_Frozen",
]


class _Frozen(BaseModel):
    """Frozen (a run can never change its inputs), strict about unknown keys, NaN and infinity."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# Strict scalars: no coercion from strings, booleans or (for integers) floats.
Float = Annotated[float, Strict()]
Int = Annotated[int, Strict()]
Bool = Annotated[bool, Strict()]

Probability = Annotated[float, Strict(), Field(ge=0.0, le=1.0)]
PositiveFloat = Annotated[float, Strict(), Field(gt=0.0)]
NonNegativeFloat = Annotated[float, Strict(), Field(ge=0.0)]
Vector3 = tuple[Float, Float, Float]

# Seeds are stored as SQLite INTEGERs (signed 64-bit): the one bound for scenarios, sweeps and --seed.
SEED_MAX = 2**63 - 1
Seed = Annotated[int, Strict(), Field(ge=0, le=SEED_MAX)]
