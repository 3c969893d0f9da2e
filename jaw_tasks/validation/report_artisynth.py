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
from jaw_tasks.validation.compare import Trace, distance_rms, mean_correlation
from jaw_tasks.validation.drive_rerun import ours_vs_rerun, rerun_vs_record
from jaw_tasks.validation.hemi_inverse import (
    PHASES,
    HemiComparison,
    capacities,
    compare_task,
    hemi_run,
    variant_behaviour,
)
from jaw_tasks.validation.passive_forces import STEPPINGS, PassiveComparison, passive_forces
from jaw_tasks.validation.reference_artisynth import HEMI_TASKS, HEMI_VARIANTS
from jaw_tasks.validation.runs_forward import AS_PROBED, hingeopenchew
from jaw_tasks.validation.runs_passive import RunResult


@dataclass(frozen=True)
class ArtiSynthMeasurements:
    """Everything the ArtiSynth sections report."""

    hemi: tuple[HemiComparison, ...]
    capacities_N: dict[str, tuple[float, float]]
    variants_max_error_mm: dict[str, dict[str, float]]
    passive: tuple[PassiveComparison, ...]
    rerun_vs_record_mm: dict[str, float]
    drive_vs_rerun: tuple[Trace, Trace]
    drive_vs_record_mm: float

    def runs(self) -> tuple[RunResult, ...]:
        """The comparisons as report runs (their traces get overlays and agreement tables)."""
        return tuple(h.result for h in self.hemi) + tuple(p.result for p in self.passive)


def measure_artisynth(progress: Callable[[str], None] = print) -> ArtiSynthMeasurements:
    """Run jaw_lab on every ArtiSynth rerun and compare (about 30 s here)."""
    hemi = []
    for task in HEMI_TASKS:
        hemi.append(compare_task(task, hemi_run(task)))
        progress(f'[ArtiSynth hemi] {task}: excitation RMS {np.sqrt(np.mean(hemi[-1].rms_pp ** 2)):.2f} pp')
    caps = capacities()
    progress('[ArtiSynth hemi] capacities ' + ', '.join(f'{t} {a:.0f}/{b:.0f} N' for t, (a, b) in caps.items()))
    passive = []
    for run in ('incisorForce', 'stiffness'):
        for stepping in STEPPINGS:
            passive.append(passive_forces(run, stepping))
            progress(f'[ArtiSynth passive] {run} {stepping} step: incisor {distance_rms(passive[-1].result.traces[0]):.3f}'
                     f' mm, old record {passive[-1].old_record_mm:.3f} mm')
    probed = hingeopenchew(drive=AS_PROBED)
    return ArtiSynthMeasurements(tuple(hemi), caps, {v: variant_behaviour(v) for v in HEMI_VARIANTS}, tuple(passive),
                                 rerun_vs_record(), ours_vs_rerun(probed), distance_rms(probed.traces[0]))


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
        f'{max(np.sqrt(np.mean(h.rms_pp ** 2)) for h in m.hemi if h.task != "open_to_close"):.3f} pp: largest '
        'excitation RMS over all muscles of the other four tasks, with ArtiSynth\'s target timing (its motion '
        'target leads one step).',
        f'{oc.phase_agreement("peak")[1]:.1f} pp at peak OPEN->CLOSE: the one-step response of the openers and '
        f'geniohyoids to the RTMJ changing eminence segment, at {oc.switch_ms[0]:.0f} ms in jaw_lab and '
        f'{oc.switch_ms[1]:.0f} ms in ArtiSynth; without ±3 steps around it the RMS is '
        f'{oc.rms_without_switch_pp.max():.2f} pp at most.',
        'capacities ' + ' / '.join(f'{a:.1f}' for a, _ in m.capacities_N.values()) + ' N (jaw_lab) vs '
        + ' / '.join(f'{b:.1f}' for _, b in m.capacities_N.values()) + ' N (ArtiSynth), DEV15 / DEV10 / IP.',
        f'{m.variants_max_error_mm["B_paperscar"]["open_to_close"]:.1f} mm: ArtiSynth\'s own largest OPEN->CLOSE '
        'incisor error in its default (non-incremental) mode; '
        f'{m.variants_max_error_mm["A_jawhemi"]["rest_to_open"]:.1f} mm REST->OPEN with JawHemi\'s coded scar.',
    ]
    for run in ('incisorForce', 'stiffness'):
        own, be = _passive(m, run, 'jaw_lab'), _passive(m, run, 'BackwardEuler')
        lines.append(f'{run}: {distance_rms(own.result.traces[0]):.3f} mm jaw_lab\'s step vs ArtiSynth '
                     f'ConstrainedBackwardEuler; {distance_rms(be.result.traces[0]):.3f} mm BackwardEuler-compatible '
                     f'step vs ArtiSynth BackwardEuler, {be.old_record_mm:.3f} mm vs the old record '
                     f'(jaw_lab\'s step: {own.old_record_mm:.2f} mm): the old gap is the integrator.')
    walls = _passive(m, 'stiffness', 'BackwardEuler').engagement
    lines.append(f'{walls["RLTRL"][3]:.1f} N: ArtiSynth\'s lateral-wall squeeze in stiffness (jaw_lab '
                 f'{max(walls["RLTRL"][2], walls["LLTRL"][2]):.2f} N): the two walls\' rows are dependent, equal and '
                 'opposite forces cancel, the motion does not determine them.')
    inc, forces = m.drive_vs_rerun
    lines.append(f'{m.rerun_vs_record_mm["lowerincisor"]:.2f} mm: today\'s ArtiSynth rerun of hingeopenchew vs its '
                 f'old record, more than jaw_lab\'s 1.71 mm; jaw_lab as probed {distance_rms(inc):.2f} mm from the '
                 f'rerun (muscle forces r {mean_correlation(forces, 1.0):.3f}).')
    return lines


def _fmt(x: float, digits: int = 2) -> str:
    return '–' if not np.isfinite(x) else f'{x:.{digits}f}'


def _table(title: str, columns: tuple[str, ...], rows: list[tuple[str, ...]]) -> Table:
    return Table(title, tuple((c, 1) for c in columns[1:]), (columns[0],) + ('',) * (len(columns) - 1), tuple(rows))


def artisynth_tables(m: ArtiSynthMeasurements) -> list[Table]:
    """Hemi per task, the phases, capacities and variants, the passive runs, the recorded drive."""
    hemi_rows = []
    for h in m.hemi:
        worst = int(np.argmax(h.max_pp))
        e = h.incisor_error_mm
        hemi_rows.append((h.task, _fmt(np.sqrt(np.mean(h.rms_pp ** 2)), 3), f'{_fmt(h.max_pp[worst], 1)} '
                          f'({h.muscles[worst]})', _fmt(np.nanmin(h.correlation), 3),
                          _fmt(h.rms_without_switch_pp.max(), 2),
                          f'{_fmt(e[0], 3)} / {_fmt(e[1], 3)}', f'{_fmt(e[2], 3)} / {_fmt(e[3], 3)}',
                          ', '.join(f'{_fmt(s, 0)}' for s in h.switch_ms)))
    phase_rows = [(h.task, *(f'{_fmt(h.phase_agreement(p)[0], 4)} / {_fmt(h.phase_agreement(p)[1], 2)}'
                             for p in PHASES)) for h in m.hemi]
    cap_rows = [(t, _fmt(a, 1), _fmt(b, 1)) for t, (a, b) in m.capacities_N.items()]
    variant_rows = [(v, *(_fmt(m.variants_max_error_mm[v][t], 3) for t in HEMI_TASKS)) for v in m.variants_max_error_mm]
    passive_rows = []
    for p in m.passive:
        tr = {t.name.split(': ', 1)[1]: t for t in p.result.traces}
        muscle, constraint = tr['muscle force'], tr['constraint force']
        passive_rows.append((p.result.name, p.result.setup.split('; ')[1], _fmt(distance_rms(tr['incisor displacement']), 3),
                             _fmt(distance_rms(tr['rtmj displacement']), 3),
                             _fmt(float(np.sqrt(np.mean((tr['jaw rotation about x'].ours
                                                         - tr['jaw rotation about x'].theirs) ** 2))), 4),
                             _fmt(float(np.abs(muscle.ours - muscle.theirs).max()), 4),
                             _fmt(float(np.abs(constraint.ours - constraint.theirs).max()), 3), _fmt(p.old_record_mm, 3)))
    engaged_rows = [(f'{p.result.name}: {c}', _fmt(a, 3), _fmt(b, 3), _fmt(fa, 2), _fmt(fb, 2))
                    for p in m.passive for c, (a, b, fa, fb) in p.engagement.items() if max(b, fb) > 0]
    inc, forces = m.drive_vs_rerun
    drive_rows = [('ArtiSynth rerun vs old record', _fmt(m.rerun_vs_record_mm['lowerincisor']),
                   _fmt(m.rerun_vs_record_mm['rtmj_condyle']), '–'),
                  ('jaw_lab (as probed) vs old record', _fmt(m.drive_vs_record_mm), '–', '–'),
                  ('jaw_lab (as probed) vs ArtiSynth rerun', _fmt(distance_rms(inc)), '–',
                   _fmt(mean_correlation(forces, 1.0), 3))]
    return [
        _table('Hemi inverse vs ArtiSynth TrackingController (B_paperscar_incr)',
               ('task', 'excitation RMS pp', 'max pp (muscle)', 'min correlation', 'RMS without segment change pp',
                'incisor error jaw_lab mean / max mm', 'ArtiSynth mean / max mm', 'RTMJ segment change ms (ours, AS)'),
               hemi_rows),
        _table('Paper-style phase values: cosine / largest difference pp', ('task',) + PHASES, phase_rows),
        _table('Bite-force capacity, N (2 % force, 0.5 mm incisor)', ('clench', 'jaw_lab', 'ArtiSynth'), cap_rows),
        _table("ArtiSynth's own variants: largest incisor tracking error, mm", ('variant',) + HEMI_TASKS, variant_rows),
        _table('Intact passive runs with forces', ('run', 'against', 'incisor RMS mm', 'right TMJ RMS mm',
                                                   'rotation RMS deg', 'muscle force max diff N',
                                                   'constraint force max diff N', 'old record RMS mm'), passive_rows),
        _table('Constraint engagement (10 ms samples)', ('run: constraint', 'engaged jaw_lab', 'engaged ArtiSynth',
                                                         'max N jaw_lab', 'max N ArtiSynth'), engaged_rows),
        _table('Recorded drive hingeopenchew', ('comparison', 'incisor RMS mm', 'right TMJ RMS mm',
                                                'muscle force correlation'), drive_rows),
    ]
