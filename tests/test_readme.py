"""Every TOML example in the README works as written: each scenario validates, fits this machine and runs
to completion (every robot arrives before ``run.max_time_s``); each sweep file validates, every point.

Running the README's full-feature scenario to completion takes 20-60 s on this project's 2-core machine,
too long for the suite: that test runs with ``NETSWARM_SLOW_TESTS=1`` (``make test-readme``); validation
and the resource check always run.
"""

from __future__ import annotations

import os
import re
import tomllib
from pathlib import Path
from typing import Any

import pytest

from netswarm.budget import check_runnable
from netswarm.config import parse_scenario
from netswarm.experiments.sweep import expand, parse_sweep

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = re.findall(r"```toml\n(.*?)```", (ROOT / "README.md").read_text(encoding="utf-8"), re.S)


def _is_sweep(data: dict[str, Any]) -> bool:
    return "seeds" in data


def test_the_readme_has_a_scenario_example_and_a_sweep_example() -> None:
    kinds = [_is_sweep(tomllib.loads(text)) for text in EXAMPLES]
    assert False in kinds and True in kinds


SCENARIOS = [t for t in EXAMPLES if not _is_sweep(tomllib.loads(t))]


@pytest.mark.parametrize("text", SCENARIOS)
def test_every_readme_scenario_validates_and_fits_this_machine(text: str) -> None:
    check_runnable(parse_scenario(tomllib.loads(text)))


@pytest.mark.skipif(os.environ.get("NETSWARM_SLOW_TESTS") != "1", reason="slow: NETSWARM_SLOW_TESTS=1")
@pytest.mark.parametrize("text", SCENARIOS)
def test_every_readme_scenario_runs_to_completion_as_written(text: str) -> None:
    from netswarm.sim import run

    scenario = parse_scenario(tomllib.loads(text))
    check_runnable(scenario)
    m = run(scenario).metrics
    assert not m.timed_out
    assert m.arrived_fraction == 1.0


@pytest.mark.parametrize("text", [t for t in EXAMPLES if _is_sweep(tomllib.loads(t))])
def test_every_readme_sweep_file_validates_every_point(text: str) -> None:
    # The README's sweep file lives in scenarios/sweeps/ ("relative to the sweep file").
    sweep = parse_sweep(tomllib.loads(text), base_dir=ROOT / "scenarios" / "sweeps")
    assert len(expand(sweep, check=check_runnable)) > 0


def test_the_readme_module_map_lists_every_module_and_no_other() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index("```\nnetswarm/\n")
    block = text[start:text.index("```", start + 4)]
    listed = set(re.findall(r"^  ([\w/]+\.py)", block, re.M))
    package = ROOT / "netswarm"
    modules = {p.relative_to(package).as_posix() for p in package.rglob("*.py")}
    # A subpackage's __init__.py may go unlisted (its docstring says what the package is); every other
    # module has its line.
    required = {m for m in modules if not m.endswith("/__init__.py")}
    assert sorted(required - listed) == [], "modules missing from the README's module map"
    assert sorted(listed - modules) == [], "the README's module map names modules that do not exist"
