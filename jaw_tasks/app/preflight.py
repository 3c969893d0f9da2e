"""Checks the sub-commands make before anything runs or is created (a refusal is exit 2).

* :func:`require_ros`: the ROS graph needs rclpy, which the ``[ros]`` extra installs;
* :func:`make_task_checked`: a task with the command-line options it takes, or a refusal that says
  which tasks take the options given.
"""
from __future__ import annotations

import importlib.util
from collections.abc import Mapping, Sequence
from typing import Any

from jaw_tasks.core.errors import InputError, TaskError

#: The command-line option of each task option.
OPTION_FLAGS = {'bite_force_N': '--bite-force-N', 'duration_s': '--duration-s'}


def require_ros(alternative: str = '--no-ros') -> None:
    """Refuse a command that needs the ROS graph when rclpy cannot be imported.

    Parameters
    ----------
    alternative : str
        What runs without ROS (named in the message), or '' if nothing does.

    Raises
    ------
    InputError
        rclpy is not installed.
    """
    try:
        found = importlib.util.find_spec('rclpy') is not None
    except (ImportError, ValueError):  # a finder that refuses it, or a module entry without a spec
        found = False
    if not found:
        instead = f' (or {alternative})' if alternative else ''
        raise InputError(f"the ROS graph needs `pip install 'jaw_lab[ros]'`{instead}; rclpy is not installed")


def make_task_checked(name: str, model_config: Any, options: Mapping[str, float],
                      task_names: Sequence[str]) -> Any:
    """``make_task(name, model_config, **options)``; an option the task does not take is refused by name.

    Raises
    ------
    InputError
        ``name`` does not take one of ``options``; the message names the tasks of ``task_names``
        that take it.
    TaskError
        A value the task refuses (from :func:`jaw_tasks.core.tasks.make_task`).
    """
    from jaw_tasks.core.tasks import make_task  # noqa: PLC0415 - the tasks' modules when a command runs

    for option in options:
        if not _takes(make_task, name, model_config, option, options[option]):
            takers = [t for t in task_names if _takes(make_task, t, model_config, option, options[option])]
            flag = OPTION_FLAGS.get(option, option)
            raise InputError(f'{flag}: task {name} does not take it; the tasks that do: '
                             f'{", ".join(takers) or "none"}')
    return make_task(name, model_config, **options)


def _takes(make_task: Any, name: str, model_config: Any, option: str, value: float) -> bool:
    """Whether task ``name`` accepts ``option`` (a bad value still counts as accepted)."""
    try:
        make_task(name, model_config, **{option: value})
    except TaskError as err:
        return 'bad option' not in str(err)
    return True
