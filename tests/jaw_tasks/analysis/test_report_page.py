"""jaw_tasks.analysis.report_page in a real browser: every run's findings are in the first 1400 x 900 px screen."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from jaw_tasks.analysis.report import ReportResult, write_report
from jaw_tasks.analysis.report_page import run_anchor
from tests.support.chromium import WINDOW_PX, element_boxes, screenshot
from tests.support.report_cases import LibraryRun

#: As many runs as ``jaw-lab experiments`` reports: two movements and two clenches per posture.
EXPERIMENT_LABELS = ('rest_to_open', 'open_to_close', 'clench_dev15_capacity', 'clench_dev15_paper',
                     'clench_dev10_capacity', 'clench_dev10_paper', 'clench_ip_capacity', 'clench_ip_paper')


@pytest.fixture(scope='module')
def experiments_report(runs: dict[str, LibraryRun], tmp_path_factory: pytest.TempPathFactory) -> ReportResult:
    """A report the size of the experiments': eight runs (the two recorded bags, each four times) and capacities."""
    movement, clench = runs['open_to_close'].bag, runs['clench_dev15'].bag
    bags = [movement, movement] + [clench] * 6
    capacities = {f'clench_{p}': (150.0 + k, 151.0 + k) for k, p in enumerate(('dev15', 'dev10', 'ip'))}
    return write_report(bags, tmp_path_factory.mktemp('experiments_report'), labels=EXPERIMENT_LABELS,
                        capacities_N=capacities)


def test_every_run_s_findings_are_in_the_first_screen(experiments_report: ReportResult) -> None:
    width, boxes = element_boxes(experiments_report.html, '[data-finding]')
    assert width == WINDOW_PX[0]
    by_group: dict[str, list[dict]] = {}
    for box in boxes:
        by_group.setdefault(box['group'], []).append(box)
    assert set(EXPERIMENT_LABELS) | {'Bite-force capacity per posture'} == set(by_group)
    for run in experiments_report.runs:
        lines = by_group[run.label]
        assert [b['text'].lstrip('⚠✖ ') for b in lines] == [f.text for f in run.findings]
        assert all(b['bottom'] <= WINDOW_PX[1] and b['right'] <= WINDOW_PX[0] for b in lines), (run.label, lines)
    assert max(b['bottom'] for b in by_group['Bite-force capacity per posture']) <= WINDOW_PX[1]


def test_the_run_sections_follow_the_findings_and_link_from_them(experiments_report: ReportResult) -> None:
    _, sections = element_boxes(experiments_report.html, 'details.run')
    _, findings = element_boxes(experiments_report.html, '[data-finding]')
    assert len(sections) == len(EXPERIMENT_LABELS)
    assert min(s['top'] for s in sections) > max(f['bottom'] for f in findings)
    page = experiments_report.html.read_text(encoding='utf-8')
    for label in EXPERIMENT_LABELS:
        assert page.count(f'href="#{run_anchor(label)}"') == 2  # from the contents and from the findings
        assert page.count(f'id="{run_anchor(label)}"') == 1


def test_a_screenshot_of_the_first_screen_shows_the_findings(experiments_report: ReportResult,
                                                              tmp_path: Path) -> None:
    png = screenshot(experiments_report.html, tmp_path / 'first_screen.png')
    image = imread(png)
    assert image.shape[:2] == (WINDOW_PX[1], WINDOW_PX[0])
    _, boxes = element_boxes(experiments_report.html, '.findings')
    (findings,) = boxes
    top, bottom = round(findings['top']), round(min(findings['bottom'], WINDOW_PX[1]))
    band = image[top:bottom, :, :3]
    assert band.std() > 0.05, 'the findings band of the screenshot is blank'
    assert np.mean(band.min(axis=2) < 0.3) > 0.01, 'no text drawn in the findings band'
