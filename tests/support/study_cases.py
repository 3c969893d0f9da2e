"""Tiny study specs and table helpers shared by the study tests."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

SHORT = {'duration_s': 0.06, 'force_ramp_s': 0.03}


def tiny_spec(**extra: object) -> dict:
    """Two patients x two tasks (one failing: its controller refuses the DEV15 target), 4 runs."""
    spec = {'study': 'tiny', 'seed': 5,
            'patients': [{'name': 'paper'},
                         {'name': 'stiff', 'model': {'scar_stiffness_N_per_m': 400.0}, 'bounds': {'RDI': [0.0, 0.3]}}],
            'tasks': [{'task': 'clench_ip', 'bite_force_N': 20.0, **SHORT}, {'task': 'clench_dev15', **SHORT}],
            'controllers': [{'name': 'strict', 'settings': {'max_target_displacement_m': 0.005}}]}
    spec.update(extra)
    return spec


def _table(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / 'results.parquet')
