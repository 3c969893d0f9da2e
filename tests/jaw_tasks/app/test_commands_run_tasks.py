"""`jaw-lab run`: the task names are the registered tasks; graph options without ROS are refused."""
from __future__ import annotations


def test_cli_task_names_are_the_registered_tasks():
    from jaw_tasks.app.commands_run import TASK_NAMES
    from jaw_tasks.core.tasks import TASKS
    assert TASK_NAMES == tuple(sorted(TASKS))


def test_cli_refuses_graph_options_without_ros(tmp_path, capsys):
    from jaw_tasks.app.cli import main
    assert main(['run', 'rest_to_open', '--no-ros', '--realtime', '--out', str(tmp_path / 'o')]) == 2
    assert '--processes and --realtime need the ROS graph' in capsys.readouterr().err
    assert main(['run', 'rest_to_open', '--no-ros', '--h-s', '0.5', '--out', str(tmp_path / 'p')]) == 2
    assert 'h_s: 0.5 is out of range' in capsys.readouterr().err
    assert main(['run', 'rest_to_open', '--clock-period-steps', '0', '--out', str(tmp_path / 'q')]) == 2
    assert '--clock-period-steps: 0 is not a whole number >= 1' in capsys.readouterr().err
    assert not (tmp_path / 'q').exists()  # refused before anything is written


def test_cli_runs_a_one_sided_task_and_refuses_activation_dynamics_in_the_graph(tmp_path, capsys):
    import json

    from jaw_tasks.app.cli import main
    from tests.support.paths import REPO_ROOT
    one_sided = str(REPO_ROOT / 'config' / 'one_sided.yaml')
    out = tmp_path / 'release'
    assert main(['run', 'clench_release', '--no-ros', '--config', one_sided, '--duration-s', '0.45',
                 '--out', str(out)]) == 0
    header = (out / 'timeseries.csv').read_text().splitlines()[0]
    assert 'constraint_force_N.RBITE' in header and 'excitation.RAT' not in header
    assert json.loads((out / 'summary.json').read_text())['status'] == 'complete'
    config = tmp_path / 'dynamics.yaml'
    config.write_text('kernel: fused\ncontroller: {activation_dynamics: first_order}\n')
    assert main(['run', 'rest_to_open', '--config', str(config), '--out', str(tmp_path / 'graph')]) == 2
    assert "controller.activation_dynamics: 'first_order' runs in the library only" in capsys.readouterr().err
    assert not (tmp_path / 'graph').exists()
    assert main(['run', 'rest_to_open', '--no-ros', '--config', str(config), '--duration-s', '0.02',
                 '--out', str(tmp_path / 'library')]) == 0
    assert 'excitation.RAT' in (tmp_path / 'library' / 'timeseries.csv').read_text().splitlines()[0]
