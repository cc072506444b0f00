"""netswarm.fingerprint: the code fingerprint changes with any source edit and with nothing else."""

from __future__ import annotations

import shutil
from pathlib import Path

import netswarm
from netswarm.fingerprint import PACKAGE_ROOT, code_fingerprint, source_digest


def test_the_same_source_anywhere_has_the_same_digest(tmp_path: Path) -> None:
    copy = tmp_path / "netswarm"
    shutil.copytree(PACKAGE_ROOT, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert source_digest(copy) == source_digest(PACKAGE_ROOT)
    (copy / "notes.txt").write_text("not code", encoding="utf-8")  # only .py files count
    assert source_digest(copy) == source_digest(PACKAGE_ROOT)


def test_any_edit_to_a_source_file_changes_the_digest(tmp_path: Path) -> None:
    copy = tmp_path / "netswarm"
    shutil.copytree(PACKAGE_ROOT, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = source_digest(copy)
    target = copy / "radio" / "loss.py"
    target.write_text(target.read_text(encoding="utf-8") + "# a comment\n", encoding="utf-8")
    edited = source_digest(copy)
    assert edited != before
    # Moving a file is a change too: the path is part of the hash.
    target.rename(copy / "radio" / "loss2.py")
    assert source_digest(copy) not in (before, edited)


def test_fingerprint_names_the_version_and_the_source() -> None:
    assert code_fingerprint() == f"netswarm {netswarm.__version__} src {source_digest()}"
