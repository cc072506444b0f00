"""Scenario files at the boundary: TOML in, a validated :class:`~netswarm.config.scenario.Scenario` out,
or a one-line :class:`~netswarm.config.base.ScenarioError` naming the file.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from netswarm.config.base import ScenarioError
from netswarm.config.scenario import Scenario, parse_scenario


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The table in TOML file ``path`` (a ``what``: "scenario", "sweep file"), or a one-line
    :class:`ScenarioError` naming the file: unreadable, not UTF-8, or malformed."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise ScenarioError(f"{p}: cannot read {what} ({err.strerror})") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{p}: not a UTF-8 text file") from None
    if text.startswith("\ufeff"):
        # TOML has no byte-order mark; tomllib would only say "Invalid statement (line 1, column 1)".
        raise ScenarioError(f"{p}: starts with a UTF-8 byte-order mark (BOM); save it as UTF-8 without one")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{p}: malformed TOML ({err})") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a TOML scenario file; an empty (or comment-only) file is refused, not run as
    every default under the name "unnamed"."""
    data = read_toml(path, "scenario")
    if not data:
        raise ScenarioError(f"{path}: empty scenario (no keys or tables; every field has a default, "
                            "but a run is named and described by its file)")
    return parse_scenario(data)
