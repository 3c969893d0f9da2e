"""jaw_tasks.analysis.report: the report of recorded runs equals their summaries; damaged bags named."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from jaw_tasks.analysis.report import hold_from_s, write_report
from jaw_tasks.analysis.report_figures import (
    muscles_that_matter,
    paper_postures,
)
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.summary import summarize
from jaw_tasks.core.tasks import make_task
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.ros.graph import GraphRun, run_graph
from tests.support.report_cases import (
    EXACT,
    LibraryRun,
    _truncate,
    record_library_run,
)

#: Short graph runs, and how close their numbers come to the library loop's (activation %, N).
GRAPH_TASKS = {'open_to_close': {'duration_s': 0.1}, 'clench_dev15': {'duration_s': 0.1, 'force_ramp_s': 0.05}}


GRAPH_VS_LIBRARY = 1e-4


def _assert_same_numbers(got: dict, expected: dict, ignore: tuple[str, ...], path: str = '', *,
                         atol: float = EXACT) -> None:
    assert set(got) == set(expected), path
    for key, value in expected.items():
        if key in ignore:
            continue
        if isinstance(value, dict):
            _assert_same_numbers(got[key], value, ignore, f'{path}.{key}', atol=atol)
        else:
            assert got[key] == pytest.approx(value, abs=atol), f'{path}.{key}'


@pytest.fixture(scope='module')
def graph_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, GraphRun]:
    """A movement and a clench recorded by the ROS graph (one process, lock-step)."""
    folder = tmp_path_factory.mktemp('graph')
    return {name: run_graph(name, RunConfig(), folder / name, task_options=options, timeout_s=120)
            for name, options in GRAPH_TASKS.items()}


def _corrupt(run: LibraryRun) -> Path:
    mcap = next(run.bag.glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 64] = bytes(64)
    mcap.write_bytes(bytes(data))
    return mcap


def test_report_numbers_equal_the_summary_of_the_library_series(runs: dict[str, LibraryRun], report) -> None:
    assert report.ok
    by_label = {r.label: r for r in report.runs}
    assert list(by_label) == list(runs)
    for name, run in runs.items():
        reported = by_label[name]
        task = run.task
        if task.is_clench:  # the hold starts with the first step after the ramp
            assert abs(reported.hold_from_s - (task.force_ramp_s - 0.5e-3)) < EXACT
        else:
            assert reported.hold_from_s is None
        expected = summarize(run.series, hold_from_s=reported.hold_from_s)
        _assert_same_numbers(reported.summary, expected, ignore=('median_compute_time_s',))
        assert ('bite_force_N' in reported.summary) == task.is_clench


@pytest.mark.ros
def test_report_of_graph_bags_equals_their_runs(graph_runs: dict[str, GraphRun], tmp_path: Path) -> None:
    result = write_report([run.bag_path for run in graph_runs.values()], tmp_path / 'report', labels=list(graph_runs))
    assert result.ok and [r.label for r in result.runs] == list(graph_runs)
    for (name, run), reported in zip(graph_runs.items(), result.runs):
        assert run.exit_status == 0, run.errors
        # the graph's own series of the run (jaw_tasks.ros.graph rebuilds it from the same bag)
        _assert_same_numbers(reported.summary, summarize(run.series, hold_from_s=reported.hold_from_s),
                             ignore=('median_compute_time_s',))
        # the library loop: equal up to the QP's sensitivity to the quaternion rounding of the
        # messages (peak times of muscles that stay near 0 are arbitrary)
        library = run_task(make_task(name, **GRAPH_TASKS[name]))
        _assert_same_numbers(reported.summary, summarize(library, hold_from_s=reported.hold_from_s),
                             ignore=('median_compute_time_s', 't_s'), atol=GRAPH_VS_LIBRARY)


def test_tables_show_each_bag_as_a_column_group(runs: dict[str, LibraryRun], report) -> None:
    text = report.markdown.read_text()
    page = report.html.read_text()
    for name, run in runs.items():
        summary = summarize(run.series, hold_from_s=hold_from_s(run.series))
        assert f'<th colspan="6">{name}</th>' in page
        for muscle, values in summary['muscles'].items():
            cells = [f'{values[p][k]:.1f}' for p in ('start', 'peak', 'end') for k in ('activation_pct', 'force_N')]
            rows = [line for line in text.splitlines() if line.startswith(f'| {muscle} |')]
            assert any(' | '.join(cells) in row for row in rows), (name, muscle)
        for axis, error_mm in summary['incisor_error_mm']['mean_abs'].items():
            row = next(line for line in text.splitlines() if line.startswith(f'| {axis} |'))
            assert f'{error_mm:.3f}' in row
    bite = summarize(runs['clench_dev15'].series, hold_from_s=0.1995)['bite_force_N']
    row = next(line for line in text.splitlines() if line.startswith('| achieved, hold mean (N) |'))
    assert row == f'| achieved, hold mean (N) | {bite["hold_mean"]:.2f} |'
    assert 'clench_dev15: N' in text and 'open_to_close: N' not in text


def test_summary_json_holds_the_numbers(report) -> None:
    data = json.loads(report.summary_json.read_text())
    assert data['status'] == 'complete'
    for run in report.runs:
        _assert_same_numbers(data['runs'][run.label]['muscles'], run.summary['muscles'], ignore=())


def test_muscles_that_matter_threshold() -> None:
    series = TimeSeries(('A', 'B', 'C'), (), ())
    series.columns['activation'] = np.array([[0.0, 0.02, 0.0], [0.005, 0.0, 0.5]])
    assert muscles_that_matter(series) == ('B', 'C')


def test_paper_postures_are_all_six() -> None:
    poses = paper_postures()
    assert list(poses) == ['REST', 'IP', 'OPEN', 'CLOSE', 'DEV15', 'DEV10']
    np.testing.assert_allclose(poses['IP'][0], np.eye(3), atol=1e-9)


@pytest.mark.parametrize('damage, what', [(_truncate, 'truncated'), (_corrupt, 'damaged')])
def test_a_damaged_bag_is_named_and_the_rest_is_reported(runs: dict[str, LibraryRun], tmp_path: Path, damage,
                                                        what: str, capsys: pytest.CaptureFixture[str]) -> None:
    bad = record_library_run(make_task('clench_ip', duration_s=0.05, force_ramp_s=0.02), tmp_path / 'bad_bag')
    mcap = damage(bad)
    good = runs['open_to_close'].bag
    result = write_report([good, bad.bag], tmp_path / 'out')
    assert not result.ok
    assert [r.label for r in result.runs] == ['open_to_close']
    message = result.errors[bad.bag]
    assert str(mcap) in message and what in message
    err = capsys.readouterr().err
    assert str(mcap) in err and what in err
    for page in (result.markdown, result.html):
        text = page.read_text()
        assert 'Errors' in text and str(mcap) in text
        assert 'open_to_close' in text
    assert (tmp_path / 'out' / 'open_to_close_incisor.png').stat().st_size > 0
