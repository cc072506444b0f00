"""netswarm.analysis.compare and analysis/compare_tables.py: a page's tables against the tables printed
again, cell by cell."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from netswarm.analysis.compare import CellDiff, compare_tables, parse_tables

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("compare_tables", ROOT / "analysis" / "compare_tables.py")
assert _spec is not None and _spec.loader is not None
script = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(script)

PAGE = """# A page

Some prose | with a pipe that is not a table.

| channel | N | T (s) | runs |
|---|---|---|---|
| ideal | 5 | 754 ± 3 | 100 |
| ideal | 10 | 764 ± 4 | 100 |
| hello | 5 | 764 ± 4 | 100 |
| hello | 10 | 787 ± 5 | 100 |

| figure | claim |
|---|---|
| 4 | fast |
"""

PRINTED = """### fig9 (out/figs/fig9.sqlite)

| channel | N | T (s) | runs |
|---|---|---|---|
| hello | 10 | 787 ± 5 | 100 |
| hello | 5 | 764 ± 4 | 100 |
| ideal | 10 | 764 ± 4 | 100 |
| ideal | 5 | 754 ± 3 | 100 |
"""


def test_pipe_tables_are_parsed_with_their_header_rows_and_first_line() -> None:
    tables = parse_tables(PAGE)
    assert [t.header for t in tables] == [("channel", "N", "T (s)", "runs"), ("figure", "claim")]
    assert tables[0].rows[1] == ("ideal", "10", "764 ± 4", "100")
    assert [t.line for t in tables] == [5, 12]


def test_the_same_cells_in_another_row_order_are_the_same_table() -> None:
    first, summary = compare_tables(PAGE, PRINTED)
    assert first.identical and first.same_rows == 4 and first.key_columns == 2
    assert summary.unmatched and not summary.identical


def test_a_changed_cell_is_reported_with_its_row_key_and_column() -> None:
    printed = PRINTED.replace("| ideal | 10 | 764 ± 4 |", "| ideal | 10 | 765 ± 4 |")
    report = compare_tables(PAGE, printed)[0]
    assert not report.identical and report.same_rows == 3
    assert report.diffs == [CellDiff(("ideal", "10"), "T (s)", "764 ± 4", "765 ± 4")]


def test_rows_on_one_side_only_are_differences() -> None:
    printed = PRINTED.replace("| hello | 5 | 764 ± 4 | 100 |\n", "| hello | 20 | 800 ± 9 | 52 |\n")
    report = compare_tables(PAGE, printed)[0]
    assert report.page_only == [("hello", "5")] and report.printed_only == [("hello", "20")]
    assert not report.identical


def test_where_compares_only_the_rows_with_those_cells() -> None:
    printed = PRINTED.replace("| hello | 10 | 787 ± 5 |", "| hello | 10 | 999 ± 5 |")
    assert not compare_tables(PAGE, printed)[0].identical
    only_5 = compare_tables(PAGE, printed, {"N": {"5"}})[0]
    assert only_5.identical and only_5.same_rows == 2


def test_tables_of_one_header_pair_up_in_order() -> None:
    twice = PAGE + "\n" + PAGE.split("\n\n")[2] + "\n"  # the page quotes a second table of that header
    printed = PRINTED + "\n" + PRINTED.split("\n\n")[1].replace("787 ± 5", "790 ± 5") + "\n"
    first, _, second = compare_tables(twice, printed)
    assert first.identical
    assert second.diffs == [CellDiff(("hello", "10"), "T (s)", "787 ± 5", "790 ± 5")]


def test_the_script_exits_0_when_the_same_and_1_naming_each_differing_cell(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    page, printed = tmp_path / "page.md", tmp_path / "printed.md"
    page.write_text(PAGE, encoding="utf-8")
    printed.write_text(PRINTED, encoding="utf-8")
    assert script.main([str(page), str(printed)]) == 0
    out = capsys.readouterr().out
    assert "the same: 4 rows the same, 0 cells differ" in out
    assert "1 tables of the page are not in the printout (lines 12)" in out
    printed.write_text(PRINTED.replace("| 754 ± 3 |", "| 755 ± 3 |"), encoding="utf-8")
    assert script.main([str(page), str(printed)]) == 1
    assert "    ideal | 5: T (s): page '754 ± 3', printed '755 ± 3'\n" in capsys.readouterr().out


@pytest.mark.parametrize(("argv", "message"), [
    (["--where", "N"], "compare_tables: error: --where: must be COLUMN=VALUE, got 'N'\n"),
    (["--where", "=5"], "compare_tables: error: --where: must be COLUMN=VALUE, got '=5'\n"),
])
def test_a_bad_where_is_a_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         argv: list[str], message: str) -> None:
    page = tmp_path / "page.md"
    page.write_text(PAGE, encoding="utf-8")
    assert script.main([str(page), str(page), *argv]) == 2
    assert capsys.readouterr().err == message


def test_a_missing_file_or_a_printout_without_the_pages_tables_is_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    page, other = tmp_path / "page.md", tmp_path / "other.md"
    page.write_text(PAGE, encoding="utf-8")
    other.write_text("| a | b |\n|---|---|\n| 1 | 2 |\n", encoding="utf-8")
    assert script.main([str(page), str(tmp_path / "nope.md")]) == 2
    assert capsys.readouterr().err.startswith("compare_tables: error: ")
    assert script.main([str(page), str(other)]) == 2
    assert capsys.readouterr().err == "compare_tables: error: no table of the page is in the printout\n"


def test_the_reproduction_pages_fig9_table_parses_whole() -> None:
    # The page's own tables hold ± signs, bold verdicts and links: the parser must take them as they are.
    tables = parse_tables((ROOT / "docs" / "reproduction.md").read_text(encoding="utf-8"))
    fig9 = [t for t in tables if t.header[:4] == ("channel", "path", "N", "runs h / e")]
    assert len(fig9) == 1 and len(fig9[0].rows) == 24 and len(fig9[0].header) == 14
    assert {r[:3] for r in fig9[0].rows} >= {("ideal", "line", "5"), ("hello", "circle", "30")}
