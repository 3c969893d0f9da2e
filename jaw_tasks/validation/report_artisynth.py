"""The ``jaw-lab validate`` sections against ArtiSynth's own reruns: findings first, then one table per part.

:func:`measure_artisynth` runs the three comparisons (hemi inverse, intact passive in both
steppings, the recorded drive); :func:`findings` turns them into the short list the report opens
with (each line a number and its meaning) and :func:`artisynth_tables` into tables.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from jaw_tasks.analysis.report_tables import Table
from jaw_tasks.validation.compare import Trace, agreement, distance_rms, mean_correlation
from jaw_tasks.validation.drive_rerun import ours_vs_rerun, rerun_vs_record
from jaw_tasks.validation.hemi_inverse import (
    CLENCHES,
    PHASES,
    HemiComparison,
    capacities,
    compare_task,
    hemi_run,
    replay_excitations,
    variant_behaviour,
    variant_vs_anchor_pp,
)
from jaw_tasks.validation.passive_forces import (
    STEPPINGS,
    PassiveComparison,
    WallSqueeze,
    lateral_wall_squeeze,
    passive_forces,
    wall_pair_net_per_newton,
)
from jaw_tasks.validation.reference_artisynth import HEMI_TASKS, HEMI_VARIANTS, hemi_capacity
from jaw_tasks.validation.runs_forward import AS_PROBED, hingeopenchew
from jaw_tasks.validation.runs_passive import RunResult
from jaw_tasks.validation.tables import flat_table, fmt

#: Steps of ArtiSynth's excitations replayed open-loop (past OPEN->CLOSE's RTMJ change at 61-63 ms).
REPLAY_STEPS = 100


@dataclass(frozen=True)
class ArtiSynthMeasurements:
    """Everything the ArtiSynth sections report."""

    hemi: tuple[HemiComparison, ...]
    capacities_N: dict[str, tuple[float, float]]
    variants_max_error_mm: dict[str, dict[str, float]]
    variants_vs_anchor_pp: dict[str, dict[str, float]]
    variants_capacity_N: dict[str, dict[str, float]]
    passive: tuple[PassiveComparison, ...]
    rerun_vs_record_mm: dict[str, float]
    drive_vs_rerun: tuple[Trace, Trace, Trace]  # incisor, muscle forces, constraint forces
    drive_vs_record_mm: float
    wall_squeeze: WallSqueeze
    wall_net_per_newton: float
    replay: dict[str, tuple[float, float]]  # task: (max incisor distance mm, max RTMJ force difference N)
    without_lead_pp: float  # REST->OPEN excitation RMS with jaw_lab aiming as it does (no lead)

    def runs(self) -> tuple[RunResult, ...]:
        """The comparisons as report runs (their traces get overlays and agreement tables)."""
        return tuple(h.result for h in self.hemi) + tuple(p.result for p in self.passive)


def _overall_pp(h: HemiComparison) -> float:
    """Excitation RMS difference over all muscles and rows, pp."""
    return float(np.sqrt(np.mean(h.rms_pp ** 2)))


def measure_artisynth(progress: Callable[[str], None] = print, hemi_duration_s: float | None = None,
                      passive_duration_s: float | None = None, drive_duration_s: float | None = None,
                      with_capacities: bool = True) -> ArtiSynthMeasurements:
    """Run jaw_lab on every ArtiSynth rerun and compare (about 15 s here at full length).

    The durations shorten the runs (None: full length; tests use short windows);
    ``with_capacities=False`` skips the capacity bisections.
    """
    hemi = []
    for task in HEMI_TASKS:
        hemi.append(compare_task(task, hemi_run(task, hemi_duration_s)))
        progress(f'[ArtiSynth hemi] {task}: excitation RMS {_overall_pp(hemi[-1]):.2f} pp')
    without_lead = compare_task('rest_to_open', hemi_run('rest_to_open', hemi_duration_s, lead_s=0.0))
    caps = capacities() if with_capacities else {}
    progress('[ArtiSynth hemi] capacities ' + ', '.join(f'{t} {a:.0f}/{b:.0f} N' for t, (a, b) in caps.items()))
    replay = {}
    for task in ('rest_to_open', 'open_to_close'):
        distance, force = replay_excitations(task, REPLAY_STEPS)
        replay[task] = (float(distance.max()), float(np.abs(force).max()))
    passive = []
    for run in ('incisorForce', 'stiffness'):
        for stepping in STEPPINGS:
            passive.append(passive_forces(run, stepping, passive_duration_s))
            last = passive[-1]
            progress(f'[ArtiSynth passive] {run} {stepping} step: incisor {distance_rms(last.result.traces[0]):.3f}'
                     f' mm, old record {last.old_record_mm:.3f} mm')
    probed = hingeopenchew(drive=AS_PROBED, duration_s=drive_duration_s)
    variants = HEMI_VARIANTS[1:]
    return ArtiSynthMeasurements(tuple(hemi), caps, {v: variant_behaviour(v) for v in HEMI_VARIANTS},
                                 {v: variant_vs_anchor_pp(v) for v in variants},
                                 {v: {t: float(hemi_capacity(v, t)['capacity_N']) for t in CLENCHES} for v in variants},
                                 tuple(passive),
                                 rerun_vs_record(), ours_vs_rerun(probed), distance_rms(probed.traces[0]),
                                 lateral_wall_squeeze(), wall_pair_net_per_newton(), replay,
                                 _overall_pp(without_lead))


def _peak_muscle(h: HemiComparison) -> int:
    ours, theirs = h.phase_pct['peak']
    return int(np.argmax(np.abs(ours - theirs)))


def _start_muscle(h: HemiComparison) -> int:
    ours, theirs = h.phase_pct['start']
    return int(np.argmax(np.abs(ours - theirs)))


def _first_steps(h: HemiComparison, n: int = 3) -> str:
    """The first ``n`` excitations of the muscle with the largest start difference, ArtiSynth vs jaw_lab, %."""
    trace, j = h.result.traces[1], _start_muscle(h)
    return (', '.join(f'{v:.1f}' for v in trace.theirs[:n, j]) + ' vs '
            + ', '.join(f'{v:.1f}' for v in trace.ours[:n, j]) + ' %')


def _passive(m: ArtiSynthMeasurements, run: str, stepping: str) -> PassiveComparison:
    return next(p for p in m.passive if p.result.name == f'{run} ({stepping} step)')


def findings(m: ArtiSynthMeasurements) -> list[str]:
    """The report's opening lines: each a measured number and what it means."""
    by_task = {h.task: h for h in m.hemi}
    oc = by_task['open_to_close']
    cos = min(h.phase_agreement(p)[0] for h in m.hemi for p in ('peak', 'end'))
    lines = [
        f'{cos:.4f}: smallest cosine of jaw_lab\'s and ArtiSynth\'s peak and end excitations over the five hemi tasks '
        '(TrackingController on JawHemi, the paper\'s set-up).',
        f'{max(_overall_pp(h) for h in m.hemi if h.task != "open_to_close"):.3f} pp: largest '
        'excitation RMS over all muscles of the other four tasks, jaw_lab aiming one step further along the '
        f'trajectory as ArtiSynth\'s controller does ({m.without_lead_pp:.3f} pp in REST->OPEN without).',
        f'{oc.phase_agreement("peak")[1]:.1f} pp at peak OPEN->CLOSE: one step of {oc.muscles[_peak_muscle(oc)]} '
        f'(with the other openers and geniohyoids) when the openers leave their upper bound and the RTMJ force '
        f'drops, at {oc.switch_ms[0]:.0f} ms in jaw_lab and {oc.switch_ms[1]:.0f} ms in ArtiSynth; without ±3 steps '
        f'around it the RMS is {oc.rms_without_switch_pp.max():.2f} pp at most.',
        f'{oc.phase_agreement("start")[1]:.1f} pp at start OPEN->CLOSE: ArtiSynth\'s first excitations oscillate '
        f'about jaw_lab\'s ({oc.muscles[_start_muscle(oc)]}: ' + _first_steps(oc) + ').',
        f'{m.replay["open_to_close"][0]:.3f} mm / {m.replay["open_to_close"][1]:.3f} N: ArtiSynth\'s own OPEN->CLOSE '
        f'excitations replayed open-loop on jaw_lab\'s patient (first {REPLAY_STEPS} steps, through the RTMJ change): '
        'its incisor and RTMJ force; the models respond alike, the two controllers release the openers\' upper '
        f'bound at different steps (REST->OPEN replay {m.replay["rest_to_open"][0]:.4f} mm).',
    ]
    if m.capacities_N:
        ours, theirs = zip(*m.capacities_N.values())
        lines.append('capacities ' + ' / '.join(f'{a:.1f}' for a in ours) + ' N (jaw_lab) vs '
                     + ' / '.join(f'{b:.1f}' for b in theirs) + ' N (ArtiSynth), DEV15 / DEV10 / IP.')
    lines += [
        f'{m.variants_max_error_mm["B_paperscar"]["open_to_close"]:.1f} mm: ArtiSynth\'s own largest OPEN->CLOSE '
        'incisor error in its default (non-incremental) mode, whose REST->OPEN excitations differ from its '
        f'incremental ones by {m.variants_vs_anchor_pp["B_paperscar"]["rest_to_open"]:.0f} pp RMS at the same '
        'tracking (the anchor\'s own behaviour, not jaw_lab\'s); with JawHemi\'s coded scar REST->OPEN misses by '
        f'{m.variants_max_error_mm["A_jawhemi"]["rest_to_open"]:.1f} mm and DEV15 holds '
        f'{m.variants_capacity_N["A_jawhemi"]["clench_dev15"]:.1f} N.',
    ]
    for run in ('incisorForce', 'stiffness'):
        own, be = _passive(m, run, 'jaw_lab'), _passive(m, run, 'BackwardEuler')
        lines.append(f'{run}: {distance_rms(own.result.traces[0]):.3f} mm jaw_lab\'s step vs ArtiSynth '
                     f'ConstrainedBackwardEuler; {distance_rms(be.result.traces[0]):.3f} mm BackwardEuler-compatible '
                     f'step vs ArtiSynth BackwardEuler, {be.old_record_mm:.3f} mm vs the old record '
                     f'(jaw_lab\'s step: {own.old_record_mm:.2f} mm): the old gap is the integrator.')
    walls = _passive(m, 'stiffness', 'BackwardEuler').engagement
    sq = m.wall_squeeze
    lines.append(f'{sq.max_wall_N:.1f} N: ArtiSynth\'s lateral walls squeezing both condyles in stiffness '
                 f'({len(sq.samples_s)} samples, from {sq.samples_s[0]:.2f} s; jaw_lab\'s BackwardEuler step '
                 f'{max(walls["RLTRL"][2], walls["LLTRL"][2]):.2f} N): their net force on the jaw is '
                 f'{sq.max_net_N:.2f} N = {m.wall_net_per_newton:.4f} per N of squeeze, as the two mirrored wall rows '
                 'give; the motion hardly determines a squeeze, and the incisor agrees through it.')
    inc, forces, joints = m.drive_vs_rerun
    tmj = agreement(joints)[joints.columns.index('RTMJ')]
    lines.append(f'{m.rerun_vs_record_mm["lowerincisor"]:.2f} mm: today\'s ArtiSynth rerun of hingeopenchew (as '
                 f'probed) vs its old record; jaw_lab as probed is {m.drive_vs_record_mm:.2f} mm from the record and '
                 f'{distance_rms(inc):.2f} mm from the rerun (muscle forces r {mean_correlation(forces, 1.0):.3f}, '
                 f'RTMJ force r {tmj.correlation:.3f}, RMS {tmj.rms:.2f} N of {tmj.reference_range:.0f} N): the '
                 'record is not reproducible to better than the rerun\'s distance.')
    return lines


def artisynth_tables(m: ArtiSynthMeasurements) -> list[Table]:
    """Hemi per task, the phases, capacities and variants, the passive runs, the recorded drive."""
    hemi_rows = []
    for h in m.hemi:
        worst = int(np.argmax(h.max_pp))
        e = h.incisor_error_mm
        hemi_rows.append((h.task, fmt(_overall_pp(h), 3), f'{fmt(h.max_pp[worst], 1)} '
                          f'({h.muscles[worst]})', fmt(np.nanmin(h.correlation), 3),
                          fmt(h.rms_without_switch_pp.max(), 2),
                          f'{fmt(e[0], 3)} / {fmt(e[1], 3)}', f'{fmt(e[2], 3)} / {fmt(e[3], 3)}',
                          ', '.join(f'{fmt(s, 0)}' for s in h.switch_ms)))
    phase_rows = [(h.task, *(f'{fmt(h.phase_agreement(p)[0], 4)} / {fmt(h.phase_agreement(p)[1], 2)}'
                             for p in PHASES)) for h in m.hemi]
    cap_rows = [(t, fmt(a, 1), fmt(b, 1)) for t, (a, b) in m.capacities_N.items()]
    variant_rows = [(v, *(f'{fmt(m.variants_max_error_mm[v][t], 3)} / '
                          + (fmt(m.variants_vs_anchor_pp[v][t], 1) if v in m.variants_vs_anchor_pp else '0')
                          for t in HEMI_TASKS),
                     ' / '.join(fmt(m.variants_capacity_N[v][t], 1) for t in CLENCHES)
                     if v in m.variants_capacity_N else '(as B_paperscar)')
                    for v in m.variants_max_error_mm]
    passive_rows = []
    for p in m.passive:
        tr = {t.name.split(': ', 1)[1]: t for t in p.result.traces}
        muscle, constraint = tr['muscle force'], tr['constraint force']
        against = p.result.setup.split('; ')[1]
        passive_rows.append((p.result.name, against, fmt(distance_rms(tr['incisor displacement']), 3),
                             fmt(distance_rms(tr['rtmj displacement']), 3),
                             fmt(float(np.sqrt(np.mean((tr['jaw rotation about x'].ours
                                                         - tr['jaw rotation about x'].theirs) ** 2))), 4),
                             fmt(float(np.abs(muscle.ours - muscle.theirs).max()), 4),
                             fmt(float(np.abs(constraint.ours - constraint.theirs).max()), 3), fmt(p.old_record_mm, 3)))
    engaged_rows = [(f'{p.result.name}: {c}', fmt(a, 3), fmt(b, 3), fmt(fa, 2), fmt(fb, 2))
                    for p in m.passive for c, (a, b, fa, fb) in p.engagement.items() if max(b, fb) > 0]
    inc, forces, joints = m.drive_vs_rerun
    joint_rows = [(a.column, fmt(a.rms), fmt(a.max_abs), fmt(a.correlation, 3), fmt(a.reference_range))
                  for a in agreement(joints) if a.reference_range > 0]
    drive_rows = [('ArtiSynth rerun vs old record', fmt(m.rerun_vs_record_mm['lowerincisor']),
                   fmt(m.rerun_vs_record_mm['rtmj_condyle']), '–'),
                  ('jaw_lab (as probed) vs old record', fmt(m.drive_vs_record_mm), '–', '–'),
                  ('jaw_lab (as probed) vs ArtiSynth rerun', fmt(distance_rms(inc)), '–',
                   fmt(mean_correlation(forces, 1.0), 3))]
    return [
        flat_table('Hemi inverse vs ArtiSynth TrackingController (B_paperscar_incr)',
               ('task', 'excitation RMS pp', 'max pp (muscle)', 'min correlation', 'RMS without the release pp',
                'incisor error jaw_lab mean / max mm', 'ArtiSynth mean / max mm', "openers' release ms (ours, AS)"),
               hemi_rows),
        flat_table('Paper-style phase values: cosine / largest difference pp', ('task',) + PHASES, phase_rows),
        flat_table('Bite-force capacity, N (2 % force, 0.5 mm incisor)', ('clench', 'jaw_lab', 'ArtiSynth'), cap_rows),
        flat_table("ArtiSynth's own variants: largest incisor tracking error mm / excitation RMS pp vs "
                   'B_paperscar_incr; capacities N (DEV15 / DEV10 / IP)', ('variant',) + HEMI_TASKS + ('capacities',),
                   variant_rows),
        flat_table('Intact passive runs with forces', ('run', 'against', 'incisor RMS mm', 'right TMJ RMS mm',
                                                   'rotation RMS deg', 'muscle force max diff N',
                                                   'constraint force max diff N', 'old record RMS mm'), passive_rows),
        flat_table('Constraint engagement (10 ms samples)', ('run: constraint', 'engaged jaw_lab', 'engaged ArtiSynth',
                                                         'max N jaw_lab', 'max N ArtiSynth'), engaged_rows),
        flat_table('Recorded drive hingeopenchew', ('comparison', 'incisor RMS mm', 'right TMJ RMS mm',
                                                'muscle force correlation'), drive_rows),
        flat_table('hingeopenchew constraint forces: jaw_lab (as probed, hyoid fixed) vs ArtiSynth rerun, N',
               ('constraint', 'RMS difference', 'max difference', 'correlation', 'ArtiSynth range'), joint_rows),
    ]
