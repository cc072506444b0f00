"""docs/api.md's examples are the API's contract: each runs, in order, as a reader would paste them."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "api.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.DOTALL)


def test_api_page_has_examples() -> None:
    assert len(_blocks()) >= 4


def test_api_page_examples_run_in_order(monkeypatch: pytest.MonkeyPatch,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(ROOT)  # the page's paths are relative to the repository's root
    namespace: dict[str, object] = {"__name__": "api_docs"}
    for i, block in enumerate(_blocks()):
        try:
            exec(compile(block, f"{DOC.name}[block {i}]", "exec", dont_inherit=True), namespace)
        except Exception as err:
            raise AssertionError(f"docs/api.md block {i} failed: {err!r}\n{block}") from err
    out = capsys.readouterr().out
    # The error example prints the one-line message the page quotes.
    assert "radio.loss.0.bernoulli.p: Input should be less than or equal to 1" in out
    assert os.getcwd() == str(ROOT)


def test_plugins_page_example_registers_and_runs() -> None:
    from netswarm.config import parse_scenario
    from netswarm.plugins import LOSS_MODELS
    from netswarm.sim import run

    text = (ROOT / "docs" / "plugins.md").read_text(encoding="utf-8")
    block = re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)[0]
    namespace: dict[str, object] = {"__name__": "plugins_docs"}
    exec(compile(block, "plugins.md[block 0]", "exec", dont_inherit=True), namespace)
    LOSS_MODELS.register(namespace["PLUGIN"])  # type: ignore[arg-type]
    try:
        sc = parse_scenario({"name": "b", "swarm": {"n_robots": 3}, "path": {"length_m": 600.0},
                             "radio": {"loss": [{"kind": "blackout", "p": 0.5}]}})
        r = run(sc, 1)
        assert 0.4 < r.counters.lost_channel / r.counters.in_range < 0.6
    finally:
        LOSS_MODELS._plugins.pop("blackout")
