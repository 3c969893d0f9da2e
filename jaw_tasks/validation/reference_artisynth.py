"""Reading the reruns of ArtiSynth itself with forces (``jaw_sim/data/reference_artisynth``, README there).

The files are CSV tables with a header row (SI units, the unit in every column name; the
``intact_forward`` folder keeps ArtiSynth's mm where its column names say so) and the hemi
capacity bisections as JSON. Units are converted where the comparisons use them, not here.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: The hemi variants ArtiSynth was run in (folders of ``hemi_inverse/``).
HEMI_VARIANTS = ('B_paperscar_incr', 'B_paperscar', 'A_jawhemi')
#: The paper's five tasks, in the order of its tables.
HEMI_TASKS = ('rest_to_open', 'open_to_close', 'clench_dev15', 'clench_dev10', 'clench_ip')


def reference_artisynth_dir() -> Path:
    """The installed copy of the ArtiSynth reruns (``jaw_sim/data/reference_artisynth``)."""
    return Path(str(resources.files('jaw_sim').joinpath('data/reference_artisynth')))


@dataclass(frozen=True)
class Table:
    """One CSV file of the reruns: its columns by name (float arrays)."""

    path: Path
    columns: dict[str, Array]

    def __getitem__(self, name: str) -> Array:
        if name not in self.columns:
            raise KeyError(f'{self.path.name}: no column {name!r}; columns are {list(self.columns)[:8]}...')
        return self.columns[name]

    def stack(self, names: list[str] | tuple[str, ...]) -> Array:
        """Columns ``names`` side by side, (n_rows, len(names))."""
        return np.column_stack([self[n] for n in names])

    def names_like(self, prefix: str, suffix: str = '') -> list[str]:
        """Column names starting with ``prefix`` and ending with ``suffix``, in file order."""
        return [n for n in self.columns if n.startswith(prefix) and n.endswith(suffix)]


def read_table(relative: str) -> Table:
    """The CSV file ``relative`` (a path inside ``reference_artisynth/``).

    Raises
    ------
    FileNotFoundError
        No such file in the installed copy.
    """
    path = reference_artisynth_dir() / relative
    frame = pd.read_csv(path, dtype=np.float64)
    return Table(path, {str(c): frame[c].to_numpy() for c in frame.columns})


def hemi_timeseries(variant: str, task: str) -> Table:
    """``hemi_inverse/<variant>/<task>/timeseries.csv`` (activations, forces, incisor and target, ...)."""
    return read_table(f'hemi_inverse/{variant}/{task}/timeseries.csv')


def hemi_capacity(variant: str, task: str) -> dict[str, Any]:
    """The capacity bisection ``hemi_inverse/capacities/<variant>_<task>.json`` (``capacity_N``, trials)."""
    path = reference_artisynth_dir() / 'hemi_inverse' / 'capacities' / f'{variant}_{task}.json'
    data: dict[str, Any] = json.loads(path.read_text(encoding='utf-8'))
    return data
