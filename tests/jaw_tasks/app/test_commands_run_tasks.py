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
