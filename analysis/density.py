"""The density tables (issue #17; :mod:`netswarm.analysis.density`), printed as Markdown from a directory of
stores::

    python analysis/density.py out/figs
"""

from __future__ import annotations

from netswarm.analysis.density import TABLES
from netswarm.analysis.stats import table_main


def main(argv: list[str] | None = None) -> int:
    return table_main(argv, __doc__ or "", "density", TABLES)


if __name__ == "__main__":
    raise SystemExit(main())
