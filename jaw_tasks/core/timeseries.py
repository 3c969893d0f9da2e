"""Time series of a run: one row per step, named columns, CSV round trip.

Row ``i`` holds the state at ``t_i`` (pose, twist, incisor), the target for the step, the
activations applied over ``[t_i, t_i + h]``, the muscle and constraint forces of that step and
the controller's QP diagnostics. SI units in the arrays; the CSV header names each unit.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from jaw_sim.rotations import matrix_from_quaternion_xyzw, quaternion_xyzw
from jaw_tasks.core.errors import TaskError

Array = NDArray[np.float64]

#: Vector columns: name -> component suffixes.
_XYZ = ('x', 'y', 'z')
VECTOR_COLUMNS = {
    'p_m': _XYZ, 'quaternion': ('x', 'y', 'z', 'w'), 'twist': ('vx', 'vy', 'vz', 'wx', 'wy', 'wz'),
    'incisor_m': _XYZ, 'target_incisor_m': _XYZ, 'target_p_m': _XYZ, 'target_quaternion': ('x', 'y', 'z', 'w'),
    'scar_force_N': _XYZ,
}
SCALAR_COLUMNS = ('t_s', 'position_error_m', 'orientation_error_rad', 'qp_iterations', 'qp_solve_time_s',
                  'compute_time_s', 'held', 'late')


@dataclass
class TimeSeries:
    """Columns of a run (arrays with one row per step) and the names of their components.

    ``columns`` holds :data:`SCALAR_COLUMNS` (N,; ``late`` is 1 where the step applied the previous
    step's activations because its answer came too late, real time only), :data:`VECTOR_COLUMNS` (N, k), and per-name
    blocks: ``activation`` (N, n_act; ``excitation`` beside it when the controller had activation
    dynamics), ``muscle_length_m``, ``muscle_tension_N``,
    ``muscle_active_N`` (N, n_lines), ``constraint_force_N``, ``target_force_N`` (N, nc);
    ``qp_status`` is a list of strings.
    """

    activation_names: tuple[str, ...]
    line_names: tuple[str, ...]
    constraint_names: tuple[str, ...]
    columns: dict[str, Array] = field(default_factory=dict)
    qp_status: list[str] = field(default_factory=list)

    @property
    def n(self) -> int:
        """Number of rows."""
        return len(self.columns['t_s'])

    def __getitem__(self, name: str) -> Array:
        return self.columns[name]

    def blocks(self) -> dict[str, tuple[str, ...]]:
        """Per-name block columns and their component names."""
        excitation = {'excitation': self.activation_names} if 'excitation' in self.columns else {}
        return {'activation': self.activation_names, **excitation, 'muscle_length_m': self.line_names,
                'muscle_tension_N': self.line_names, 'muscle_active_N': self.line_names,
                'constraint_force_N': self.constraint_names, 'target_force_N': self.constraint_names}

    def header(self) -> list[str]:
        """CSV header: one name per component, e.g. ``p_m.x``, ``activation.RAT``."""
        names = list(SCALAR_COLUMNS)
        for col, comps in {**VECTOR_COLUMNS, **self.blocks()}.items():
            names += [f'{col}.{c}' for c in comps]
        return names + ['qp_status']

    def to_csv(self, path: Path) -> Path:
        """Write the series as CSV (full float precision); returns ``path``."""
        table = [self.columns[c][:, None] for c in SCALAR_COLUMNS]
        table += [self.columns[c] for c in {**VECTOR_COLUMNS, **self.blocks()}]
        data = np.hstack(table)
        with open(path, 'w', newline='', encoding='utf-8') as f:
            writer = csv.writer(f)
            writer.writerow(self.header())
            for row, status in zip(data, self.qp_status):
                writer.writerow([repr(float(v)) for v in row] + [status])
        return path

    @classmethod
    def from_csv(cls, path: Path, activation_names: tuple[str, ...], line_names: tuple[str, ...],
                 constraint_names: tuple[str, ...]) -> TimeSeries:
        """Read a series written by :meth:`to_csv`."""
        series = cls(activation_names, line_names, constraint_names)
        with open(path, newline='', encoding='utf-8') as f:
            rows = list(csv.reader(f))
        if rows and activation_names and f'excitation.{activation_names[0]}' in rows[0]:
            series.columns['excitation'] = np.empty((0, len(activation_names)))  # the header has the block
        if not rows or rows[0] != series.header():
            raise TaskError(f'{path}: not a time series of this model (header differs)')
        values = np.array([[float(v) for v in r[:-1]] for r in rows[1:]]).reshape(len(rows) - 1, -1)
        k = 0
        for c in SCALAR_COLUMNS:
            series.columns[c] = values[:, k]
            k += 1
        for c, comps in {**VECTOR_COLUMNS, **series.blocks()}.items():
            series.columns[c] = values[:, k:k + len(comps)]
            k += len(comps)
        series.qp_status = [r[-1] for r in rows[1:]]
        return series

    def rotation(self, i: int) -> Array:
        """Orientation matrix of row ``i``."""
        return matrix_from_quaternion_xyzw(self.columns['quaternion'][i])


class TimeSeriesBuilder:
    """Accumulates rows, then freezes them into a :class:`TimeSeries`."""

    def __init__(self, activation_names: tuple[str, ...], line_names: tuple[str, ...],
                 constraint_names: tuple[str, ...]) -> None:
        self._names = (activation_names, line_names, constraint_names)
        self._rows: dict[str, list] = {}
        self._status: list[str] = []

    def append(self, **values: object) -> None:
        """Add one row; keys are column names (``R`` and ``target_R`` become quaternions)."""
        for key in ('R', 'target_R'):
            if key in values:
                values[key.replace('R', 'quaternion')] = quaternion_xyzw(values.pop(key))  # type: ignore[arg-type]
        self._status.append(str(values.pop('qp_status')))
        for key, value in values.items():
            self._rows.setdefault(key, []).append(value)

    def build(self) -> TimeSeries:
        """The series so far (copies)."""
        series = TimeSeries(*self._names)
        series.columns = {k: np.array(v, dtype=float) for k, v in self._rows.items()}
        series.qp_status = list(self._status)
        return series
