"""One colour and line style per muscle, the same in every figure and report.

The paper's 13 activations (Stavness et al. 2010, Section 2.2) in three groups, each with its line
style: the closers (solid), the lateral pterygoids (dash-dot) and the openers (dashed). No two
muscles share a colour (their CIELAB distance is at least 25), so a trace reads by colour alone
and its group by its line style. The intact jaw's left muscles that the hemimandibulectomy
removed (``LAT``, ``LSM``, ...) take their right counterpart's colour, dotted.
"""
from __future__ import annotations

from dataclasses import dataclass

from jaw_tasks.core.errors import TaskError

#: Group -> (line style, its muscles in the order they are listed in legends).
GROUPS: dict[str, tuple[str, tuple[str, ...]]] = {
    'closers': ('-', ('RAT', 'RMT', 'RPT', 'RDM', 'RSM', 'RMP')),
    'lateral': ('-.', ('RSP', 'RIP')),
    'openers': ('--', ('RMY', 'RGH', 'LGH', 'RDI', 'LDI')),
}
#: Muscle -> colour (13 distinct colours).
COLORS: dict[str, str] = {
    'RAT': '#1f77b4', 'RMT': '#ff7f0e', 'RPT': '#2ca02c', 'RDM': '#d62728', 'RSM': '#9467bd', 'RMP': '#8c564b',
    'RSP': '#e377c2', 'RIP': '#7f7f7f',
    'RMY': '#bcbd22', 'RGH': '#17becf', 'LGH': '#393b79', 'RDI': '#000000', 'LDI': '#ff00ff',
}
#: Line style of an intact-model left muscle drawn in its right counterpart's colour.
MIRRORED_STYLE = ':'


@dataclass(frozen=True)
class MuscleStyle:
    """How a muscle's trace is drawn: ``color`` (hex), ``linestyle`` (Matplotlib) and its ``group``."""

    color: str
    linestyle: str
    group: str


def muscle_style(name: str) -> MuscleStyle:
    """The style of activation ``name`` (a paper code such as ``RSP``, any case).

    Raises
    ------
    TaskError
        ``name`` is neither one of the paper's 13 muscles nor a left muscle whose right
        counterpart is.
    """
    code = name.upper()
    for group, (linestyle, members) in GROUPS.items():
        if code in members:
            return MuscleStyle(COLORS[code], linestyle, group)
    mirror = 'R' + code[1:]
    if code.startswith('L'):
        for group, (_, members) in GROUPS.items():
            if mirror in members:
                return MuscleStyle(COLORS[mirror], MIRRORED_STYLE, group)
    raise TaskError(f'muscle {name!r} has no style; known muscles: {list(COLORS)} and their left counterparts')


def in_legend_order(names: tuple[str, ...] | list[str]) -> list[str]:
    """``names`` sorted by group (closers, lateral, openers), then by the group's order.

    Raises
    ------
    TaskError
        A name has no style (:func:`muscle_style`).
    """
    order = [code for _, members in GROUPS.values() for code in members]

    def key(name: str) -> tuple[int, int]:
        mirrored = muscle_style(name).linestyle == MIRRORED_STYLE
        return (order.index('R' + name.upper()[1:] if mirrored else name.upper()), mirrored)

    return sorted(names, key=key)
