"""Compare a page's Markdown tables with the same tables printed again from the stores.

    python analysis/fidelity.py out/figs > /tmp/fidelity.md
    python analysis/compare_tables.py docs/reproduction.md /tmp/fidelity.md [--where N=5 --where N=10]

Each table of the page is matched with the printed table of the same header row, its rows by their key
(the fewest leading cells that tell the printed rows apart); every cell that differs is listed. Tables
the page has and the printout does not (the summary, tables of other scripts) are named and skipped.
``--where COLUMN=VALUE`` (repeatable; a column named again takes any of its values) compares only those
rows. Exit status 0 when every matched table is the same, 1 when a cell or a row differs, 2 on bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from netswarm.analysis.compare import compare_tables


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="compare_tables", description=(__doc__ or "").splitlines()[0])
    ap.add_argument("page", type=Path, help="the page (Markdown) whose tables are checked")
    ap.add_argument("printed", type=Path, help="the tables printed again (a file; '-' for stdin)")
    ap.add_argument("--where", action="append", default=[], metavar="COLUMN=VALUE",
                    help="compare only rows with this cell (repeatable)")
    args = ap.parse_args(argv)
    where: dict[str, set[str]] = {}
    for item in args.where:
        column, sep, value = item.partition("=")
        if not sep or not column.strip():
            print(f"compare_tables: error: --where: must be COLUMN=VALUE, got {item!r}", file=sys.stderr)
            return 2
        where.setdefault(column.strip(), set()).add(value.strip())
    try:
        page = args.page.read_text(encoding="utf-8")
        printed = sys.stdin.read() if str(args.printed) == "-" else args.printed.read_text(encoding="utf-8")
    except OSError as err:
        print(f"compare_tables: error: {err.filename}: {err.strerror}", file=sys.stderr)
        return 2
    reports = compare_tables(page, printed, where)
    matched = [r for r in reports if not r.unmatched]
    for r in matched:
        head = f"{args.page}:{r.table.line} ({' | '.join(r.table.header[:4])} ...)"
        verdict = "the same" if r.identical else "DIFFERS"
        print(f"{head}: {verdict}: {r.same_rows} rows the same, {len(r.diffs)} cells differ"
              + (f", {len(r.page_only)} rows only on the page" if r.page_only else "")
              + (f", {len(r.printed_only)} rows only printed" if r.printed_only else ""))
        for d in r.diffs:
            print(f"    {' | '.join(d.key)}: {d.column}: page {d.page!r}, printed {d.printed!r}")
        for key in r.page_only:
            print(f"    only on the page: {' | '.join(key)}")
        for key in r.printed_only:
            print(f"    only printed: {' | '.join(key)}")
    skipped = [str(r.table.line) for r in reports if r.unmatched]
    if skipped:
        print(f"{len(skipped)} tables of the page are not in the printout (lines {', '.join(skipped)})")
    if not matched:
        print("compare_tables: error: no table of the page is in the printout", file=sys.stderr)
        return 2
    return 0 if all(r.identical for r in matched) else 1


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:  # the listing piped into head: stop quietly, as diff does
        sys.stderr.close()
        sys.exit(1)
