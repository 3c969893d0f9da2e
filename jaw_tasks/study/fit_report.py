"""The report of a fit study folder: calibrated values, fit per column, profiles, predictions.

Reads ``fit.json`` (written by :func:`jaw_tasks.study.fit.run_fit_study`) and writes ``report.md``
and ``profiles.png`` beside it. Tables: the calibrated values with the interval each profile allows;
the fit per column (RMS difference in percentage points and cosine) of the uncalibrated and the
calibrated patient; the leave-one-column-out predictions; the observed and predicted activations of
the reported muscles; and, when the fit ran them, the predictions of outputs that were not fitted
(clench activations, bite-force capacity, tracking errors, TMJ forces).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt

from jaw_tasks.analysis.report_tables import Table
from jaw_tasks.core.errors import TaskError

DPI = 100


def write_fit_report(study_dir: Path) -> Path:
    """Write ``report.md`` and ``profiles.png`` of the fit in ``study_dir``; returns the Markdown path.

    Raises
    ------
    TaskError
        ``study_dir`` holds no readable ``fit.json``.
    """
    path = study_dir / 'fit.json'
    try:
        fit = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise TaskError(f'{path}: not a fit result ({err})') from None
    tables = [_values_table(fit), _columns_table(fit), *_activation_tables(fit['columns_pct'])]
    if 'leave_one_out' in fit:
        tables.append(_loo_table(fit))
    if 'predictions' in fit:
        tables += _prediction_tables(fit['predictions'])
    _plot_profiles(fit, study_dir / 'profiles.png')
    lines = [f'# Calibration: {fit["study"]}', '',
             f'Objective {fit["objective_pp"]:.2f} pp (RMS activation difference over the fitted columns) after '
             f'{fit["evaluations"]} evaluations, {len(fit["failed_evaluations"])} failed; seed {fit["seed"]}.', '',
             *[t.markdown() for t in tables],
             '![Objective along each parameter, the others at the optimum](profiles.png)', '']
    out = study_dir / 'report.md'
    out.write_text('\n'.join(lines))
    return out


def _values_table(fit: dict[str, Any]) -> Table:
    rows = tuple((name, f'{value:.6g}', *_interval_cells(fit['profiles'][name])) if name in fit['profiles']
                 else (name, f'{value:.6g}', '', '') for name, value in fit['values'].items())
    return Table('Calibrated values (interval: objective within delta of the optimum, others fixed; '
                 '≤ / ≥: not crossed within the largest step probed, the interval is wider)',
                 (('value', 1), ('interval', 2)), ('parameter', '', 'low', 'high'), rows)


def _interval_cells(profile: dict[str, Any]) -> tuple[str, str]:
    """The interval's low and high end: a crossing, ``(bound)``, or ``≤`` / ``≥`` the largest step probed."""
    (low, high), (low_end, high_end) = profile['interval'], profile['interval_ends']

    def cell(value: float, end: str, beyond: str) -> str:
        return {'crossed': f'{value:.6g}', 'bound': f'{value:.6g} (bound)', 'probe_end': f'{beyond} {value:.6g}'}[end]
    return cell(low, low_end, '≤'), cell(high, high_end, '≥')


def _columns_table(fit: dict[str, Any]) -> Table:
    rows = tuple((column, f'{fit["uncalibrated_per_column"][column]["rms_pp"]:.1f}',
                  f'{fit["uncalibrated_per_column"][column]["cosine"]:.2f}', f'{values["rms_pp"]:.1f}',
                  f'{values["cosine"]:.2f}') for column, values in fit['per_column'].items())
    return Table('Fit per column (RMS difference, percentage points; cosine of the activation patterns)',
                 (('uncalibrated', 2), ('calibrated', 2)), ('column', 'RMS pp', 'cosine', 'RMS pp', 'cosine'), rows)


def _activation_tables(columns_pct: dict[str, dict[str, list[float]]]) -> list[Table]:
    labels = list(columns_pct)
    names = list(columns_pct['observed'])
    tables = []
    for j, column in enumerate(('REST', 'peak REST→OPEN', 'OPEN', 'peak OPEN→CLOSE', 'CLOSE')):
        rows = tuple((m, *[f'{columns_pct[label][m][j]:.1f}' for label in labels]) for m in names)
        tables.append(Table(f'Activation (%) in column {column}', tuple((label, 1) for label in labels),
                            ('muscle', *[''] * len(labels)), rows))
    return tables


def _loo_table(fit: dict[str, Any]) -> Table:
    rows = tuple((column, f'{v["rms_pp"]:.1f}', f'{v["cosine"]:.2f}', f'{v["fit_objective_pp"]:.1f}')
                 for column, v in fit['leave_one_out'].items())
    return Table('Leave one column out: fit on the other four, predict this one',
                 (('predicted column', 2), ('fit on the others', 1)), ('column', 'RMS pp', 'cosine', 'objective pp'),
                 rows)


def _prediction_tables(predictions: dict[str, dict[str, Any]]) -> list[Table]:
    patients = list(predictions)
    clenches = [k.split(':', 1)[1] for k in predictions[patients[0]] if k.startswith('capacity:')]
    capacity_rows = tuple((name, *[_capacity(predictions[p].get(f'capacity:{name}', {})) for p in patients])
                          for name in clenches)
    joint_rows = tuple((key.split(':', 1)[1], *[_joint(predictions[p][key]) for p in patients])
                       for key in predictions[patients[0]] if key.startswith('run:'))
    error_rows = tuple((key.split(':', 1)[1], *[_errors(predictions[p][key]) for p in patients])
                       for key in predictions[patients[0]] if key.startswith('run:'))
    group, blank = tuple((p, 1) for p in patients), [''] * len(patients)
    return [Table('Predicted bite-force capacity (N; not fitted)', group, ('clench', *blank), capacity_rows),
            Table('Predicted TMJ force, max / end (N; not fitted)', group, ('run', *blank), joint_rows),
            Table('Predicted mean incisor error x / y / z (mm); max activation (%)', group, ('run', *blank),
                  error_rows)]


def _capacity(result: dict[str, Any]) -> str:
    return result['error'] if 'error' in result else f'{result["capacity_N"]:.1f}'


def _joint(result: dict[str, Any]) -> str:
    if 'error' in result:
        return str(result['error'])
    return f'{result["max_joint_force_N"]:.1f} / {result["end_joint_force_N"]:.1f}'


def _errors(result: dict[str, Any]) -> str:
    if 'error' in result:
        return result['error']
    x, y, z = result['incisor_error_mm'].values()
    return f'{x:.3f} / {y:.3f} / {z:.3f}; {result["max_activation_pct"]:.0f} %'


def _plot_profiles(fit: dict[str, Any], path: Path) -> None:
    profiles = fit['profiles']
    fig, axes = plt.subplots(1, max(len(profiles), 1), figsize=(3.2 * max(len(profiles), 1), 2.8), squeeze=False)
    for ax, (name, profile) in zip(axes[0], profiles.items()):
        ax.plot(profile['values'], profile['objective_pp'], 'o-', ms=3)
        ax.axvspan(*profile['interval'], color='tab:green', alpha=0.2)
        ax.axvline(fit['values'][name], color='k', lw=0.8)
        ax.set_xlabel(name, fontsize=8)
        ax.set_ylabel('objective (pp)', fontsize=8)
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
