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
            exec(compile(block, f"{DOC.name}[block {i}]", "exec"), namespace)
        except Exception as err:
            raise AssertionError(f"docs/api.md block {i} failed: {err!r}\n{block}") from err
    out = capsys.readouterr().out
    # The error example prints the one-line message the page quotes.
    assert "radio.loss.0.bernoulli.p: Input should be less than or equal to 1" in out
    assert os.getcwd() == str(ROOT)
