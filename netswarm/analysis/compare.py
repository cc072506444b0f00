"""Does a re-run reproduce a page? Markdown tables of a page against the same tables printed again.

The pages quote tables that the table scripts print from sweep stores (``analysis/fidelity.py``,
``analysis/robustness.py``). Runs are deterministic, so a store made again by code with the same
simulation prints the same cells, and a cell that differs is a run that differs (or a store with other
seeds). This module finds, for every table of the page, the table printed again with the same header row,
matches their rows by their key (the fewest leading cells that tell the printed table's rows apart:
channel, path and N for Fig. 9), and reports every cell that differs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["CellDiff", "Table", "TableReport", "compare_tables", "parse_tables"]


@dataclass(frozen=True)
class Table:
    """One Markdown table: its header cells and its rows (each a tuple of cells, stripped)."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    line: int  # where it starts in its text (1-based), to name it in a report


@dataclass(frozen=True)
class CellDiff:
    key: tuple[str, ...]
    column: str
    page: str
    printed: str


@dataclass
class TableReport:
    """How one table of the page compares with the printed table of the same header."""

    table: Table
    key_columns: int = 0
    same_rows: int = 0
    diffs: list[CellDiff] = field(default_factory=list)
    page_only: list[tuple[str, ...]] = field(default_factory=list)
    printed_only: list[tuple[str, ...]] = field(default_factory=list)
    unmatched: bool = False  # no printed table has this header

    @property
    def identical(self) -> bool:
        """Matched, and every row of each side found on the other with the same cells."""
        return not (self.unmatched or self.diffs or self.page_only or self.printed_only)


def _cells(line: str) -> tuple[str, ...]:
    return tuple(c.strip() for c in line.strip().strip("|").split("|"))


def _is_rule(cells: tuple[str, ...]) -> bool:
    return all(c and set(c) <= set("-: ") for c in cells)


def parse_tables(text: str) -> list[Table]:
    """Every pipe table of ``text``: a header row, a rule row (``|---|``), then rows of as many cells."""
    lines = text.splitlines()
    tables: list[Table] = []
    i = 0
    while i + 1 < len(lines):
        head, rule = lines[i], lines[i + 1]
        if head.lstrip().startswith("|") and rule.lstrip().startswith("|") and _is_rule(_cells(rule)):
            header = _cells(head)
            rows: list[tuple[str, ...]] = []
            j = i + 2
            while j < len(lines) and lines[j].lstrip().startswith("|"):
                cells = _cells(lines[j])
                if len(cells) != len(header):
                    break
                rows.append(cells)
                j += 1
            tables.append(Table(header, tuple(rows), i + 1))
            i = j
        else:
            i += 1
    return tables


def _key_columns(rows: tuple[tuple[str, ...], ...], width: int) -> int:
    """The fewest leading cells that tell ``rows`` apart (all of them if nothing fewer does)."""
    for k in range(1, width + 1):
        if len({r[:k] for r in rows}) == len(rows):
            return k
    return width


def _row_filter(header: tuple[str, ...], where: dict[str, set[str]]) -> Callable[[tuple[str, ...]], bool]:
    cols = [(header.index(c), vals) for c, vals in where.items() if c in header]
    return lambda row: all(row[i] in vals for i, vals in cols)


def compare_tables(page: str, printed: str,
                   where: dict[str, set[str]] | None = None) -> list[TableReport]:
    """For every table of ``page``: the cells that differ from the table of ``printed`` with the same
    header (the page's second table of a header against the second printed one, and so on), matched row
    by row by key. ``where`` keeps only the rows whose cell in each named column is one of its values
    (a table without such a column is compared whole)."""
    printed_by_header: dict[tuple[str, ...], list[Table]] = {}
    for t in parse_tables(printed):
        printed_by_header.setdefault(t.header, []).append(t)
    seen: dict[tuple[str, ...], int] = {}
    reports: list[TableReport] = []
    for table in parse_tables(page):
        report = TableReport(table)
        reports.append(report)
        nth = seen[table.header] = seen.get(table.header, -1) + 1
        candidates = printed_by_header.get(table.header, [])
        if nth >= len(candidates):
            report.unmatched = True
            continue
        other = candidates[nth]
        k = report.key_columns = _key_columns(other.rows, len(table.header))
        keep = _row_filter(table.header, where or {})
        theirs = {r[:k]: r for r in other.rows if keep(r)}
        mine = {r[:k]: r for r in table.rows if keep(r)}
        for key, row in mine.items():
            if key not in theirs:
                report.page_only.append(key)
                continue
            cells = [CellDiff(key, col, a, b)
                     for col, a, b in zip(table.header, row, theirs[key], strict=True) if a != b]
            report.diffs.extend(cells)
            report.same_rows += not cells
        report.printed_only.extend(key for key in theirs if key not in mine)
    return reports
