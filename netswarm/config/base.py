"""What every scenario table shares beyond the schema base (:mod:`netswarm.schema`): the one-line
error a bad scenario raises, and the bounds on periods.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from netswarm.schema import (
    Float,
)


class ScenarioError(ValueError):
    """A scenario that cannot be run; ``str()`` is one line naming the field and the rule."""


# The fastest control loop and HELLO rate a scenario may ask for (1 kHz). Faster cannot be meant for a
# radio-networked swarm moving at metres per second, and a run would take hours for seconds of travel.
MIN_PERIOD_S = 1e-3
Period = Annotated[Float, Field(ge=MIN_PERIOD_S)]
