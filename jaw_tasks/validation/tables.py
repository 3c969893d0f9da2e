"""Number formatting and one-level tables shared by the ``jaw-lab validate`` report sections."""
from __future__ import annotations

from collections.abc import Sequence

from jaw_tasks.analysis.findings import number
from jaw_tasks.analysis.report_tables import Table


def fmt(x: float, digits: int = 2) -> str:
    """``x`` with ``digits`` decimals (never ``-0.0``), or an en dash when it is not finite (NaN: not measured)."""
    return number(x, digits)


def flat_table(title: str, columns: tuple[str, ...], rows: Sequence[tuple[str, ...]]) -> Table:
    """A one-level :class:`~jaw_tasks.analysis.report_tables.Table`: the first column labels the rows."""
    return Table(title, tuple((c, 1) for c in columns[1:]), (columns[0],) + ('',) * (len(columns) - 1), tuple(rows))
