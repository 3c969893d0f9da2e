"""Observed muscle patterns of the hinge movements, and how far a model's prediction is from them.

The observations are the paper's Table 2 (Stavness et al. 2010), shipped as
``jaw_tasks/core/data/paper_table2_hinge.yaml``: activation (% of maximum) and force (N, passive part
included) of the reported muscles in five columns — the start posture of REST→OPEN (REST), its
peak, its end posture (OPEN), the peak of OPEN→CLOSE and its end posture (CLOSE). Muscles the paper
did not report are absent and take no part in a comparison.

A prediction is read from two runs (:func:`hinge_columns`) the same way the summary reads a run
(:func:`jaw_tasks.core.summary.summarize`): first step, maximum over the run, last step. The fit of
a prediction to the observations (:func:`column_fit`) is, per column, the RMS difference of the
reported muscles' activations in percentage points and the cosine between the two activation
vectors (1 = the same pattern up to scale; an all-zero vector has cosine 0 with anything non-zero
and 1 with zero).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jaw_sim.config import load_yaml
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.summary import muscle_forces_N
from jaw_tasks.core.timeseries import TimeSeries

Array = NDArray[np.float64]

#: The five columns of the hinge table, in order.
COLUMNS = ('REST', 'peak_rest_to_open', 'OPEN', 'peak_open_to_close', 'CLOSE')

#: The paper's Table 2 as shipped with the package.
PAPER_TABLE2 = Path(__file__).resolve().parent / 'data' / 'paper_table2_hinge.yaml'


@dataclass(frozen=True)
class HingeColumns:
    """Activation and force of named activations in the five hinge columns.

    Parameters
    ----------
    names : tuple of str
        Activation codes (``'RPT'``, ...), one row each.
    activation : ndarray, shape (n, 5)
        Activation as a fraction of maximum, in [0, 1].
    force_N : ndarray, shape (n, 5), optional
        Force per activation, N (summed tension of its lines, passive part included).
    source : str
        Where the numbers come from.
    """

    names: tuple[str, ...]
    activation: Array
    force_N: Array | None = None
    source: str = ''

    def rows(self, names: Sequence[str]) -> HingeColumns:
        """The columns of ``names`` only, in that order.

        Raises
        ------
        TaskError
            A name is not among :attr:`names`.
        """
        missing = [n for n in names if n not in self.names]
        if missing:
            raise TaskError(f'hinge columns: {missing} not among {list(self.names)}')
        index = [self.names.index(n) for n in names]
        force = None if self.force_N is None else self.force_N[index]
        return HingeColumns(tuple(names), self.activation[index], force, self.source)


def load_hinge_observations(path: str | Path = PAPER_TABLE2) -> HingeColumns:
    """Read observed hinge columns from YAML (the layout of ``paper_table2_hinge.yaml``).

    Raises
    ------
    TaskError
        Missing or unknown keys, columns other than :data:`COLUMNS`, a row without five finite
        values, an activation outside [0, 100] % or a negative force; the message names the field.
    """
    data = load_yaml(path)
    where = str(path)
    unknown = set(data) - {'source', 'columns', 'activation_pct', 'force_N'}
    if unknown:
        raise TaskError(f'{where}: unknown keys {sorted(unknown)}; allowed: source, columns, activation_pct, force_N')
    if tuple(data.get('columns', ())) != COLUMNS:
        raise TaskError(f'{where}: columns must be {list(COLUMNS)}, got {data.get("columns")!r}')
    activation = _table(data.get('activation_pct'), f'{where}: activation_pct', 0.0, 100.0)
    if not activation:
        raise TaskError(f'{where}: activation_pct names no muscle')
    names = tuple(activation)
    force = None
    if 'force_N' in data:
        forces = _table(data['force_N'], f'{where}: force_N', 0.0, None)
        if set(forces) != set(names):
            raise TaskError(f'{where}: force_N must name the muscles of activation_pct {list(names)}, '
                            f'got {list(forces)}')
        force = np.array([forces[n] for n in names])
    return HingeColumns(names, np.array([activation[n] for n in names]) / 100.0, force, str(data.get('source', '')))


def _table(rows: Any, where: str, lo: float, hi: float | None) -> dict[str, list[float]]:
    if not isinstance(rows, dict):
        raise TaskError(f'{where}: must be a mapping muscle -> five values, got {type(rows).__name__}')
    out = {}
    for name, values in rows.items():
        try:
            row = [float(v) for v in values]
        except (TypeError, ValueError):
            raise TaskError(f'{where}.{name}: must be five numbers, got {values!r}') from None
        if len(row) != len(COLUMNS) or not all(np.isfinite(row)):
            raise TaskError(f'{where}.{name}: must be {len(COLUMNS)} finite numbers ({", ".join(COLUMNS)}), '
                            f'got {values!r}')
        bad = [v for v in row if v < lo or (hi is not None and v > hi)]
        if bad:
            allowed = f'[{lo:g}, {hi:g}]' if hi is not None else f'[{lo:g}, inf)'
            raise TaskError(f'{where}.{name}: {bad[0]!r} outside the allowed range {allowed}')
        out[str(name)] = row
    return out


def hinge_columns(rest_to_open: TimeSeries, open_to_close: TimeSeries) -> HingeColumns:
    """The five hinge columns of every activation, predicted by two runs.

    Parameters
    ----------
    rest_to_open, open_to_close : TimeSeries
        The two movements, run with the same model (same activation names).

    Raises
    ------
    TaskError
        The runs do not share their activation names.
    """
    if rest_to_open.activation_names != open_to_close.activation_names:
        raise TaskError('hinge columns: the two runs have different activations '
                        f'({list(rest_to_open.activation_names)} vs {list(open_to_close.activation_names)})')
    a1, a2 = rest_to_open['activation'], open_to_close['activation']
    f1, f2 = muscle_forces_N(rest_to_open), muscle_forces_N(open_to_close)
    activation = np.stack([a1[0], a1.max(axis=0), a1[-1], a2.max(axis=0), a2[-1]], axis=1)
    force = np.stack([f1[0], f1.max(axis=0), f1[-1], f2.max(axis=0), f2[-1]], axis=1)
    return HingeColumns(rest_to_open.activation_names, activation, force, 'prediction')


@dataclass(frozen=True)
class ColumnFit:
    """How well predicted hinge columns match observed ones.

    Parameters
    ----------
    rms_pp : ndarray, shape (5,)
        Per column, RMS activation difference over the observed muscles, percentage points.
    cosine : ndarray, shape (5,)
        Per column, cosine between the observed and the predicted activation vectors.
    """

    rms_pp: Array
    cosine: Array

    def objective(self, columns: Sequence[str] = COLUMNS) -> float:
        """RMS over ``columns`` of the per-column RMS differences, percentage points."""
        index = [_column_index(c) for c in columns]
        return float(np.sqrt(np.mean(self.rms_pp[index] ** 2)))

    def as_dict(self) -> dict[str, dict[str, float]]:
        """Per column ``{'rms_pp': ..., 'cosine': ...}`` (JSON-ready)."""
        return {c: {'rms_pp': float(r), 'cosine': float(k)} for c, r, k in zip(COLUMNS, self.rms_pp, self.cosine)}


def _column_index(column: str) -> int:
    if column not in COLUMNS:
        raise TaskError(f'hinge column {column!r} unknown; columns are {list(COLUMNS)}')
    return COLUMNS.index(column)


def column_fit(observed: HingeColumns, predicted: HingeColumns) -> ColumnFit:
    """Compare predicted columns with observed ones on the observed muscles.

    Raises
    ------
    TaskError
        An observed muscle is not among the predicted activations.
    """
    pred = predicted.rows(observed.names).activation
    diff_pp = 100.0 * (pred - observed.activation)
    rms = np.sqrt(np.mean(diff_pp ** 2, axis=0))
    return ColumnFit(rms, np.array([_cosine(observed.activation[:, j], pred[:, j]) for j in range(len(COLUMNS))]))


def _cosine(u: Array, v: Array) -> float:
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    if nu == 0.0 or nv == 0.0:
        return 1.0 if nu == nv else 0.0
    return float(u @ v / (nu * nv))
