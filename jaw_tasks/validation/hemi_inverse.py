"""The hemi model's inverse runs against ArtiSynth's own ``TrackingController`` on ``JawHemi``.

ArtiSynth was run on the paper's five tasks with the set-up of
``reference_artisynth/hemi_inverse/B_paperscar_incr/*/setup.txt`` (13 exciters, 126 g fragment,
bilateral curvilinear RTMJ and RPOST, the data package's 200 N/m scar, RBITE force target for the
clenches, 1 ms, incremental mode): jaw_lab's default patient and controller
(:class:`~jaw_tasks.core.loop.RunConfig` defaults).

Target timing (measured on ArtiSynth's files): ArtiSynth's row ``k`` (time ``(k + 1) h``) holds
the excitations of step ``k`` (jaw_lab's row ``k``), the state after it, and the targets at the
step's end: the trajectory pose at ``(k + 1) h`` (to 2e-5 mm) and the bite force (to 1e-8 N), as
jaw_lab's step ``k`` aims at. Its excitations, however, are those jaw_lab's controller computes
when each step aims at the trajectory one step further on, at ``(k + 2) h`` (rest_to_open
excitation RMS 0.275 pp as jaw_lab aims, 0.068 pp aimed one step ahead): ArtiSynth's
``TrackingController`` chases the target the chase time (h) beyond the step's end.
:func:`hemi_run` therefore runs jaw_lab's controller on the trajectory advanced by one step
(:class:`LeadingTrajectory`, ``lead_s = h``; motion only, the force target is not advanced);
jaw_lab's own runs are not changed.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from jaw_tasks.core.capacity import find_capacity
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import Run, RunConfig, run_task
from jaw_tasks.core.summary import muscle_forces_N
from jaw_tasks.core.tasks import make_task
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.core.trajectories import PoseTrajectory
from jaw_tasks.validation.compare import Trace
from jaw_tasks.validation.reference_artisynth import HEMI_TASKS, Table, hemi_capacity, hemi_timeseries
from jaw_tasks.validation.runs_passive import RunResult

#: The folder of the set-up jaw_lab's default patient reproduces.
ANCHOR = 'B_paperscar_incr'
#: Constraint forces compared (those ArtiSynth recorded).
CONSTRAINTS = ('RTMJ', 'RPOST', 'RBITE')
#: Paper-style phase values: the first, the largest and the last excitation of each muscle.
PHASES = ('start', 'peak', 'end')
#: A step whose excitations differ by more than this (pp) is listed as a difference to explain.
LISTED_PP = 1.0
#: A one-step fall of the RTMJ force larger than this (N) marks the openers leaving their upper bound.
SWITCH_DROP_N = 10.0
#: Steps either side of that fall counted as the release (left out of ``rms_without_switch_pp``).
SWITCH_WINDOW_STEPS = 3


#: Time step of ArtiSynth's runs and of ours, s.
H_S = 1e-3


@dataclass(frozen=True)
class LeadingTrajectory(PoseTrajectory):
    """A :class:`~jaw_tasks.core.trajectories.PoseTrajectory` evaluated ``lead_s`` later (ArtiSynth's target timing)."""

    lead_s: float = 0.0

    def pose_at(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The pose of the trajectory at ``t_s + lead_s``."""
        return super().pose_at(t_s + self.lead_s)


@dataclass(frozen=True)
class HemiComparison:
    """One task, jaw_lab vs ArtiSynth on aligned rows (see the module docstring).

    ``phase_pct`` maps each phase to (ours, ArtiSynth) per muscle in %; ``switch_ms`` the time of
    the first one-step RTMJ force drop > 10 N in (ours, ArtiSynth), NaN if none.
    ``rms_without_switch_pp`` is the excitation RMS per muscle with the rows around both jumps left out.
    """

    task: str
    result: RunResult
    muscles: tuple[str, ...]
    rms_pp: np.ndarray
    max_pp: np.ndarray
    correlation: np.ndarray
    phase_pct: dict[str, tuple[np.ndarray, np.ndarray]]
    incisor_error_mm: tuple[float, float, float, float]  # ours mean, max; ArtiSynth mean, max
    rows_over_1pp_ms: tuple[float, ...]
    switch_ms: tuple[float, float]
    rms_without_switch_pp: np.ndarray

    def phase_agreement(self, phase: str) -> tuple[float, float]:
        """(cosine of ours and ArtiSynth's column, largest difference in pp) of one phase."""
        a, b = self.phase_pct[phase]
        return float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b))), float(np.abs(a - b).max())


def hemi_run(task: str, duration_s: float | None = None, lead_s: float = H_S) -> TimeSeries:
    """jaw_lab's default patient and controller on ``task`` with ArtiSynth's target timing (``lead_s``).

    ``duration_s`` shortens the run (the movement keeps its 0.5 s trajectory).
    """
    base = make_task(task)
    traj = base.trajectory
    if not isinstance(traj, PoseTrajectory):
        raise TaskError(f'hemi_run: {task!r} has legs; the paper\'s five tasks have one trajectory each')
    task_run = dataclasses.replace(base, trajectory=LeadingTrajectory(traj.start, traj.end, traj.duration_s, lead_s),
                                   duration_s=base.duration_s if duration_s is None else duration_s)
    return run_task(task_run, RunConfig(h_s=H_S))


def _phases(act: np.ndarray) -> dict[str, np.ndarray]:
    return {'start': 100 * act[0], 'peak': 100 * act.max(axis=0), 'end': 100 * act[-1]}


def _first_drop_ms(force_N: np.ndarray, t_s: np.ndarray) -> float:
    """Time of the first step whose force is more than :data:`SWITCH_DROP_N` below the previous one, ms."""
    drops = np.flatnonzero(-np.diff(force_N) > SWITCH_DROP_N)
    return 1e3 * float(t_s[drops[0] + 1]) if len(drops) else float('nan')


def _constraint(series: TimeSeries, ref: Table, name: str, rows: slice) -> tuple[np.ndarray, np.ndarray] | None:
    if name not in series.constraint_names or f'{name}_N' not in ref.columns:
        return None
    return series['constraint_force_N'][rows, series.constraint_names.index(name)], ref[f'{name}_N']


def compare_task(task: str, series: TimeSeries, variant: str = ANCHOR) -> HemiComparison:
    """jaw_lab's run ``series`` of ``task`` against ArtiSynth's ``variant`` on aligned rows."""
    ref = hemi_timeseries(variant, task)
    names = series.activation_names
    n = min(series.n, len(ref['time_s']))
    ours_rows, t_s = slice(0, n), ref['time_s'][:n]
    ours, theirs = series['activation'][ours_rows], ref.stack([f'act_{m}' for m in names])[:n]
    diff_pp = 100 * (ours - theirs)
    traces = [Trace(f'{task}: incisor', 'mm', t_s[:n - 1], 1e3 * series['incisor_m'][1:n],  # the state after step k
                    ref.stack(['inc_x_mm', 'inc_y_mm', 'inc_z_mm'])[:n - 1], ('x', 'y', 'z'), vector=True),
              Trace(f'{task}: excitation', '%', t_s, 100 * ours, 100 * theirs, names),
              Trace(f'{task}: muscle force', 'N', t_s, muscle_forces_N(series)[ours_rows],
                    ref.stack([f'force_{m}_N' for m in names])[:n], names)]
    pairs = {c: p for c in CONSTRAINTS if (p := _constraint(series, ref, c, ours_rows)) is not None}
    traces.append(Trace(f'{task}: constraint force', 'N', t_s, np.column_stack([p[0] for p in pairs.values()]),
                        np.column_stack([p[1][:n] for p in pairs.values()]), tuple(pairs)))
    switch = (_first_drop_ms(pairs['RTMJ'][0], t_s), _first_drop_ms(pairs['RTMJ'][1][:n], t_s))
    keep = np.ones(n, dtype=bool)
    for ms in switch:
        if np.isfinite(ms):
            keep &= np.abs(1e3 * t_s - ms) > SWITCH_WINDOW_STEPS * 1e3 * (t_s[1] - t_s[0]) + 1e-6
    err_ours = 1e3 * np.linalg.norm(series['incisor_m'] - series['target_incisor_m'], axis=1)[:n]
    err_theirs = np.linalg.norm(ref.stack(['inc_x_mm', 'inc_y_mm', 'inc_z_mm'])
                                - ref.stack(['inctgt_x_mm', 'inctgt_y_mm', 'inctgt_z_mm']), axis=1)[:n]
    mine, yours = _phases(series['activation']), _phases(theirs)
    result = RunResult(f'hemi {task}', f'JawHemi, {variant}, ArtiSynth TrackingController', tuple(traces))
    return HemiComparison(
        task, result, names, np.sqrt(np.mean(diff_pp ** 2, axis=0)), np.abs(diff_pp).max(axis=0),
        np.array([np.corrcoef(ours[:, j], theirs[:, j])[0, 1] if np.ptp(theirs[:, j]) > 1e-3 else np.nan
                  for j in range(len(names))]),
        {p: (mine[p], yours[p]) for p in PHASES},
        (float(err_ours.mean()), float(err_ours.max()), float(err_theirs.mean()), float(err_theirs.max())),
        tuple(float(1e3 * t) for t in t_s[np.abs(diff_pp).max(axis=1) > LISTED_PP]), switch,
        np.sqrt(np.mean(diff_pp[keep] ** 2, axis=0)))


CLENCHES = ('clench_dev15', 'clench_dev10', 'clench_ip')


def capacities(tasks: tuple[str, ...] = CLENCHES) -> dict[str, tuple[float, float]]:
    """Bite-force capacity per clench, N: (jaw_lab's, ArtiSynth's ``B_paperscar`` bisection), same criteria."""
    return {t: (find_capacity(t).capacity_N, float(hemi_capacity('B_paperscar', t)['capacity_N'])) for t in tasks}


def variant_behaviour(variant: str) -> dict[str, float]:
    """ArtiSynth's own largest incisor tracking error per task in ``variant``, mm (from its files alone)."""
    out = {}
    for task in HEMI_TASKS:
        ref = hemi_timeseries(variant, task)
        err = np.linalg.norm(ref.stack(['inc_x_mm', 'inc_y_mm', 'inc_z_mm'])
                             - ref.stack(['inctgt_x_mm', 'inctgt_y_mm', 'inctgt_z_mm']), axis=1)
        out[task] = float(err.max())
    return out


def variant_vs_anchor_pp(variant: str) -> dict[str, float]:
    """Excitation RMS (pp, all muscles and steps) of ArtiSynth's ``variant`` against its own :data:`ANCHOR` run."""
    out = {}
    for task in HEMI_TASKS:
        a, b = hemi_timeseries(variant, task), hemi_timeseries(ANCHOR, task)
        names = a.names_like('act_')
        out[task] = float(100 * np.sqrt(np.mean((a.stack(names) - b.stack(names)) ** 2)))
    return out


def replay_excitations(task: str, n_steps: int, variant: str = ANCHOR) -> tuple[np.ndarray, np.ndarray]:
    """ArtiSynth's recorded excitations played open-loop on jaw_lab's patient, no controller.

    An independent check of the hemi model with ArtiSynth's muscle drive: returns, per step,
    the distance of our incisor from ArtiSynth's after the step (mm) and the RTMJ force
    difference (N). Movements only (a clench replayed open-loop on its bilateral bite plane
    is not meaningful: the force target is what holds it).
    """
    run = Run(make_task(task), RunConfig(h_s=H_S))
    ref = hemi_timeseries(variant, task)
    model, sim = run.model, run.simulator
    excitations = np.clip(ref.stack([f'act_{m}' for m in model.activation_names]), 0.0, 1.0)
    incisor_ref = ref.stack(['inc_x_mm', 'inc_y_mm', 'inc_z_mm'])
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    rtmj = model.constraint_names.index('RTMJ')
    distance, force = np.empty(n_steps), np.empty(n_steps)
    for k in range(n_steps):
        record = sim.step(excitations[k])
        state = sim.state
        incisor_mm = 1e3 * (state.R @ (incisor_b - model.com_body_m) + state.com_m)
        distance[k] = np.linalg.norm(incisor_mm - incisor_ref[k])
        force[k] = record.constraint_force_N[rtmj] - ref['RTMJ_N'][k]
    return distance, force
