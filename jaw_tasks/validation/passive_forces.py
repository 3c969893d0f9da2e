"""The intact JawDemo's passive runs with forces, against ArtiSynth's reruns, in both steppings.

``incisorForce`` and ``stiffness`` (:mod:`jaw_tasks.validation.runs_passive`) rerun by ArtiSynth
itself with every force recorded (``reference_artisynth/intact_passive``): as shipped, with its
``BackwardEuler`` integrator, and with only the integrator changed to ``ConstrainedBackwardEuler``
(the ``ConstrainedBackwardEuler/`` folders). jaw_lab's model is stepped two ways
(:data:`STEPPINGS`): its own step (constraints inside the implicit step) against ArtiSynth's
``ConstrainedBackwardEuler``, and :class:`jaw_sim.backward_euler.BackwardEulerSimulator` against
ArtiSynth's ``BackwardEuler`` rerun and the old recorded probe (``reference/<run>/incDisp.raw``).

Loads as ArtiSynth applied them: ``incisorForce``'s magnitude probe is root-level, so its value
(the rerun's ``incisor_load_z_N``) is held over the ten 1 ms steps of each 10 ms root step;
``stiffness``'s force probe (``incforce.txt``) is model-level, evaluated every step.

Sample times: ArtiSynth's rows (10 ms) hold the state at ``t`` and the forces of the step ending
at ``t``; jaw_lab's rows the state at a step's start and the forces during it.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from jaw_sim.backward_euler import BackwardEulerSimulator
from jaw_sim.loads import PointLoad
from jaw_sim.model import JawModel, build_model
from jaw_sim.simulator import Simulator
from jaw_tasks.io.artisynth_probes import read_probe_data
from jaw_tasks.validation.compare import Trace, distance_rms
from jaw_tasks.validation.reference_artisynth import Table, read_table
from jaw_tasks.validation.runs_passive import H_S, RunResult
from jaw_tasks.validation.setups import JAW_DEMO, MILLINEWTON, MM, ForwardRun, on_times, reference_dir, run_forward

#: jaw_lab's steppings and the ArtiSynth rerun each is compared with (folder under the run's).
STEPPINGS: dict[str, tuple[type[Simulator], str, str]] = {
    'jaw_lab': (Simulator, 'ConstrainedBackwardEuler/', 'ConstrainedBackwardEuler'),
    'BackwardEuler': (BackwardEulerSimulator, '', 'BackwardEuler'),
}
#: Full lengths of the runs, s.
DURATION_S = {'incisorForce': 10.0, 'stiffness': 20.0}
#: Points compared: ours (model point) and ArtiSynth's column prefix.
POINTS = (('lower_incisor', 'incisor'), ('right_condyle', 'rtmj'), ('left_condyle', 'ltmj'))
#: A constraint counts as engaged above this force, N.
ENGAGED_N = 1e-6
#: Muscles whose recorded force varies less than this over the run are left out of the force trace, N.
MUSCLE_RANGE_N = 0.01


@dataclass(frozen=True)
class PassiveComparison:
    """One run in one stepping: the traces and the constraint engagement.

    ``engagement`` maps each constraint to (our engaged fraction, ArtiSynth's, our max force N,
    ArtiSynth's), both on ArtiSynth's 10 ms samples. ``old_record_mm`` is the incisor RMS against
    the old recorded probe (``reference/<run>/incDisp.raw``).
    """

    result: RunResult
    engagement: dict[str, tuple[float, float, float, float]]
    old_record_mm: float
    run: ForwardRun


def incisor_loads(run: str, model: JawModel, duration_s: float) -> Callable[[float], list[PointLoad]]:
    """The incisor load of ``run`` as ArtiSynth applied it (see the module docstring), by step end time."""
    point = model.body_points_m[model.point_index('lower_incisor')]
    steps_s = np.arange(1, round(duration_s / H_S) + 1) * H_S
    if run == 'incisorForce':
        kin = read_table('intact_passive/incisorForce/kinematics.csv')
        root = np.ceil(steps_s / 0.01 - 1e-9).astype(int)  # the 10 ms root step a 1 ms step belongs to
        forces = np.zeros((len(steps_s), 3))
        forces[:, 2] = kin['incisor_load_z_N'][np.minimum(root, len(kin['time_s']) - 1)]
    else:
        forces = read_probe_data(reference_dir() / 'stiffness/incforce.txt').at(steps_s) * MILLINEWTON

    def loads(t_s: float) -> list[PointLoad]:
        return [PointLoad(point, forces[round(t_s / H_S) - 1])]
    return loads


def rotation_about_x_deg(R: np.ndarray) -> np.ndarray:
    """Opening rotation about the medio-lateral axis of poses ``R`` (n, 3, 3), degrees."""
    return np.degrees(np.arctan2(R[:, 2, 1], R[:, 1, 1]))


def _forward(run: str, stepper: type[Simulator], duration_s: float) -> tuple[JawModel, ForwardRun]:
    model = build_model(JAW_DEMO)
    points = model.body_points_m[[model.point_index(p) for p, _ in POINTS]]
    body_x = np.eye(3)  # the body axes, to recover the rotation from the recorded points
    forward = run_forward(model, duration_s, H_S, np.vstack([points, body_x + points[:1]]),
                          loads=incisor_loads(run, model, duration_s), stepper=stepper)
    return model, forward


def _traces(run: str, model: JawModel, forward: ForwardRun, ref: Table) -> tuple[Trace, ...]:
    keep = ref['time_s'] <= forward.t_s[-1] + 1e-9
    t = ref['time_s'][keep]
    traces = []
    for k, (_, prefix) in enumerate(POINTS):
        ours = on_times(forward.t_s, (forward.points_m[:, k] - forward.points_m[0, k]) / MM, t)
        theirs = ref.stack([f'{prefix}_disp_{a}_m' for a in 'xyz'])[keep] / MM
        traces.append(Trace(f'{run}: {prefix} displacement', 'mm', t, ours, theirs, ('x', 'y', 'z'), vector=True))
    axes = forward.points_m[:, 3:6] - forward.points_m[:, :1]
    rotation = rotation_about_x_deg(np.transpose(axes, (0, 2, 1)))
    traces.append(Trace(f'{run}: jaw rotation about x', 'deg', t, on_times(forward.t_s, rotation[:, None], t),
                        ref['jaw_rot_about_x_deg'][keep][:, None], ('rotation',)))
    muscles = read_table(f'intact_passive/{run}/{_folder(ref)}muscle_force_total_N.csv')
    moving = tuple(m for m in model.line_names if np.ptp(muscles[m][keep]) > MUSCLE_RANGE_N)
    idx = [model.line_names.index(m) for m in moving]
    traces.append(Trace(f'{run}: muscle force', 'N', t, on_times(forward.t_s, forward.tensions_N[:, idx], t),
                        muscles.stack(moving)[keep], moving))
    names = model.constraint_names
    end_of_step = forward.t_s + H_S
    traces.append(Trace(f'{run}: constraint force', 'N', t, on_times(end_of_step, forward.constraint_force_N, t),
                        _constraints(run, ref).stack([f'{c}_force_N' for c in names])[keep], names))
    return tuple(traces)


def _folder(ref: Table) -> str:
    return 'ConstrainedBackwardEuler/' if ref.path.parent.name == 'ConstrainedBackwardEuler' else ''


def _constraints(run: str, ref: Table) -> Table:
    return read_table(f'intact_passive/{run}/{_folder(ref)}constraints.csv')


def passive_forces(run: str, stepping: str, duration_s: float | None = None) -> PassiveComparison:
    """``run`` ('incisorForce' or 'stiffness') stepped the ``stepping`` way against its ArtiSynth counterpart."""
    stepper, folder, label = STEPPINGS[stepping]
    duration = DURATION_S[run] if duration_s is None else duration_s
    model, forward = _forward(run, stepper, duration)
    ref = read_table(f'intact_passive/{run}/{folder}kinematics.csv')
    traces = _traces(run, model, forward, ref)
    constraint = traces[-1]
    engagement = {}
    for j, name in enumerate(constraint.columns):
        ours, theirs = constraint.ours[:, j], constraint.theirs[:, j]
        engagement[name] = (float(np.mean(ours > ENGAGED_N)), float(np.mean(theirs > ENGAGED_N)),
                            float(ours.max()), float(theirs.max()))
    old = read_probe_data(reference_dir() / f'{run}/incDisp.raw')
    inside = (old.times_s > 0) & (old.times_s <= forward.t_s[-1] + 1e-9)
    incisor = forward.points_m[:, 0] - forward.points_m[0, 0]
    old_trace = Trace('old record', 'mm', old.times_s[inside], on_times(forward.t_s, incisor / MM, old.times_s[inside]),
                      old.values[inside], ('x', 'y', 'z'), vector=True)
    result = RunResult(f'{run} ({stepping} step)', f'JawDemo; ArtiSynth {label} rerun', traces)
    return PassiveComparison(result, engagement, distance_rms(old_trace), forward)


@dataclass(frozen=True)
class WallSqueeze:
    """ArtiSynth's lateral walls pressing both condyles at once (``stiffness`` rerun, BackwardEuler).

    ``samples_s``: the 10 ms samples with both walls above 1 N; ``max_wall_N``: the larger wall
    force there; ``max_net_N``: the largest magnitude of the two walls' summed force on the jaw
    (their recorded ``fjaw`` columns); ``max_net_x_N``: of its medio-lateral component.
    """

    samples_s: np.ndarray
    max_wall_N: float
    max_net_N: float
    max_net_x_N: float


def lateral_wall_squeeze(run: str = 'stiffness', folder: str = '') -> WallSqueeze:
    """The squeeze of both lateral walls in ArtiSynth's rerun ``run`` (from its files alone)."""
    walls = read_table(f'intact_passive/{run}/{folder}constraints.csv')
    both = (walls['LLTRL_force_N'] > 1.0) & (walls['RLTRL_force_N'] > 1.0)
    net = (walls.stack([f'LLTRL_fjaw_{a}_N' for a in 'xyz']) + walls.stack([f'RLTRL_fjaw_{a}_N' for a in 'xyz']))[both]
    peak = np.maximum(walls['LLTRL_force_N'], walls['RLTRL_force_N'])[both]
    return WallSqueeze(walls['time_s'][both], float(peak.max(initial=0.0)),
                       float(np.linalg.norm(net, axis=1).max(initial=0.0)), float(np.abs(net[:, 0]).max(initial=0.0)))


def wall_pair_net_per_newton() -> float:
    """Net wrench on the jaw per N of an equal squeeze of both lateral walls, at IP (jaw_lab's rows).

    ``|G_RLTRL + G_LLTRL| / |G_RLTRL|``: the walls' normals are mirror images (x components
    opposite, the small y and z components equal), so a squeeze ``f`` on both acts on the jaw only
    with this fraction of ``f``; the motion hardly determines it.
    """
    model = build_model(JAW_DEMO)
    rows = Simulator(model, H_S).evaluate().G
    right, left = rows[model.constraint_names.index('RLTRL')], rows[model.constraint_names.index('LLTRL')]
    return float(np.linalg.norm(right + left) / np.linalg.norm(right))
