"""The inverse reference run of the intact JawDemo: our controller tracking ``inverse/target_positions.txt``.

ArtiSynth's run tracked the lower incisor along a cubic 19.3 mm hinge opening (IP at 0.002 s,
(0, -45.04, 22.49) mm at 0.502 s, IP at 1.002 s) with 25 exciters: the 12 bilateral muscle
exciters ``bi_at`` ... ``bi_gh`` and 13 bilateral group exciters (``muscleGroupsInfo.txt``:
``my`` = am + pm, ``lp`` = ip + sp, ``t`` = at + mt + pt, ``m`` = dm + sm, ``hopen`` = ad + my + gh,
``pro`` = lp, ``open`` = hopen + pro, ``close`` = t + m + mp, ``stiffenjaw`` = open + close, and
hyoid groups). Each muscle's net excitation is the sum of the exciters that reach it
(:func:`exciter_matrix`), which is what our per-muscle activations are compared with.
Our controller uses its own QP (the paper's weights); ArtiSynth's inverse solver has other
regularisation weights, so activation patterns are expected to agree in shape, not exactly.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from jaw_inverse.controller import TrackingController
from jaw_inverse.targets import PointTarget, StepTarget
from jaw_sim.model import JawModel, ModelConfig, build_model
from jaw_sim.simulator import Simulator
from jaw_tasks.io.artisynth_probes import read_probe_data, read_probe_definitions
from jaw_tasks.validation.compare import Trace
from jaw_tasks.validation.runs_forward import AS_PROBED, RecordedDrive, driven_model
from jaw_tasks.validation.runs_passive import RunResult
from jaw_tasks.validation.setups import JAW_DEMO, MM, on_times, reference_dir, run_forward

H_S = 1e-3
#: ``muscleGroupsInfo.txt`` of the repository: group -> members (muscles or groups), per side.
GROUPS = {'my': ('am', 'pm'), 'lp': ('ip', 'sp'), 't': ('at', 'mt', 'pt'), 'm': ('dm', 'sm'),
          'hopen': ('ad', 'my', 'gh'), 'pro': ('lp',), 'open': ('hopen', 'pro'), 'close': ('t', 'm', 'mp'),
          'stiffenjaw': ('open', 'close'), 'protracthyoid': ('ad', 'gh', 'my'), 'retracthyoid': ('pd', 'sh'),
          'suprahyoid': ('ad', 'gh', 'my', 'pd', 'sh'), 'infrahyoid': ('th', 'stet', 'steh', 'oh')}


def _members(name: str) -> list[str]:
    if name not in GROUPS:
        return [name]
    return [m for child in GROUPS[name] for m in _members(child)]


def exciter_matrix(exciters: tuple[str, ...], line_names: tuple[str, ...]) -> np.ndarray:
    """(n_lines, n_exciters) weights: net excitation of each jaw muscle line = matrix @ exciter values."""
    matrix = np.zeros((len(line_names), len(exciters)))
    for j, exciter in enumerate(exciters):
        if not exciter.startswith('bi_'):
            raise ValueError(f'{exciter}: only bilateral exciters (bi_*) are expected')
        for muscle in _members(exciter[3:]):
            for side in 'lr':
                if side + muscle in line_names:
                    matrix[line_names.index(side + muscle), j] += 1.0
    return matrix


def inverse(config: ModelConfig = JAW_DEMO, duration_s: float = 1.0,
            progress: Callable[[float], None] | None = None) -> RunResult:
    """Track ArtiSynth's incisor target with our controller on the JawDemo set-up."""
    ref_dir = reference_dir() / 'inverse'
    model: JawModel = build_model(config)
    target = read_probe_data(ref_dir / 'target_positions.txt')
    inc = model.body_points_m[model.point_index('lower_incisor')]
    sim = Simulator(model, H_S)
    controller = TrackingController(model, H_S)
    n = round(duration_s / H_S)
    t_s = np.empty(n)
    incisor = np.empty((n, 3))
    activations = np.empty((n, model.n_activations))
    for k in range(n):
        t = k * H_S
        p0, p1 = target.at(t) * MM, target.at(t + H_S) * MM
        result = controller.compute(sim.state, StepTarget(points=[PointTarget(inc, p0, (p1 - p0) / H_S)]))
        rec = sim.step(result.activations)
        t_s[k], incisor[k], activations[k] = rec.t_s, rec.incisor_m, result.activations
        if progress is not None and k % 200 == 199:
            progress((k + 1) / n)
    actual = read_probe_data(ref_dir / 'source_positions.txt')
    keep = actual.times_s <= t_s[-1] + 1e-9
    times = actual.times_s[keep]
    ip_mm = inc / MM
    ours = on_times(t_s, incisor / MM - ip_mm, times)
    traces = [Trace('inverse: incisor displacement (ours vs ArtiSynth tracked)', 'mm', times, ours,
                    actual.values[keep] - ip_mm, ('x', 'y', 'z'), vector=True),
              Trace('inverse: incisor displacement (ours vs target)', 'mm', times, ours,
                    target.at(times) - ip_mm, ('x', 'y', 'z'), vector=True)]
    excit = read_probe_data(ref_dir / 'computed_excitations.txt')
    exciters = next(p for p in read_probe_definitions(ref_dir / '0probes.art')
                    if p.attached_file == 'computed_excitations.txt').component_names
    net = excit.values @ exciter_matrix(exciters, model.line_names).T
    keep = excit.times_s <= t_s[-1] + 1e-9
    ours_lines = on_times(t_s, activations @ model.activation_map.T, excit.times_s[keep])
    right = [i for i, name in enumerate(model.line_names) if name.startswith('r')]
    traces.append(Trace('inverse: muscle excitations (right side; the run is symmetric)', '1',
                        excit.times_s[keep], ours_lines[:, right], net[keep][:, right],
                        tuple(model.line_names[i] for i in right)))
    return RunResult('inverse', 'JawDemo, our tracking QP (paper weights)', tuple(traces),
                     ('ArtiSynth excitations mapped to muscles through its exciter groups (muscleGroupsInfo.txt)',))


def replay(config: ModelConfig = JAW_DEMO, duration_s: float = 1.0, drive: RecordedDrive = AS_PROBED,
           stepper: type[Simulator] = Simulator) -> Trace:
    """ArtiSynth's computed excitations played open-loop on our JawDemo model: our incisor vs its actual path.

    Each muscle line gets the net excitation of the exciters that reach it (:func:`exciter_matrix`,
    linear between the 10 ms samples); no controller. A check of the JawDemo model with active muscles
    and no external load, independent of our QP. ``drive.force_scale`` scales maximum forces (its tone
    is not used: the replayed excitations are ArtiSynth's net ones). ``stepper``: jaw_lab's step or
    :class:`jaw_sim.backward_euler.BackwardEulerSimulator` (the integrator of ArtiSynth's JawDemo).
    """
    model = driven_model(replace(config, rmy='separate_parts'), drive)
    ref_dir = reference_dir() / 'inverse'
    excit = read_probe_data(ref_dir / 'computed_excitations.txt')
    exciters = next(p for p in read_probe_definitions(ref_dir / '0probes.art')
                    if p.attached_file == 'computed_excitations.txt').component_names
    to_lines = exciter_matrix(exciters, model.line_names)
    to_activations = model.activation_map.T  # one activation per line (separate_parts)

    def activations(t_s: float) -> np.ndarray:
        return np.clip(to_activations @ (to_lines @ excit.at(t_s)), 0.0, 1.0)
    inc = model.body_points_m[model.point_index('lower_incisor')]
    run = run_forward(model, duration_s, H_S, inc[None, :], activations=activations, stepper=stepper)
    actual = read_probe_data(ref_dir / 'source_positions.txt')
    keep = actual.times_s <= run.t_s[-1] + 1e-9
    times = actual.times_s[keep]
    ours = on_times(run.t_s, (run.points_m[:, 0] - inc) / MM, times)
    return Trace("inverse: ArtiSynth's excitations replayed open-loop (ours vs ArtiSynth's actual incisor)", 'mm',
                 times, ours, actual.values[keep] - inc / MM, ('x', 'y', 'z'), vector=True)


def peak_pattern(result: RunResult, t_s: float = 0.502) -> dict[str, tuple[float, float]]:
    """Per muscle (right side): (ours, ArtiSynth) excitation at peak opening (``t_s``)."""
    trace = result.traces[2]
    i = int(np.argmin(np.abs(trace.t_s - t_s)))
    return {c: (float(trace.ours[i, j]), float(trace.theirs[i, j])) for j, c in enumerate(trace.columns)}
