"""Report of a study folder: ``report.md`` with tables and PNG figures, by study kind.

* ``bite_force_map``: one heat map of the capacity (N) over opening x deviation per patient (and
  controller), side by side, with the paper's clench postures IP (0, 0), DEV10 (0, 10) and DEV15
  (0, 15) marked where the grid contains them.
* ``sensitivity``: per output, a tornado chart (the range of the output over each parameter's values,
  relative to the baseline) and a table ranking the parameters by that range.
* every kind: runs by status, and the failed runs with their errors.

The report starts with its findings (:func:`study_findings`, :mod:`jaw_tasks.analysis.findings`):
the runs ok and failed, the capacity range and the capacity at the paper's postures beside the
paper's clench targets, or each output's most influential parameter.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from jaw_tasks.analysis.findings import INFO, PROBLEM, Finding, FindingGroup, findings_markdown, number
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.tasks import PAPER_BITE_FORCE_N
from jaw_tasks.study.spec import Study, load_study

#: The paper's clench postures as grid points (opening mm, deviation mm), see jaw_tasks.study.postures.
PAPER_POINTS = {'IP': (0.0, 0.0), 'DEV10': (0.0, 10.0), 'DEV15': (0.0, 15.0)}
#: Movement outputs of a sensitivity study: column -> label.
MOVEMENT_OUTPUTS = {'max_peak_pct': 'largest peak activation (%)', 'RDI_peak_pct': 'RDI peak (%)',
                    'RSP_peak_pct': 'RSP peak (%)', 'n_saturated_end': 'muscles saturated at the end (count)',
                    'incisor_error_mean_mm': 'mean incisor error (mm)'}


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=110, bbox_inches='tight')
    return path


def _md_table(frame: pd.DataFrame, floatfmt: str = '.1f') -> str:
    cols = list(frame.columns)
    lines = ['| ' + ' | '.join(map(str, cols)) + ' |', '|' + '---|' * len(cols)]
    for _, row in frame.iterrows():
        cells = [format(v, floatfmt) if isinstance(v, float) else str(v) for v in row]
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def capacity_grids(table: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """Capacity (N) per (patient / controller) as an opening (rows) x deviation (columns) grid."""
    grids = {}
    for (patient, controller), group in table.groupby(['patient', 'controller'], sort=False):
        name = patient if table['controller'].nunique() == 1 else f'{patient} / {controller}'
        grids[name] = group.pivot_table(index='grid.opening_mm', columns='grid.deviation_mm', values='capacity_N')
    return grids


def bite_force_map_figure(grids: dict[str, pd.DataFrame], path: Path) -> Path:
    """Heat maps of :func:`capacity_grids`, side by side, IP/DEV10/DEV15 marked."""
    fig = Figure(figsize=(5.2 * len(grids), 4.4))
    vmax = max(float(np.nanmax(g.to_numpy())) for g in grids.values())
    for i, (name, grid) in enumerate(grids.items()):
        ax = fig.add_subplot(1, len(grids), i + 1)
        dev, opening = grid.columns.to_numpy(float), grid.index.to_numpy(float)
        image = ax.pcolormesh(_edges(dev), _edges(opening), grid.to_numpy(), vmin=0.0, vmax=vmax, cmap='viridis')
        for r, o in enumerate(opening):
            for c, d in enumerate(dev):
                value = grid.to_numpy()[r, c]
                ax.text(d, o, '-' if np.isnan(value) else f'{value:.0f}', ha='center', va='center', fontsize=7,
                        color='white' if value < 0.6 * vmax else 'black')
        for label, (o, d) in PAPER_POINTS.items():
            if np.isclose(opening, o).any() and np.isclose(dev, d).any():
                ax.plot(d, o, marker='o', markersize=15, markerfacecolor='none', markeredgecolor='red', mew=2)
                ax.annotate(label, (d, o), xytext=(0, 11), textcoords='offset points', color='red', fontsize=9,
                            fontweight='bold', ha='center', va='bottom')
        ax.set(title=name, xlabel='lateral deviation of the incisor (mm, + = left)', ylabel='incisor opening (mm)')
        fig.colorbar(image, ax=ax, label='bite-force capacity (N)')
    return _save(fig, path)


def _edges(centres: np.ndarray) -> np.ndarray:
    if len(centres) == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])


def sensitivity_effects(table: pd.DataFrame) -> pd.DataFrame:
    """Per output and parameter: baseline, lowest and highest value over the sweep, and the range.

    Outputs are the capacity (N) of every capacity task and, for every movement task, the columns of
    :data:`MOVEMENT_OUTPUTS`. Failed runs are left out (and listed in the report).
    """
    ok = table[table['status'] == 'ok'].copy()
    peak_cols = [c for c in ok.columns if c.endswith('_peak_pct')]
    ok['max_peak_pct'] = ok[peak_cols].max(axis=1)
    ok['incisor_error_mean_mm'] = np.sqrt(sum(ok[f'incisor_error_mean_abs_{a}_mm'] ** 2 for a in 'xyz'))
    rows = []
    for task, group in ok.groupby('task', sort=False):
        outputs = {'capacity_N': 'capacity (N)'} if group['capacity_search'].all() else MOVEMENT_OUTPUTS
        base = group[group['sensitivity.parameter'] == 'baseline']
        if base.empty:
            continue
        for column, label in outputs.items():
            b = float(base[column].iloc[0])
            for parameter, sweep in group[group['sensitivity.parameter'] != 'baseline'].groupby('sensitivity.parameter',
                                                                                                sort=False):
                values = sweep[column].to_numpy(float)
                lo_i, hi_i = int(np.argmin(values)), int(np.argmax(values))
                rows.append({'task': task, 'output': label, 'parameter': parameter, 'baseline': b,
                             'low': float(values[lo_i]), 'low at': sweep['sensitivity.value'].iloc[lo_i],
                             'high': float(values[hi_i]), 'high at': sweep['sensitivity.value'].iloc[hi_i],
                             'range': float(max(values.max(), b) - min(values.min(), b))})
    return pd.DataFrame(rows)


def tornado_figure(effects: pd.DataFrame, path: Path) -> Path:
    """One tornado chart per (task, output): a bar per parameter over its values and the baseline, baseline line."""
    panels = list(effects.groupby(['task', 'output'], sort=False))
    cols = 2
    fig = Figure(figsize=(12, 2.0 + 2.6 * ((len(panels) + 1) // cols)))
    for i, ((task, output), unsorted) in enumerate(panels):
        ax = fig.add_subplot((len(panels) + 1) // cols, cols, i + 1)
        group = unsorted.sort_values('range')
        base = float(group['baseline'].iloc[0])
        y = np.arange(len(group))
        left = np.minimum(group['low'], base)  # the bar spans the sweep and the baseline
        ax.barh(y, np.maximum(group['high'], base) - left, left=left, color='tab:blue', alpha=0.75)
        ax.axvline(base, color='k', lw=1)
        ax.set_yticks(y, group['parameter'], fontsize=7)
        ax.set_title(f'{task}: {output}', fontsize=9)
        ax.tick_params(axis='x', labelsize=7)
    fig.tight_layout()
    return _save(fig, path)


def study_findings(study: Study, table: pd.DataFrame, grids: dict[str, pd.DataFrame],
                   effects: pd.DataFrame | None) -> list[FindingGroup]:
    """The findings of a study: its runs, and by kind the capacity range or the most influential parameters."""
    counts = table['status'].value_counts().to_dict()
    ok, failed = int(counts.get('ok', 0)), int(counts.get('failed', 0))
    runs = [Finding(f'{ok} of {len(study.runs)} runs ok, {failed} failed', PROBLEM if failed else INFO,
                    {'ok': float(ok), 'failed': float(failed)})]
    runs += [Finding(f'failed: {r.patient} / {r.task}: {r.error}', PROBLEM)
             for r in table[table['status'] == 'failed'].head(3).itertuples()]
    groups = [FindingGroup('Runs', tuple(runs))]
    for name, grid in grids.items():
        values = grid.stack()
        (o_hi, d_hi), (o_lo, d_lo) = values.idxmax(), values.idxmin()
        lines = [Finding(f'capacity {number(values.max(), 0)} N at opening {number(o_hi, 0)} mm, deviation '
                         f'{number(d_hi, 0)} mm; lowest {number(values.min(), 0)} N at {number(o_lo, 0)} mm, '
                         f'{number(d_lo, 0)} mm', INFO, {'max_N': float(values.max()), 'min_N': float(values.min())})]
        for label, (o, d) in PAPER_POINTS.items():
            if (o, d) in values.index:
                lines.append(Finding(f'{label}: capacity {number(values[(o, d)], 1)} N; the paper reports none, only '
                                     f'its clench target {number(PAPER_BITE_FORCE_N[label], 0)} N', INFO,
                                     {'capacity_N': float(values[(o, d)])}))
        groups.append(FindingGroup(f'Bite-force capacity: {name}', tuple(lines)))
    if effects is not None and not effects.empty:
        top = effects.sort_values('range', ascending=False).groupby(['task', 'output'], sort=False).head(1)
        groups.append(FindingGroup('Most influential parameter per output', tuple(
            Finding(f'{r.task}: {r.output}: {r.parameter} (range {number(r.range, 2)}, baseline '
                    f'{number(r.baseline, 2)})', INFO, {'range': float(r.range)}) for r in top.itertuples())))
    return groups


def write_study_report(study_dir: Path) -> Path:
    """Write ``report.md`` (and figures) of a study folder; returns its path.

    Raises
    ------
    TaskError
        The folder has no ``results.parquet`` or ``study.yaml``.
    """
    study_dir = Path(study_dir)
    if not (study_dir / 'results.parquet').exists() or not (study_dir / 'study.yaml').exists():
        raise TaskError(f'{study_dir}: not a study folder (needs results.parquet and study.yaml)')
    study: Study = load_study(study_dir / 'study.yaml')
    table = pd.read_parquet(study_dir / 'results.parquet')
    counts = table['status'].value_counts().to_dict()
    grids = capacity_grids(table) if study.kind == 'bite_force_map' and 'grid.opening_mm' in table else {}
    effects = sensitivity_effects(table) if study.kind == 'sensitivity' and 'sensitivity.parameter' in table else None
    findings = study_findings(study, table, grids, effects)
    lines = [f'# Study {study.name} ({study.kind})', '', findings_markdown(findings),
             f'{len(table)} of {len(study.runs)} runs in the table: {counts.get("ok", 0)} ok, '
             f'{counts.get("failed", 0)} failed. Table: `results.parquet` '
             f"(`pandas.read_parquet('{study_dir / 'results.parquet'}')`).", '']
    if grids:
        bite_force_map_figure(grids, study_dir / 'bite_force_map.png')
        lines += ['## Bite-force capacity map', '', '![bite-force map](bite_force_map.png)', '']
        for name, grid in grids.items():
            frame = grid.reset_index().rename(columns={'grid.opening_mm': 'opening mm \\ deviation mm'})
            frame.columns = [str(c) for c in frame.columns]
            lines += [f'### {name}: capacity (N)', '', _md_table(frame, '.1f'), '']
    if effects is not None:
        if not effects.empty:
            tornado_figure(effects, study_dir / 'tornado.png')
            lines += ['## Sensitivity (one at a time)', '', '![tornado charts](tornado.png)', '',
                      'Ranking: parameters by the range of each output over their sweep (baseline included).', '']
            for (task, output), group in effects.groupby(['task', 'output'], sort=False):
                ranked = group.sort_values('range', ascending=False).drop(columns=['task', 'output'])
                lines += [f'### {task}: {output}', '', _md_table(ranked, '.2f'), '']
    if study.kind == 'runs':
        cols = [c for c in ('patient', 'controller', 'task', 'status', 'capacity_N', 'bite_force_hold_mean_N',
                            'max_end_activation_pct', 'n_saturated_end') if c in table]
        lines += ['## Runs', '', _md_table(table[cols], '.1f'), '']
    failed = table[table['status'] == 'failed']
    if not failed.empty:
        lines += ['## Failed runs', '', _md_table(failed[['patient', 'controller', 'task', 'error']]), '']
    path = study_dir / 'report.md'
    path.write_text('\n'.join(lines))
    return path
