"""Seeded target noise: a task whose jaw-frame target position carries Gaussian noise.

The noise of step ``i`` is drawn from ``numpy.random.default_rng([seed, i])``: the same seed gives the
same noise in every run and on every worker (common random numbers across the patients of a study),
whatever order the runs execute in. Only the target position is perturbed (per axis, standard deviation
``target_noise_m``); the target velocity and orientation are the task's.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from jaw_inverse.targets import StepTarget
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.tasks import Task

#: Largest target noise a study accepts (standard deviation per axis), m.
MAX_TARGET_NOISE_M = 0.005


@dataclass(frozen=True)
class NoisyTask(Task):
    """``Task`` with Gaussian noise (``target_noise_m`` per axis, m) on its target position, seeded."""

    target_noise_m: float = 0.0
    noise_seed: int = 0

    def target(self, t_s: float, h_s: float) -> StepTarget:
        """The task's target for the step from ``t_s`` with this step's noise added to its position."""
        base = super().target(t_s, h_s)
        if base.frame is None:
            raise TaskError(f'target_noise_m: task {self.name!r} has no jaw-frame target at t = {t_s} s for the noise')
        step = round(t_s / h_s)
        noise = np.random.default_rng([self.noise_seed, step]).normal(0.0, self.target_noise_m, 3)
        frame = base.frame._replace(p_m=base.frame.p_m + noise)
        return dataclasses.replace(base, frame=frame)


def with_target_noise(task: Task, target_noise_m: float, seed: int) -> Task:
    """``task`` with seeded target noise (``task`` itself if the noise is 0)."""
    if target_noise_m == 0.0:
        return task
    values = {f.name: getattr(task, f.name) for f in dataclasses.fields(Task)}
    return NoisyTask(**values, target_noise_m=target_noise_m, noise_seed=seed)
