"""The markdown table writer (``shipcolav.report.markdown``), on strings written by hand."""

from shipcolav.report import markdown


def test_a_row_puts_each_cell_between_pipes():
    assert markdown.row(["a", 1, ""]) == "| a | 1 |  |"


def test_a_pipe_inside_a_cell_is_escaped():
    assert markdown.row(["x | y", "z"]) == "| x \\| y | z |"


def test_a_table_is_its_header_the_separator_and_its_rows():
    assert markdown.table(["claim", "verdict"], [["5.1-a", "reproduced"], ["5.2-b", "a|b"]]) == (
        "| claim | verdict |\n"
        "|---|---|\n"
        "| 5.1-a | reproduced |\n"
        "| 5.2-b | a\\|b |")


def test_a_table_without_rows_is_its_header_and_separator():
    assert markdown.table(["one"], []) == "| one |\n|---|"
