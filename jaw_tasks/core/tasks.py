"""The paper's tasks: hinge movements between postures and unilateral clenches; two that need contact to open.

Each task is a start posture, a 6-DOF target trajectory and, for clenches, a bite-force target
on the right-molar bite plane (ramped in with the quintic profile, then held). Tasks are built
by registered factories (:data:`TASKS`), so adding one is a few lines.

Beyond the paper (one-sided constraints, ``docs/tasks.md``): ``wide_open`` (CLOSE -> OPEN as a hinge,
then OPEN -> WIDE, where the condyle slides forward off the posterior wall from the second leg's start)
and ``clench_release`` (the IP clench, the bite force ramped back to zero, then the teeth separate to
CLOSE).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from jaw_inverse.targets import StepTarget
from jaw_sim.config import check_range
from jaw_sim.model import ModelConfig
from jaw_tasks.core.errors import InputError, TaskError
from jaw_tasks.core.postures import Posture, posture
from jaw_tasks.core.trajectories import ChainedTrajectory, PoseTrajectory, quintic
from jaw_tasks.core.wide_open import wide_posture

#: Movement duration of the hinge tasks (paper: 0.5 s).
MOVE_DURATION_S = 0.5
#: Bite-force targets of the paper's clenches, N (data package, ``inverse_solver_paper``).
PAPER_BITE_FORCE_N = {'DEV15': 124.0, 'DEV10': 111.0, 'IP': 25.0}
BITE_CONSTRAINT = 'RBITE'
#: Largest bite-force target a task accepts, N.
MAX_BITE_FORCE_N = 1000.0
#: ``wide_open``: the hinge leg CLOSE -> OPEN, the translating leg OPEN -> WIDE, the hold at WIDE, s.
WIDE_OPEN_LEGS_S = (0.4, 0.4, 0.1)
#: ``clench_release``: ramp in, hold, ramp out (the force ramps), then separate to CLOSE and hold, s.
CLENCH_RELEASE_PHASES_S = (0.2, 0.2, 0.2, 0.2, 0.1)


@dataclass(frozen=True)
class Task:
    """A movement or clench to track.

    Parameters
    ----------
    name : str
        Task name, e.g. ``'rest_to_open'`` or ``'clench_dev15'``.
    start : Posture
        Initial posture (at rest).
    trajectory : PoseTrajectory
        6-DOF target of the jaw frame.
    duration_s : float
        Length of the run, s.
    bite_force_N : float
        Target bite force on ``RBITE``, N (0: no bite plane, no force target).
    force_ramp_s : float
        Time over which the force target rises (quintic) to ``bite_force_N``, s.
    """

    name: str
    start: Posture
    trajectory: PoseTrajectory | ChainedTrajectory
    duration_s: float
    bite_force_N: float = 0.0
    force_ramp_s: float = 0.2

    @property
    def is_clench(self) -> bool:
        """True if the task has a bite-force target."""
        return self.bite_force_N > 0

    def model_config(self, base: ModelConfig) -> ModelConfig:
        """``base`` with the bite plane added when the task clenches."""
        return dataclasses.replace(base, bite_planes=(BITE_CONSTRAINT,) if self.is_clench else ())

    def n_steps(self, h_s: float) -> int:
        """Number of steps of the run at step ``h_s``.

        Raises
        ------
        InputError
            The run would have no step (``duration_s`` shorter than half a step).
        """
        n = round(self.duration_s / h_s)
        if n < 1:
            raise InputError(f'duration_s: {self.duration_s!r} s is shorter than one step (h_s = {h_s!r} s)')
        return n

    def bite_target_N(self, t_s: float) -> float:
        """Bite-force target at ``t_s``, N."""
        ramp = quintic(t_s / self.force_ramp_s) if self.force_ramp_s > 0 else 1.0
        return self.bite_force_N * ramp

    def target(self, t_s: float, h_s: float) -> StepTarget:
        """Controller target for the step ``[t_s, t_s + h_s]``."""
        forces = {BITE_CONSTRAINT: self.bite_target_N(t_s + h_s)} if self.is_clench else {}
        return StepTarget(frame=self.trajectory.frame_target(t_s, h_s), constraint_forces_N=forces)


def movement(name: str, start: str, end: str, model_config: ModelConfig, duration_s: float = MOVE_DURATION_S) -> Task:
    """A quintic 6-DOF movement from posture ``start`` to ``end``."""
    a, b = posture(start, model_config), posture(end, model_config)
    return Task(name, a, PoseTrajectory(a, b, check_range('duration_s', duration_s, 0.0, lo_open=True)),
                duration_s)


def clench(at: str | Posture, model_config: ModelConfig, bite_force_N: float | None = None, duration_s: float = 0.5,
           force_ramp_s: float = 0.2) -> Task:
    """Hold posture ``at`` (a name, or any posture) while producing ``bite_force_N`` (default: the paper's target)."""
    held = at if isinstance(at, Posture) else posture(at, model_config)
    force = PAPER_BITE_FORCE_N.get(held.name, 50.0) if bite_force_N is None else bite_force_N
    check_range('bite_force_N', force, 0.0, MAX_BITE_FORCE_N, lo_open=True)
    check_range('force_ramp_s', force_ramp_s, 0.0, duration_s)
    return Task(f'clench_{held.name.lower()}', held, PoseTrajectory(held, held, duration_s), duration_s, force,
                force_ramp_s)


@dataclass(frozen=True)
class ReleasedClench(Task):
    """A clench whose bite-force target ramps back to zero from ``release_s`` over ``force_ramp_s``.

    Parameters
    ----------
    release_s : float
        Start of the release ramp, s (>= ``force_ramp_s``).
    """

    release_s: float = 0.4

    def bite_target_N(self, t_s: float) -> float:
        """Bite-force target at ``t_s``, N: the clench's ramp times the release's."""
        # quintic(1 - x) = 1 - quintic(x), written so that it is never negative
        return super().bite_target_N(t_s) * quintic(1.0 - (t_s - self.release_s) / self.force_ramp_s)


def wide_open(model_config: ModelConfig, duration_s: float | None = None) -> Task:
    """CLOSE -> OPEN (hinge) -> WIDE (condyle forward) -> held; ``duration_s`` scales :data:`WIDE_OPEN_LEGS_S`."""
    total = sum(WIDE_OPEN_LEGS_S)
    scale = 1.0 if duration_s is None else check_range('duration_s', duration_s, 0.0, lo_open=True) / total
    close, opened, wide = posture('CLOSE', model_config), posture('OPEN', model_config), wide_posture(model_config)
    legs = tuple(PoseTrajectory(a, b, scale * d) for (a, b), d in zip(((close, opened), (opened, wide), (wide, wide)),
                                                                      WIDE_OPEN_LEGS_S))
    return Task('wide_open', close, ChainedTrajectory(legs), scale * total)


def clench_release(model_config: ModelConfig, bite_force_N: float | None = None, duration_s: float | None = None,
                   force_ramp_s: float | None = None) -> Task:
    """The IP clench, released and followed by the teeth separating to CLOSE (:data:`CLENCH_RELEASE_PHASES_S`).

    ``duration_s`` scales the phases; ``force_ramp_s`` replaces both force ramps (the hold keeps its length).
    """
    phases = list(CLENCH_RELEASE_PHASES_S)
    if duration_s is not None:
        scale = check_range('duration_s', duration_s, 0.0, lo_open=True) / sum(phases)
        phases = [scale * d for d in phases]
    if force_ramp_s is not None:
        phases[0] = phases[2] = check_range('force_ramp_s', force_ramp_s, 0.0, lo_open=True)
    ramp, hold, _, separate, rest = phases
    force = PAPER_BITE_FORCE_N['IP'] if bite_force_N is None else bite_force_N
    check_range('bite_force_N', force, 0.0, MAX_BITE_FORCE_N, lo_open=True)
    ip, close = posture('IP', model_config), posture('CLOSE', model_config)
    clenched = sum(phases[:3])
    legs = (PoseTrajectory(ip, ip, clenched), PoseTrajectory(ip, close, separate), PoseTrajectory(close, close, rest))
    return ReleasedClench('clench_release', ip, ChainedTrajectory(legs), sum(phases), force, ramp, ramp + hold)


TaskFactory = Callable[..., Task]

TASKS: dict[str, TaskFactory] = {
    'rest_to_open': lambda model_config, **kw: movement('rest_to_open', 'REST', 'OPEN', model_config, **kw),
    'open_to_close': lambda model_config, **kw: movement('open_to_close', 'OPEN', 'CLOSE', model_config, **kw),
    'clench_dev15': lambda model_config, **kw: clench('DEV15', model_config, **kw),
    'clench_dev10': lambda model_config, **kw: clench('DEV10', model_config, **kw),
    'clench_ip': lambda model_config, **kw: clench('IP', model_config, **kw),
    'wide_open': wide_open,
    'clench_release': clench_release,
}
"""Every task by name; each factory takes the model configuration and keyword options."""


def make_task(name: str, model_config: ModelConfig | None = None, **options: float) -> Task:
    """Build task ``name`` for ``model_config`` (hemi default) with options such as ``bite_force_N``.

    Raises
    ------
    TaskError
        Unknown task name or option (the message lists the known ones).
    """
    if name not in TASKS:
        raise TaskError(f'task: unknown {name!r}; known tasks are {sorted(TASKS)}')
    try:
        return TASKS[name](model_config or ModelConfig(), **options)
    except TypeError as err:
        raise TaskError(f'task {name!r}: bad option ({err})') from None
