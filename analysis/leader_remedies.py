"""The remedies for the paper's leader case (each alone, and both) against its own rules, on the same seeds
(:mod:`netswarm.analysis.remedies`), printed as Markdown from a directory of stores::

    python analysis/leader_remedies.py out/figs > /tmp/remedies.md
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from netswarm.analysis.remedies import REMEDIES, table
from netswarm.analysis.stats import load_store


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="leader_remedies", description=(__doc__ or "").splitlines()[0])
    ap.add_argument("stores", type=Path, help="directory holding fig9.sqlite and the remedies' stores")
    stores = ap.parse_args(argv).stores
    fig9 = stores / "fig9.sqlite"
    if not fig9.is_file():
        print(f"leader_remedies: error: no store at {fig9}", file=sys.stderr)
        return 2
    paper = load_store(fig9)
    for name, label in REMEDIES:
        path = stores / f"{name}.sqlite"
        if not path.is_file():
            print(f"({name}: no store at {path})", file=sys.stderr)
            continue
        print(f"### {label} ({path}) against the paper's rule ({fig9})\n")
        print(table(paper, load_store(path)))
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
