"""The tests mirror the packages: ``tests/<package path>/test_<module>[_<aspect>].py`` tests ``<module>``.

Every test module below ``tests/`` (outside ``project/`` and ``support/``) must name an existing library
module, and every library module must have a test module of its own or be listed in
:data:`TESTED_ELSEWHERE` with the test modules that exercise it (through the graph, the CLI or the module
that wraps it). A new module without either fails here.
"""
from __future__ import annotations

from pathlib import Path

from tests.support.paths import REPO_ROOT

PACKAGES = ('jaw_sim', 'jaw_inverse', 'jaw_tasks')
TESTS = REPO_ROOT / 'tests'

#: Library modules without a test module of their own -> the test modules (below tests/) that exercise them.
TESTED_ELSEWHERE: dict[str, tuple[str, ...]] = {
    'jaw_sim/errors': ('jaw_sim/test_model.py',),
    'jaw_sim/config': ('jaw_sim/test_model.py', 'jaw_tasks/ros/test_parameters.py'),
    'jaw_sim/kernels': ('jaw_sim/test_evaluation.py', 'jaw_sim/test_fused.py'),
    'jaw_sim/so3_kernels': ('jaw_sim/test_rotations.py',),
    'jaw_sim/state': ('jaw_sim/test_simulator.py',),
    'jaw_inverse/errors': ('jaw_inverse/test_controller.py', 'jaw_inverse/qp/test_problem.py'),
    'jaw_inverse/kernels': ('jaw_inverse/test_targets.py', 'jaw_inverse/test_fused.py'),
    'jaw_inverse/settings': ('jaw_inverse/test_controller.py', 'jaw_tasks/ros/test_parameters.py'),
    'jaw_tasks/core/errors': ('jaw_tasks/app/test_cli.py',),
    'jaw_tasks/core/goals': ('jaw_tasks/app/test_cli.py',),
    'jaw_tasks/core/loop': ('jaw_tasks/ros/test_graph.py', 'jaw_inverse/test_controller.py'),
    'jaw_tasks/core/outputs': ('jaw_tasks/app/test_cli.py',),
    'jaw_tasks/core/config_check': ('jaw_tasks/app/test_cli_outputs.py',),
    'jaw_tasks/app/preflight': ('jaw_tasks/app/test_cli_outputs.py',),
    'jaw_tasks/core/summary': ('jaw_tasks/core/test_observations.py', 'jaw_tasks/analysis/test_report.py'),
    'jaw_tasks/io/formats': ('jaw_tasks/io/test_export.py', 'jaw_tasks/ros/test_stream_graph.py'),
    'jaw_tasks/io/poses': ('jaw_tasks/io/test_export.py', 'jaw_tasks/core/test_tracking.py',
                           'jaw_tasks/io/test_source.py'),
    'jaw_tasks/io/recording': ('jaw_tasks/io/test_c3d.py', 'jaw_tasks/io/test_trc.py'),
    'jaw_tasks/wire/diagnostics': ('jaw_tasks/ros/test_graph_bad_frames.py', 'jaw_tasks/ros/test_stream_graph.py'),
    'jaw_tasks/bag/status': ('jaw_tasks/app/test_cli.py', 'jaw_tasks/app/test_paper_experiments.py'),
    'jaw_tasks/analysis/report_tables': ('jaw_tasks/analysis/test_report.py',),
    'jaw_tasks/analysis/stream_tracking': ('jaw_tasks/ros/test_stream_graph.py',),
    'jaw_tasks/validation/muscle_sides': ('jaw_tasks/validation/test_runs_forward.py',),
    'jaw_tasks/ros/in_process': ('jaw_tasks/ros/test_graph.py', 'jaw_tasks/ros/test_stream_graph.py'),
    'jaw_tasks/ros/marker_cdr': ('jaw_tasks/ros/test_markers.py',),
    'jaw_tasks/ros/message_types': ('jaw_tasks/ros/nodes/test_recorder.py', 'jaw_tasks/bag/test_writer.py'),
    'jaw_tasks/ros/node_settings': ('jaw_tasks/ros/test_parameters.py',),
    'jaw_tasks/ros/qos': ('jaw_tasks/ros/test_graph.py', 'jaw_tasks/analysis/test_report.py'),
    'jaw_tasks/ros/stream_parameters': ('jaw_tasks/ros/test_stream_graph.py',),
    'jaw_tasks/ros/nodes/base': ('jaw_tasks/ros/test_graph.py', 'jaw_tasks/ros/test_graph_processes.py'),
    'jaw_tasks/ros/nodes/foxglove_view': ('jaw_tasks/ros/test_foxglove_relay.py',),
    'jaw_tasks/ros/nodes/simulator_markers': ('jaw_tasks/bag/test_writer_foxglove.py', 'jaw_tasks/ros/test_markers.py'),
    'jaw_tasks/ros/nodes/streamer': ('jaw_tasks/ros/test_graph.py', 'jaw_tasks/ros/test_graph_real_time.py'),
    'jaw_tasks/ros/nodes/mocap_source': ('jaw_tasks/ros/test_stream_graph.py',),
    'jaw_tasks/study/execute': ('jaw_tasks/study/test_runner.py',),
    'jaw_tasks/study/fit_report': ('jaw_tasks/study/test_fit.py',),
    'jaw_tasks/study/predictions': ('jaw_tasks/study/test_fit.py',),
    'jaw_tasks/study/report': ('jaw_tasks/study/test_runner.py',),
    'jaw_tasks/app/errors': ('jaw_tasks/app/test_cli.py',),
    'jaw_tasks/app/commands_bag': ('jaw_tasks/bag/test_repair.py',),
    'jaw_tasks/app/commands_study': ('jaw_tasks/study/test_runner.py',),
    'jaw_tasks/app/commands_validate': ('jaw_tasks/validation/test_report.py',),
}


def _library_modules() -> set[str]:
    return {p.relative_to(REPO_ROOT).with_suffix('').as_posix() for pkg in PACKAGES
            for p in (REPO_ROOT / pkg).rglob('*.py') if p.name != '__init__.py'}


def _test_modules() -> list[Path]:
    return sorted(p for p in TESTS.rglob('test_*.py') if p.relative_to(TESTS).parts[0] in PACKAGES)


def _module_under_test(test: Path, library: set[str]) -> str | None:
    """The library module that ``tests/<path>/test_<module>[_<aspect>].py`` names (longest match)."""
    rel = test.relative_to(TESTS).with_suffix('')
    name = rel.name.removeprefix('test_')
    cuts = [i for i in range(len(name), 0, -1) if i == len(name) or name[i] == '_']
    return next((m for i in cuts if (m := (rel.parent / name[:i]).as_posix()) in library), None)


def test_every_test_module_names_a_library_module() -> None:
    library = _library_modules()
    orphans = [str(t.relative_to(TESTS)) for t in _test_modules() if _module_under_test(t, library) is None]
    assert not orphans, f'test modules naming no library module: {orphans}'


def test_every_library_module_has_tests() -> None:
    library = _library_modules()
    own = {_module_under_test(t, library) for t in _test_modules()}
    untested = sorted(library - own - set(TESTED_ELSEWHERE))
    assert not untested, f'library modules with neither a test module nor a TESTED_ELSEWHERE entry: {untested}'
    stale = sorted(m for m in TESTED_ELSEWHERE if m not in library or m in own)
    assert not stale, f'TESTED_ELSEWHERE entries that are gone or now have their own test module: {stale}'
    missing = sorted({t for tests in TESTED_ELSEWHERE.values() for t in tests if not (TESTS / t).is_file()})
    assert not missing, f'TESTED_ELSEWHERE names test modules that do not exist: {missing}'
