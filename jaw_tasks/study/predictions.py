"""What a patient predicts for the paper's outputs that a hinge fit does not see.

For the movements (REST→OPEN, OPEN→CLOSE): the mean incisor tracking error per axis (mm), the
largest TMJ force (N) and the largest activation. For the clenches at DEV15, DEV10 and IP: the
activations of the reported muscles and the TMJ force at the paper's bite-force target, and the
bite-force capacity of the posture (:func:`jaw_tasks.core.capacity.find_capacity`). Each item is one
job, so the jobs of a patient run in parallel through a study's map (Dask).

Nothing here is tuned: a calibration fits the hinge columns only, and these are its predictions.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from jaw_inverse.errors import InverseError
from jaw_sim.errors import JawSimError
from jaw_tasks.core.capacity import find_capacity
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.summary import summarize
from jaw_tasks.core.tasks import make_task

MOVEMENTS = ('rest_to_open', 'open_to_close')
CLENCHES = ('clench_dev15', 'clench_dev10', 'clench_ip')
JOINT = 'RTMJ'


def prediction_jobs(config: RunConfig) -> list[tuple[str, str, RunConfig]]:
    """The jobs of one patient: ``(kind, task name, config)``, kind ``run`` or ``capacity``."""
    return ([('run', name, config) for name in MOVEMENTS + CLENCHES]
            + [('capacity', name, config) for name in CLENCHES])


def run_prediction_job(job: tuple[str, str, RunConfig]) -> dict[str, Any]:
    """Run one job; a failure is returned as ``{'error': ...}`` (and reported), never dropped."""
    kind, name, config = job
    try:
        if kind == 'capacity':
            capacity = find_capacity(name, config)
            return {'capacity_N': capacity.capacity_N, 'limit_N': capacity.limit_N, 'trials': len(capacity.trials)}
        task = make_task(name, config.model)
        series = run_task(task, config)
    except (JawSimError, InverseError, TaskError) as err:
        return {'error': f'{type(err).__name__}: {err}'}
    summary = summarize(series, hold_from_s=task.force_ramp_s if task.is_clench else None)
    joint = series['constraint_force_N'][:, series.constraint_names.index(JOINT)]
    out: dict[str, Any] = {'incisor_error_mm': summary['incisor_error_mm']['mean_abs'],
                           'max_joint_force_N': float(joint.max()), 'end_joint_force_N': float(joint[-1]),
                           'max_activation_pct': float(100 * series['activation'].max()),
                           'end_activation_pct': {m: v['end']['activation_pct'] for m, v in summary['muscles'].items()},
                           'non_optimal_steps': summary['qp']['non_optimal_steps']}
    if 'bite_force_N' in summary:
        out['bite_force_N'] = summary['bite_force_N']
    return out


def predict_paper_outputs(patients: dict[str, RunConfig],
                          map_fn: Callable[[Callable[[Any], Any], Iterable[Any]], Iterable[Any]] = map,
                          ) -> dict[str, dict[str, dict[str, Any]]]:
    """Predictions of several patients: ``{patient: {'run:<task>' | 'capacity:<task>': result}}``."""
    jobs = [(label, job) for label, config in patients.items() for job in prediction_jobs(config)]
    results = list(map_fn(run_prediction_job, [job for _, job in jobs]))
    out: dict[str, dict[str, dict[str, Any]]] = {label: {} for label in patients}
    for (label, (kind, name, _)), result in zip(jobs, results):
        out[label][f'{kind}:{name}'] = result
    return out

