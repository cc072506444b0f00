"""Building blocks shared by every scenario table: the frozen, strict pydantic base and unit-bearing types.

Split from :mod:`netswarm.config` so that tables defined next to their concept (the obstacles of
:mod:`netswarm.config.obstacles`) and the scenario that gathers them use one base without an import cycle.

Numbers are strict: a number field takes an integer or a float, never a string (``"5"``) or a boolean
(``true`` is not 1); an integer field takes no float; a boolean field only ``true`` or ``false``.
Enumerations still take their names as strings, and lists stand for tuples (TOML has no tuples).
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError

__all__ = [
    "SEED_MAX",
    "Bool",
    "Float",
    "Int",
    "NonNegativeFloat",
    "PluginConfig",
    "PositiveFloat",
    "Probability",
    "Seed",
    "Vector3",
    "_Frozen",
    "format_validation_error",
    "spelled",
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


class PluginConfig(_Frozen):
    """The base of every table a scenario names by ``kind`` (loss and latency models, built-in or a
    plug-in's; :mod:`netswarm.plugins`). A subclass declares ``kind: Literal["its_kind"] = "its_kind"``
    and its parameters, with the same strict, frozen rules as every scenario table."""

    kind: str


def spelled(value: Any) -> str:
    """How a wrongly typed input reads in an error: ``the string '5'``, ``the boolean true``."""
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"the string {value[:40]!r}"
    if isinstance(value, float):
        return f"the float {value!r}"
    if isinstance(value, int):
        return f"the integer {value}" if abs(value) < 10**30 else "an integer of over 30 digits"
    return f"a {type(value).__name__}"


# Pydantic's wording for a value of the wrong type, replaced by what the field needs and what it got.
_TYPE_RULES = {"int_type": "an integer", "int_from_float": "an integer", "float_type": "a number",
               "bool_type": "true or false", "string_type": "a string"}


def format_validation_error(err: ValidationError, *, prefix: str = "") -> str:
    """The first error as one line, ``<dotted field>: <rule>``; ``prefix`` goes before the location
    (a plug-in table's kind). A validator's ``ValueError("field: rule")`` names its field itself."""
    first = err.errors()[0]
    loc = ".".join([prefix, *(str(part) for part in first["loc"])] if prefix else
                   [str(part) for part in first["loc"]])
    msg = first["msg"]
    if first["type"] in _TYPE_RULES:
        return f"{loc or '<scenario>'}: must be {_TYPE_RULES[first['type']]}, not {spelled(first['input'])}"
    if msg.startswith("Value error, "):
        msg = msg.removeprefix("Value error, ")
        # A model validator names the field itself ("field: rule"); prefix the enclosing table.
        if ":" in msg.split(" ")[0]:
            return f"{loc + '.' if loc else ''}{msg}"
    if first["type"] == "extra_forbidden":
        msg = "unknown key"
    return f"{loc or '<scenario>'}: {msg}"
