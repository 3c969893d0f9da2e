"""jaw_tasks.analysis.muscle_styles: 13 colours a reader tells apart, a line style per group, one style per muscle."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from matplotlib.colors import to_rgb

from jaw_sim.model import build_model
from jaw_tasks.analysis.muscle_styles import COLORS, GROUPS, MIRRORED_STYLE, in_legend_order, muscle_style
from jaw_tasks.core.errors import TaskError

#: CIELAB distance below which two colours are easily confused (a just-noticeable difference is ~2.3).
MIN_DELTA_E = 25.0


def _lab(color: str) -> np.ndarray:
    """sRGB (D65) -> CIE L*a*b*, from the standard's formulas."""
    rgb = np.array(to_rgb(color))
    linear = np.where(rgb > 0.04045, ((rgb + 0.055) / 1.055) ** 2.4, rgb / 12.92)
    xyz = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]) @ linear
    f = [v ** (1 / 3) if v > (6 / 29) ** 3 else v / (3 * (6 / 29) ** 2) + 4 / 29
         for v in xyz / np.array([0.95047, 1.0, 1.08883])]
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


def test_every_muscle_of_the_model_has_its_own_colour_and_its_group_s_line_style() -> None:
    names = build_model().activation_names
    assert len(names) == 13
    styles = {n: muscle_style(n) for n in names}
    assert len({s.color for s in styles.values()}) == 13
    for (a, sa), (b, sb) in itertools.combinations(styles.items(), 2):
        assert np.linalg.norm(_lab(sa.color) - _lab(sb.color)) >= MIN_DELTA_E, (a, b)
    for group, (linestyle, members) in GROUPS.items():
        assert {n for n, s in styles.items() if s.group == group} == set(members)
        assert {s.linestyle for n, s in styles.items() if n in members} == {linestyle}
    assert len({ls for ls, _ in GROUPS.values()}) == len(GROUPS)
    assert set(COLORS) == set(names)


def test_intact_left_muscles_take_their_counterpart_s_colour_dotted_and_others_are_refused() -> None:
    left = muscle_style('lat')
    assert (left.color, left.linestyle, left.group) == (COLORS['RAT'], MIRRORED_STYLE, 'closers')
    assert muscle_style('LDI').linestyle == '--'  # a muscle of the hemimandibulectomy model keeps its own
    with pytest.raises(TaskError, match="muscle 'XYZ' has no style"):
        muscle_style('XYZ')
    assert in_legend_order(['LDI', 'RSP', 'LAT', 'RAT']) == ['RAT', 'LAT', 'RSP', 'LDI']
