"""jaw_tasks.ros.placement: the CPU plan puts the lock-step pair on one CPU."""
from __future__ import annotations

import pytest

from jaw_tasks.ros.graph import (
    NODE_MODULES,
)
from jaw_tasks.ros.placement import cpu_plan


@pytest.mark.parametrize(('available', 'pair', 'rest'), [({0, 1}, {0}, {1}), ({5, 2, 7}, {2}, {5, 7}), ({3}, {3}, {3})])
def test_cpu_plan_puts_the_lock_step_pair_on_one_cpu(available, pair, rest) -> None:
    plan = cpu_plan(NODE_MODULES, available)
    assert set(plan) == set(NODE_MODULES)
    assert plan['simulator'] == plan['inverse_controller'] == pair
    assert plan['recorder'] == plan['task_streamer'] == rest
