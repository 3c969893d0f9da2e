"""jaw_tasks.analysis.report_figures: PNG sizes, and the plotted data are the run."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.image import imread

from jaw_tasks.analysis.muscle_styles import in_legend_order
from jaw_tasks.analysis.report_figures import (
    DPI,
    FIGURE_SIZE_IN,
)
from jaw_tasks.analysis.summary_figure import SUMMARY_SIZE_IN
from jaw_tasks.core.summary import muscle_forces_N
from tests.support.report_cases import (
    EXACT,
    LibraryRun,
)


def _png_size(path: Path) -> tuple[int, int]:
    image = imread(path)
    assert image.ndim == 3 and image.std() > 0.01, f'{path} is blank'
    return image.shape[1], image.shape[0]


def test_figures_are_pngs_of_the_expected_size(report) -> None:
    expected = (round(FIGURE_SIZE_IN[0] * DPI), round(FIGURE_SIZE_IN[1] * DPI))
    names = set()
    for figure in report.figures:
        assert figure.path.stat().st_size > 10_000
        assert _png_size(figure.path) == figure.size_px
        names.add(figure.path.name)
        if figure.path.name.endswith(('_incisor.png', '_muscles.png')):
            assert figure.size_px == expected
        elif figure.path.name.endswith('_summary.png'):  # the page's width
            assert figure.size_px == (round(SUMMARY_SIZE_IN[0] * DPI), round(SUMMARY_SIZE_IN[1] * DPI)) == (1400, 330)
        else:  # posture views: 3 panels per row, one row per posture
            assert figure.size_px[0] == 1080
            assert figure.size_px[1] == round(DPI * (3.2 * len(figure.data['poses']) + 1.0))
    assert names == {f'{n}_{k}.png' for n in ('open_to_close', 'clench_dev15')
                     for k in ('summary', 'incisor', 'muscles', 'postures')} | {'paper_postures.png'}
    text = report.markdown.read_text()
    assert all(f'({n})' in text for n in names)
    assert report.html.read_text().count('src="data:image/png;base64,') == len(names)


def test_plotted_data_match_the_run(runs: dict[str, LibraryRun], report) -> None:
    for run, reported in zip(runs.values(), report.runs):
        incisor, muscles, postures = reported.figures
        lib = run.series
        ip_mm = 1e3 * run.incisor_body_m
        np.testing.assert_allclose(incisor.data['t_s'], lib['t_s'], atol=EXACT)
        np.testing.assert_allclose(incisor.data['target_mm'], 1e3 * lib['target_incisor_m'] - ip_mm, atol=1e-6)
        np.testing.assert_allclose(incisor.data['actual_mm'], 1e3 * lib['incisor_m'] - ip_mm, atol=1e-6)
        np.testing.assert_allclose(incisor.data['target_mm_s'],
                                   np.gradient(1e3 * lib['target_incisor_m'], lib['t_s'], axis=0), atol=1e-3)
        names = muscles.data['names']
        used = [n for j, n in enumerate(lib.activation_names) if lib['activation'][:, j].max() > 0.01]
        assert names == tuple(in_legend_order(used))
        assert names, 'a run uses some muscles'
        index = [lib.activation_names.index(n) for n in names]
        np.testing.assert_allclose(muscles.data['activation_pct'], 100 * lib['activation'][:, index], atol=1e-7)
        np.testing.assert_allclose(muscles.data['force_N'], muscle_forces_N(lib)[:, index], atol=1e-7)
        (R0, p0), (R1, p1) = postures.data['poses'].values()
        np.testing.assert_allclose(p0, lib['p_m'][0], atol=EXACT)
        np.testing.assert_allclose(p1, lib['p_m'][-1], atol=EXACT)
        np.testing.assert_allclose(R1, lib.rotation(lib.n - 1), atol=EXACT)
