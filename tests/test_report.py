"""Tests of jaw_tasks.analysis.series and jaw_tasks.analysis.report (with report_figures and report_tables).

The bags are recorded from library runs (:class:`jaw_tasks.core.loop.Run`), written in the
graph's topic layout by :func:`record_library_run` (also used by the replay and Foxglove tests),
so every number of the report can be checked against the library's own time series of the
same run.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml
from matplotlib.image import imread
from rclpy.serialization import serialize_message

from jaw_sim.meshes import load_model_mesh
from jaw_sim.model import ModelConfig, build_model
from jaw_tasks.analysis.report import hold_from_s, write_report
from jaw_tasks.analysis.report_figures import (
    DPI,
    FIGURE_SIZE_IN,
    muscles_that_matter,
    paper_postures,
)
from jaw_tasks.analysis.series import series_from_bag
from jaw_tasks.app.paper_experiments import run_experiments
from jaw_tasks.bag.writer import BagWriter
from jaw_tasks.core import capacity
from jaw_tasks.core.capacity import CapacityCriteria, Trial
from jaw_tasks.core.errors import BagError, TaskError
from jaw_tasks.core.loop import Run, RunConfig, run_task
from jaw_tasks.core.summary import muscle_forces_N, summarize
from jaw_tasks.core.tasks import MAX_BITE_FORCE_N, Task, make_task
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.ros.graph import GraphRun, run_graph
from jaw_tasks.ros.markers import (
    FRAGMENT_MESH_NAME,
    SKULL_MESH_NAMES,
    MarkerBuilder,
    jaw_markers_cdr,
)
from jaw_tasks.ros.qos import MARKER_QOS, PUBLISHER_QOS, qos_profile_dict, time_msg
from jaw_tasks.wire.diagnostics import OK, controller_diagnostics_cdr, diagnostics_cdr
from jaw_tasks.wire.messages import (
    ACTIVATIONS,
    CLOCK,
    CONSTRAINT_FORCES,
    DIAGNOSTICS,
    GRAPH_TOPICS,
    MARKERS,
    MUSCLES,
    SIM_DIAGNOSTICS,
    STATE,
    TARGET_FORCES,
    TARGET_POSE,
    activations_cdr,
    clock_cdr,
    constraints_cdr,
    forces_cdr,
    muscles_cdr,
    odometry_cdr,
    pose_cdr,
    state_from_cdr,
    to_ns,
)

REPO = Path(__file__).resolve().parents[1]
EXACT = 1e-9
#: Columns a bag carries; the others (active tension, scar force) are NaN in a bag's series.
SHARED_COLUMNS = ('t_s', 'p_m', 'twist', 'incisor_m', 'target_p_m', 'target_incisor_m', 'activation',
                  'muscle_length_m', 'muscle_tension_N', 'constraint_force_N', 'target_force_N',
                  'position_error_m', 'orientation_error_rad', 'qp_iterations', 'qp_solve_time_s',
                  'compute_time_s', 'held')
#: Short graph runs, and how close their numbers come to the library loop's (activation %, N).
GRAPH_TASKS = {'open_to_close': {'duration_s': 0.1}, 'clench_dev15': {'duration_s': 0.1, 'force_ramp_s': 0.05}}
GRAPH_VS_LIBRARY = 1e-4
#: Marker mesh sizes of the fixture. With the first defaults (a 717 kB skull message and 218 kB fragment
#: messages) the first burst exceeds Fast DDS's 512 kB shared-memory segment, and messages
#: published in the same burst are then sometimes lost to a subscriber in another process, even
#: though they are acknowledged (seen in tests/test_replay.py; not with these sizes).
SKULL_TRIANGLES = 300
FRAGMENT_TRIANGLES = 500
#: Columns evaluated from the model at the recorded states when series_from_bag is given the model.
MODEL_COLUMNS = ('muscle_active_N', 'scar_force_N')


@dataclass(frozen=True)
class LibraryRun:
    """A library run and the bag it was recorded into."""

    task: Task
    bag: Path
    series: TimeSeries
    incisor_body_m: np.ndarray


def _qos_yaml(qos) -> str:
    return yaml.safe_dump([qos_profile_dict(qos)], sort_keys=False)


def record_library_run(task: Task, folder: Path, *, marker_every: int = 10,
                       skip: dict[str, int] | None = None, exact_start: bool = False,
                       force_targets: bool | None = None) -> LibraryRun:
    """Run ``task`` in the library and record it in the graph's topic layout (jaw_tasks.wire.messages).

    ``skip`` maps a topic to a step whose message is left out (to make a damaged bag).
    ``force_targets``: write ``/jaw/target_constraint_forces`` (default: for clenches only, as the
    task streamer does; every topic's channel is registered either way).
    ``exact_start``: the simulator starts from the state its first ``/jaw/state`` message
    decodes to (the quaternion round trip changes the start posture by ~1e-13).
    """
    run = Run(task, RunConfig())
    model, h = run.model, run.config.h_s
    first_state = odometry_cdr(run.simulator.state, model.com_body_m, 0)
    if exact_start:
        run.simulator.reset(state_from_cdr(first_state, model.com_body_m)[1])
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    skull = {name: load_model_mesh(name, SKULL_TRIANGLES) for name in SKULL_MESH_NAMES}
    markers = MarkerBuilder(model.line_names, skull_meshes=skull, target_axes_origin_m=incisor_b,
                            fragment_mesh=load_model_mesh(FRAGMENT_MESH_NAME, FRAGMENT_TRIANGLES))
    skip = skip or {}
    with BagWriter(folder) as bag:
        for topic, type_name in GRAPH_TOPICS.items():
            bag.add_topic(topic, type_name, _qos_yaml(MARKER_QOS if topic == MARKERS else PUBLISHER_QOS))

        def write(topic: str, t_ns: int, data: bytes, step: int) -> None:
            if skip.get(topic) != step:  # zero-padded to 4 bytes, as DDS delivers it to another process
                bag.write(topic, data + bytes(-len(data) % 4), t_ns)

        write(MARKERS, 0, serialize_message(markers.static_markers(time_msg(0))), -1)
        first = run.target().frame
        write(TARGET_POSE, 0, pose_cdr(first.R, first.p_m, 0), -1)
        held = 0
        for i in range(task.n_steps(h)):
            state = run.simulator.state
            t_ns = to_ns(state.t_s)
            record, control = run.step()
            next_ns = to_ns(record.t_s + h)
            held += control.held
            write(CLOCK, t_ns, clock_cdr(t_ns), i)
            write(STATE, t_ns, first_state if i == 0 else odometry_cdr(state, model.com_body_m, t_ns), i)
            write(MUSCLES, t_ns, muscles_cdr(record, model.line_names, t_ns), i)
            write(CONSTRAINT_FORCES, t_ns, constraints_cdr(record, model.constraint_names, t_ns), i)
            write(ACTIVATIONS, t_ns, activations_cdr(model.activation_names, record.activations, t_ns), i)
            write(DIAGNOSTICS, t_ns, controller_diagnostics_cdr(control, t_ns, held_steps=held, failed_steps=0,
                                                                constraint_names=model.constraint_names), i)
            target = task.target(record.t_s + h, h).frame
            write(TARGET_POSE, t_ns, pose_cdr(target.R, target.p_m, next_ns), i)
            if task.is_clench if force_targets is None else force_targets:
                write(TARGET_FORCES, t_ns, forces_cdr(task.target(record.t_s, h).constraint_forces_N, next_ns), i)
            write(SIM_DIAGNOSTICS, t_ns, diagnostics_cdr('simulator', OK, 'stepping', t_ns, {'step': i}), i)
            if i % marker_every == 0:
                frame = task.target(record.t_s, h).frame
                write(MARKERS, t_ns, jaw_markers_cdr(markers, model, record, t_ns, (frame.R, frame.p_m)), i)
    return LibraryRun(task, folder, run.builder.build(), incisor_body_m=incisor_b)


@pytest.fixture(scope='module')
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, LibraryRun]:
    """A movement and a clench, each recorded into a bag."""
    folder = tmp_path_factory.mktemp('bags')
    return {name: record_library_run(make_task(name, duration_s=0.3), folder / name)
            for name in ('open_to_close', 'clench_dev15')}


@pytest.fixture(scope='module')
def report(runs: dict[str, LibraryRun], tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp('report')
    return write_report([r.bag for r in runs.values()], out)


def _same_rotation(q1: np.ndarray, q2: np.ndarray) -> float:
    """Largest |q1 - q2| up to the sign of each quaternion."""
    return float(np.minimum(np.abs(q1 - q2).max(axis=1), np.abs(q1 + q2).max(axis=1)).max())


# --------------------------------------------------------------------------- bag series


@pytest.mark.parametrize('name', ['open_to_close', 'clench_dev15'])
def test_series_from_bag_equals_the_library_series(runs: dict[str, LibraryRun], name: str) -> None:
    run = runs[name]
    bag = series_from_bag(run.bag)
    lib = run.series
    assert bag.n == lib.n
    assert (bag.activation_names, bag.line_names, bag.constraint_names) == (
        lib.activation_names, lib.line_names, lib.constraint_names)
    for column in SHARED_COLUMNS:
        np.testing.assert_allclose(bag[column], lib[column], rtol=0, atol=EXACT, err_msg=column)
    assert _same_rotation(bag['quaternion'], lib['quaternion']) < EXACT
    assert _same_rotation(bag['target_quaternion'], lib['target_quaternion']) < EXACT
    assert bag.qp_status == lib.qp_status
    for column in MODEL_COLUMNS:
        assert np.isnan(bag[column]).all()
    with_model = series_from_bag(run.bag, build_model(run.task.model_config(ModelConfig())), h_s=1e-3)
    for column in SHARED_COLUMNS + MODEL_COLUMNS:
        np.testing.assert_allclose(with_model[column], lib[column], rtol=0, atol=EXACT, err_msg=column)


def test_series_from_bag_names_the_file_of_a_bag_missing_a_step(tmp_path: Path) -> None:
    run = record_library_run(make_task('clench_ip', duration_s=0.02, force_ramp_s=0.01), tmp_path / 'gap',
                             skip={'/jaw/muscles': 7})
    with pytest.raises(BagError, match=r'gap.*/jaw/muscles at t = 0\.007000 s'):
        series_from_bag(run.bag)
    partial = series_from_bag(run.bag, complete_steps_only=True)
    kept = np.flatnonzero(np.abs(run.series['t_s'] - 0.007) > 1e-9)
    assert partial.n == run.series.n - 1 == len(kept)
    np.testing.assert_allclose(partial['muscle_tension_N'], run.series['muscle_tension_N'][kept], atol=EXACT)


def test_a_clench_bag_without_force_targets_is_refused(tmp_path: Path) -> None:
    run = record_library_run(make_task('clench_ip', duration_s=0.02, force_ramp_s=0.01), tmp_path / 'noforce',
                             force_targets=False)
    with pytest.raises(BagError, match=r'noforce.*no messages on /jaw/target_constraint_forces, but a bite plane'):
        series_from_bag(run.bag)


# --------------------------------------------------------------------------- tables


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


# --------------------------------------------------------------------------- figures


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
        else:  # posture views: 3 panels per row, one row per posture
            assert figure.size_px[0] == 1080
            assert figure.size_px[1] == round(DPI * (3.2 * len(figure.data['poses']) + 1.0))
    assert names == {f'{n}_{k}.png' for n in ('open_to_close', 'clench_dev15')
                     for k in ('incisor', 'muscles', 'postures')} | {'paper_postures.png'}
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
        assert names == tuple(n for j, n in enumerate(lib.activation_names) if lib['activation'][:, j].max() > 0.01)
        assert names, 'a run uses some muscles'
        index = [lib.activation_names.index(n) for n in names]
        np.testing.assert_allclose(muscles.data['activation_pct'], 100 * lib['activation'][:, index], atol=1e-7)
        np.testing.assert_allclose(muscles.data['force_N'], muscle_forces_N(lib)[:, index], atol=1e-7)
        (R0, p0), (R1, p1) = postures.data['poses'].values()
        np.testing.assert_allclose(p0, lib['p_m'][0], atol=EXACT)
        np.testing.assert_allclose(p1, lib['p_m'][-1], atol=EXACT)
        np.testing.assert_allclose(R1, lib.rotation(lib.n - 1), atol=EXACT)


def test_muscles_that_matter_threshold() -> None:
    series = TimeSeries(('A', 'B', 'C'), (), ())
    series.columns['activation'] = np.array([[0.0, 0.02, 0.0], [0.005, 0.0, 0.5]])
    assert muscles_that_matter(series) == ('B', 'C')


def test_paper_postures_are_all_six() -> None:
    poses = paper_postures()
    assert list(poses) == ['REST', 'IP', 'OPEN', 'CLOSE', 'DEV15', 'DEV10']
    np.testing.assert_allclose(poses['IP'][0], np.eye(3), atol=1e-9)


# --------------------------------------------------------------------------- damaged bags


def _truncate(run: LibraryRun) -> Path:
    mcap = next(run.bag.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) // 2])
    return mcap


def _corrupt(run: LibraryRun) -> Path:
    mcap = next(run.bag.glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 64] = bytes(64)
    mcap.write_bytes(bytes(data))
    return mcap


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


def _cli(*args: str) -> subprocess.CompletedProcess:
    """``jaw-lab ARGS`` with the analysis commands, in a fresh process (as a user runs it)."""
    code = 'import sys; from jaw_tasks.app.cli import main; sys.exit(main(sys.argv[1:]))'
    env = {**os.environ, 'PYTHONPATH': f'{REPO}{os.pathsep}{os.environ.get("PYTHONPATH", "")}'}
    return subprocess.run([sys.executable, '-c', code, *args], env=env, capture_output=True, text=True, timeout=300)


def test_report_command_exit_status(runs: dict[str, LibraryRun], tmp_path: Path) -> None:
    good = runs['open_to_close'].bag
    done = _cli('report', str(good), '--out', str(tmp_path / 'ok'))
    assert done.returncode == 0, done.stderr
    assert 'report.html' in done.stdout and (tmp_path / 'ok' / 'paper_postures.png').stat().st_size > 10_000
    bad = record_library_run(make_task('clench_ip', duration_s=0.05, force_ramp_s=0.02), tmp_path / 'cut')
    mcap = _truncate(bad)
    done = _cli('report', str(good), str(bad.bag), '--out', str(tmp_path / 'partly'))
    assert done.returncode == 1
    assert str(mcap) in done.stderr and 'truncated' in done.stderr
    assert '(1 of 2 bags)' in done.stdout


# --------------------------------------------------------------------------- capacity search


@pytest.mark.parametrize('limit_N', [150.3, 5000.0, 0.5])
def test_capacity_search_brackets_then_bisects(monkeypatch: pytest.MonkeyPatch, limit_N: float) -> None:
    def fake(task_name: str, force_N: float, config=None, criteria=None, **task_options) -> Trial:
        return Trial(force_N, force_N <= limit_N, '' if force_N <= limit_N else 'too much')

    monkeypatch.setattr(capacity, 'try_clench', fake)
    found = capacity.find_capacity('clench_dev15', criteria=CapacityCriteria(resolution_N=1.0))
    assert found.trials[0].bite_force_N == 124.0  # starts at the paper's target
    if limit_N > MAX_BITE_FORCE_N:  # everything holds: capped
        assert (found.capacity_N, found.limit_N) == (MAX_BITE_FORCE_N, math.inf)
    elif limit_N < capacity.MIN_FORCE_N:  # nothing holds
        assert (found.capacity_N, found.limit_N) == (0.0, capacity.MIN_FORCE_N)
    else:
        assert found.capacity_N <= limit_N < found.limit_N <= found.capacity_N + 1.0


def test_capacity_refuses_a_movement() -> None:
    with pytest.raises(TaskError, match="'open_to_close' is not a clench"):
        capacity.find_capacity('open_to_close')


def test_held_clench_judges_force_error_and_qp(runs: dict[str, LibraryRun]) -> None:
    run = runs['clench_dev15']
    hold = run.task.force_ramp_s - 0.5e-3
    assert capacity.held_clench(run.series, run.task.bite_force_N, hold) == (True, '')
    held, reason = capacity.held_clench(run.series, 1.05 * run.task.bite_force_N, hold)
    assert not held and 'bite force off by' in reason
    assert capacity.try_clench('clench_ip', 900.0).held is False


# --------------------------------------------------------------------------- experiments


@pytest.mark.slow
@pytest.mark.ros
def test_experiments_end_to_end(tmp_path: Path) -> None:
    lines: list[str] = []
    result = run_experiments(tmp_path / 'exp', progress=lines.append)
    assert result.ok, result.failures
    assert list(result.bags) == ['rest_to_open', 'open_to_close'] + [
        f'{name}_{kind}' for name in ('clench_dev15', 'clench_dev10', 'clench_ip') for kind in ('capacity', 'paper')]
    assert [r.label for r in result.report.runs] == list(result.bags)
    for found in result.capacities:
        paper_N = make_task(found.task_name).bite_force_N
        assert found.capacity_N >= paper_N  # the paper's targets are held
        bite = {r.label: r.summary for r in result.report.runs}[f'{found.task_name}_capacity']['bite_force_N']
        assert bite['target'] == pytest.approx(found.capacity_N)
        assert bite['hold_max_abs_error'] <= 0.02 * found.capacity_N  # held through the graph too
    assert lines[0].startswith('[1/12') and str(result.report.html) in lines[-1]
    text = result.report.markdown.read_text()
    assert 'Bite-force capacity' in text and 'clench_ip_capacity' in text
    with pytest.raises(TaskError, match='not empty'):
        run_experiments(tmp_path / 'exp')
