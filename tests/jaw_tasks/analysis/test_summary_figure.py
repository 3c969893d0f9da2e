"""jaw_tasks.analysis.summary_figure: a page-wide PNG whose plotted arrays are the run's."""
from __future__ import annotations

import numpy as np
from matplotlib.image import imread

from jaw_tasks.analysis.muscle_styles import in_legend_order
from jaw_tasks.analysis.run_findings import SATURATED, TRACKING_TOLERANCE_M
from tests.support.report_cases import EXACT, LibraryRun


def _spans(flags: np.ndarray, t: np.ndarray, h: float) -> tuple[tuple[float, float], ...]:
    spans, start = [], None
    for i, flag in enumerate(flags):
        if flag and start is None:
            start = t[i]
        if not flag and start is not None:
            spans.append((start, t[i - 1] + h))
            start = None
    return tuple(spans + ([(start, t[-1] + h)] if start is not None else []))


def test_the_summary_figure_plots_the_run(runs: dict[str, LibraryRun], report) -> None:
    for run, reported in zip(runs.values(), report.runs):
        figure, lib = reported.summary_figure, run.series
        image = imread(figure.path)
        assert image.shape[1::-1] == figure.size_px == (1400, 330) and image.std() > 0.01
        t, h = lib['t_s'], lib['t_s'][1] - lib['t_s'][0]
        error_mm = 1e3 * np.sqrt(((lib['incisor_m'] - lib['target_incisor_m']) ** 2).sum(axis=1))
        np.testing.assert_allclose(figure.data['error_mm'], error_mm, atol=1e-6)
        np.testing.assert_allclose(figure.data['left_target_s'] or np.zeros((0, 2)),
                                   _spans(error_mm > 1e3 * TRACKING_TOLERANCE_M, t, h) or np.zeros((0, 2)), atol=EXACT)
        used = [n for j, n in enumerate(lib.activation_names) if lib['activation'][:, j].max() > 0.01]
        assert figure.data['names'] == tuple(in_legend_order(used))
        index = [lib.activation_names.index(n) for n in figure.data['names']]
        np.testing.assert_allclose(figure.data['activation_pct'], 100 * lib['activation'][:, index], atol=1e-7)
        saturated = {n: _spans(lib['activation'][:, j] >= SATURATED, t, h) for j, n in enumerate(lib.activation_names)}
        assert figure.data['saturated_s'].keys() == {n for n, s in saturated.items() if s}
        for name, spans in figure.data['saturated_s'].items():
            np.testing.assert_allclose(spans, saturated[name], atol=EXACT)
        if run.task.is_clench:
            k = lib.constraint_names.index('RBITE')
            np.testing.assert_allclose(figure.data['bite_achieved_N'], lib['constraint_force_N'][:, k], atol=1e-6)
            np.testing.assert_allclose(figure.data['bite_target_N'], lib['target_force_N'][:, k], atol=1e-9)
        else:
            ip_mm = 1e3 * run.incisor_body_m
            np.testing.assert_allclose(figure.data['actual_mm'], 1e3 * lib['incisor_m'] - ip_mm, atol=1e-6)
