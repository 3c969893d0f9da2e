"""The recorded ``hingeopenchew`` drive: its old record, today's ArtiSynth rerun and jaw_lab's run.

Today's ArtiSynth reran JawLarynxDemo on ``1hingeopenchew.art`` as stored
(``reference_artisynth/intact_forward/hingeopenchew_JawLarynxDemo``, mm and N). Comparing that
rerun with the old record (``reference/hingeopenchew``) measures how far the record can be
reproduced at all by the software that made it; jaw_lab's run is then set against both.
"""
from __future__ import annotations

import numpy as np

from jaw_tasks.io.artisynth_probes import read_probe_data
from jaw_tasks.validation.compare import Trace, distance_rms
from jaw_tasks.validation.reference_artisynth import read_table
from jaw_tasks.validation.runs_passive import RunResult
from jaw_tasks.validation.setups import on_times, reference_dir

RERUN = 'intact_forward/hingeopenchew_JawLarynxDemo'
#: Points of the record and their column prefix in the rerun.
POINTS = (('incisorDisp.raw', 'disp_lowerincisor'), ('rtmjDisp.raw', 'disp_rtmj_condyle'),
          ('ltmjDisp.raw', 'disp_ltmj_condyle'))


def _rerun_on(times_s: np.ndarray, prefix: str) -> np.ndarray:
    rerun = read_table(f'{RERUN}/displacements_mm.csv')
    return on_times(rerun['time_s'], rerun.stack([f'{prefix}_{a}_mm' for a in 'xyz']), times_s)


def rerun_vs_record() -> dict[str, float]:
    """RMS distance (mm) of today's rerun from the old record, per point (incisor, right and left TMJ)."""
    out = {}
    for file, prefix in POINTS:
        record = read_probe_data(reference_dir() / 'hingeopenchew' / file)
        trace = Trace(file, 'mm', record.times_s, _rerun_on(record.times_s, prefix), record.values,
                      ('x', 'y', 'z'), vector=True)
        out[prefix.removeprefix('disp_')] = distance_rms(trace)
    return out


def ours_vs_rerun(result: RunResult) -> tuple[Trace, Trace, Trace]:
    """jaw_lab's ``hingeopenchew`` run (:func:`~jaw_tasks.validation.runs_forward.hingeopenchew`) vs today's rerun.

    Returns the incisor trace (mm), the muscle-force trace (N, the muscles of the record's force
    probe that the rerun has) and the constraint-force trace (N, the jaw's joints, walls and bite
    planes; ours as the force of the step ending at each of the rerun's 1 ms samples).

    Raises
    ------
    ValueError
        ``result`` does not carry its forward run.
    """
    if result.forward is None:
        raise ValueError(f'{result.name}: the run result carries no forward run to take its joint forces from')
    incisor, forces = result.traces[0], result.traces[-1]
    ours_incisor = Trace('hingeopenchew vs rerun: incisor displacement', 'mm', incisor.t_s, incisor.ours,
                         _rerun_on(incisor.t_s, 'disp_lowerincisor'), ('x', 'y', 'z'), vector=True)
    rerun_forces = read_table(f'{RERUN}/muscle_forces_N.csv')
    names = tuple(m for m in forces.columns if f'muscleforce_{m}_N' in rerun_forces.columns)
    idx = [forces.columns.index(m) for m in names]
    theirs = on_times(rerun_forces['time_s'], rerun_forces.stack([f'muscleforce_{m}_N' for m in names]), forces.t_s)
    joints = read_table(f'{RERUN}/constraint_forces_N.csv')
    run = result.forward
    model_names = run.constraint_names
    t = joints['time_s'][joints['time_s'] <= run.t_s[-1] + 1e-9]
    step_s = run.t_s[1] - run.t_s[0]
    ours_joints = on_times(run.t_s + step_s, run.constraint_force_N, t)
    theirs_joints = joints.stack([f'conforce_{c}_0_N' for c in model_names])[:len(t)]
    return (ours_incisor,
            Trace('hingeopenchew vs rerun: muscle force', 'N', forces.t_s, forces.ours[:, idx], theirs, names),
            Trace('hingeopenchew vs rerun: constraint force', 'N', t, ours_joints, theirs_joints, model_names))
