"""jaw_tasks.validation.tables: formatting and one-level tables of the validate report."""
from __future__ import annotations

from jaw_tasks.validation.tables import flat_table, fmt


def test_fmt_marks_what_was_not_measured():
    assert fmt(1.23456) == '1.23' and fmt(1.23456, 3) == '1.235' and fmt(float('nan')) == '–'


def test_flat_table_renders_its_rows_under_their_columns():
    md = flat_table('T', ('run', 'RMS mm', 'r'), [('a', '0.10', '0.999'), ('b', '1.00', '–')]).markdown()
    lines = md.splitlines()
    assert lines[0] == '### T'
    assert '| run | RMS mm | r |' in lines and '| a | 0.10 | 0.999 |' in lines and '| b | 1.00 | – |' in lines
