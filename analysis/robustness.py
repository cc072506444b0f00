"""The protocol-robustness tables (issue #13): travel start, staleness, and the leader case under loss
(:mod:`netswarm.analysis.robustness`), printed as Markdown from a directory of stores::

    python analysis/robustness.py out/figs > /tmp/robustness.md
"""

from __future__ import annotations

from netswarm.analysis.robustness import TABLES
from netswarm.analysis.stats import table_main


def main(argv: list[str] | None = None) -> int:
    return table_main(argv, __doc__ or "", "robustness", TABLES)


if __name__ == "__main__":
    raise SystemExit(main())
