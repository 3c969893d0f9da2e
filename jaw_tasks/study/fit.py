"""The ``fit`` study kind: calibrate a patient's unknowns to observed hinge patterns, on Dask.

A fit study file (``config/studies/calibrate_scar.yaml``)::

    study: calibrate_scar
    kind: fit
    seed: 1
    h_s: 0.001
    patient: {}                      # ModelConfig overrides of the patient before calibration
    observations: paper_table2       # or a YAML file in the layout of paper_table2_hinge.yaml
    parameters:                      # at most 6 free parameters, name: [lower, upper] (field units)
      scar_stiffness_N_per_m: [0.0, 400.0]
      scar_pre_stretch_m: [0.0, 0.03]
    columns: [REST, peak_rest_to_open, OPEN, peak_open_to_close, CLOSE]
    budget: {generations: 15, population: 6, polish_evaluations: 60}
    profile: {steps: [0.01, 0.03, 0.1, 0.3], delta_pp: 1.0}
    leave_one_out: true
    predict: true                    # also predict what is not fitted (clenches, capacity, errors)
    result: paper_calibrated         # name of the calibrated patient

The fit itself is :func:`jaw_tasks.core.calibration.fit`; each generation's population is evaluated
in parallel through the Dask client of the study runner. The study folder receives ``fit.json`` (the
values, the fit per column, the profiles, the leave-one-out table, evaluation counts and failures)
and ``<result>.yaml``, the calibrated patient as a run configuration (``jaw-lab run TASK --config``,
``jaw-lab experiments --config``), with REST taken as observed (``rest_posture: data``).
"""
from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from jaw_sim.config import check_choice, check_range, dataclass_from_mapping, load_yaml
from jaw_sim.errors import ConfigError
from jaw_sim.model import ModelConfig
from jaw_tasks.core.calibration import (
    PROFILE_STEPS,
    FitResult,
    HingePrediction,
    Objective,
    Parameter,
    apply_parameters,
    fit,
    leave_one_column_out,
    patient_yaml,
)
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.observations import (
    COLUMNS,
    PAPER_TABLE2,
    HingeColumns,
    column_fit,
    load_hinge_observations,
)
from jaw_tasks.study.predictions import predict_paper_outputs
from jaw_tasks.study.spec import check_keys

KEYS = ('study', 'kind', 'seed', 'h_s', 'patient', 'observations', 'parameters', 'columns', 'budget', 'profile',
        'leave_one_out', 'predict', 'result')
BUDGET_KEYS = {'generations': (1, 200), 'population': (2, 50), 'polish_evaluations': (0, 2000)}


@dataclass(frozen=True)
class FitSpec:
    """A validated fit study (see the module docstring for the file)."""

    name: str
    seed: int
    objective: Objective
    budget: dict[str, int]
    profile_steps: tuple[float, ...] = PROFILE_STEPS
    profile_delta_pp: float = 1.0
    leave_one_out: bool = False
    predict: bool = False
    result: str = 'calibrated'
    source: dict[str, Any] = field(default_factory=dict)


def load_fit_spec(path: Path | str) -> FitSpec:
    """Read and validate a fit study file.

    Raises
    ------
    ConfigError
        A missing or unknown key, a bad value; the message names the field and the allowed values.
    TaskError
        A bad parameter or observation file (named).
    """
    spec = load_yaml(path)
    return fit_spec(spec, str(path))


def fit_spec(spec: Mapping[str, Any], where: str = 'study') -> FitSpec:
    """Validate a fit study given as a mapping (``where`` names it in errors)."""
    check_keys(where, spec, KEYS)
    for key in ('study', 'parameters'):
        if key not in spec:
            raise ConfigError(f'{where}.{key}: missing (a fit study needs study, kind: fit and parameters)')
    check_choice(f'{where}.kind', spec.get('kind'), ('fit',))
    seed = spec.get('seed', 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ConfigError(f'{where}.seed: a non-negative integer, got {seed!r}')
    run = dataclass_from_mapping(RunConfig, {'h_s': spec.get('h_s', 1e-3), 'model': spec.get('patient') or {}},
                                 f'{where}.')
    observed = load_hinge_observations(_observations_path(where, spec.get('observations', 'paper_table2')))
    parameters = _parameters(where, spec['parameters'])
    _check_bounds_against_patient(where, parameters, run.model)
    columns = tuple(spec.get('columns', COLUMNS))
    for i, column in enumerate(columns):
        check_choice(f'{where}.columns[{i}]', column, COLUMNS)
    if not columns:
        raise ConfigError(f'{where}.columns: name at least one of {list(COLUMNS)}')
    budget = _budget(where, spec.get('budget') or {})
    profile = spec.get('profile') or {}
    check_keys(f'{where}.profile', profile, ('steps', 'delta_pp'))
    steps = tuple(float(s) for s in profile.get('steps', PROFILE_STEPS))
    for i, s in enumerate(steps):
        check_range(f'{where}.profile.steps[{i}]', s, 0.0, 1.0, lo_open=True)
    delta = check_range(f'{where}.profile.delta_pp', float(profile.get('delta_pp', 1.0)), 0.0, 100.0, lo_open=True)
    flags = {}
    for key in ('leave_one_out', 'predict'):
        flags[key] = spec.get(key, False)
        if not isinstance(flags[key], bool):
            raise ConfigError(f'{where}.{key}: true or false, got {flags[key]!r}')
    objective = Objective(parameters, observed, HingePrediction(run.model, run), columns)
    return FitSpec(str(spec['study']), seed, objective, budget, steps, delta, flags['leave_one_out'],
                   flags['predict'], str(spec.get('result', 'calibrated')), dict(spec))


def _observations_path(where: str, value: Any) -> Path:
    if value == 'paper_table2':
        return PAPER_TABLE2
    path = Path(str(value))
    if not path.is_file():
        raise ConfigError(f'{where}.observations: {value!r} is neither paper_table2 nor an existing file')
    return path


def _parameters(where: str, entries: Any) -> tuple[Parameter, ...]:
    if not isinstance(entries, Mapping) or not entries:
        raise ConfigError(f'{where}.parameters: a mapping name: [lower, upper] with 1 to 6 entries, got {entries!r}')
    out = []
    for name, bounds in entries.items():
        if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
            raise ConfigError(f'{where}.parameters.{name}: [lower, upper], got {bounds!r}')
        try:
            out.append(Parameter(str(name), float(bounds[0]), float(bounds[1])))
        except (TypeError, ValueError):
            raise ConfigError(f'{where}.parameters.{name}: bounds must be numbers, got {bounds!r}') from None
        except TaskError as err:
            raise ConfigError(f'{where}.parameters: {err}') from None
    return tuple(out)


def _check_bounds_against_patient(where: str, parameters: tuple[Parameter, ...], patient: ModelConfig) -> None:
    """Refuse a parameter whose bounds the patient's model refuses (e.g. a rest length on a zero-rest-length scar).

    Each bound is applied alone, the other parameters at the patient's values: a combination the model refuses
    (an axial scar shorter than 1 mm) stays a failed evaluation of the fit, scored and listed.
    """
    for p in parameters:
        for bound in (p.lower, p.upper):
            try:
                apply_parameters(patient, {p.name: bound})
            except (ConfigError, TaskError) as err:
                raise ConfigError(f'{where}.parameters.{p.name}: bound {bound} is refused by the patient '
                                  f'({err})') from None


def _budget(where: str, budget: Mapping[str, Any]) -> dict[str, int]:
    check_keys(f'{where}.budget', budget, tuple(BUDGET_KEYS))
    defaults = {'generations': 15, 'population': 6, 'polish_evaluations': 60}
    out = {}
    for key, (lo, hi) in BUDGET_KEYS.items():
        value = budget.get(key, defaults[key])
        if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= hi:
            raise ConfigError(f'{where}.budget.{key}: an integer in [{lo}, {hi}], got {value!r}')
        out[key] = value
    return out


def dask_map(client: Any) -> Callable[[Callable[[Any], Any], Iterable[Any]], list[Any]]:
    """``map_fn`` of :func:`jaw_tasks.core.calibration.fit` on a Dask client (results in order)."""
    def map_fn(func: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]:
        return client.gather(client.map(func, list(items), pure=False))
    return map_fn


def run_fit_study(spec: FitSpec, out_dir: Path, map_fn: Callable[[Callable[[Any], Any], Iterable[Any]], list[Any]],
                  *, log: Callable[[str], None] = print) -> FitResult:
    """Run a fit study and write ``fit.json`` and the calibrated patient into ``out_dir``.

    Raises
    ------
    TaskError
        Every evaluation failed, or ``out_dir`` already holds a fit.
    """
    if (out_dir / 'fit.json').exists():
        raise TaskError(f'{out_dir}: holds a fit already (fit.json); choose another --out')
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    names = ', '.join(p.name for p in spec.objective.parameters)
    log(f'fit {spec.name}: {names} to {len(spec.objective.columns)} columns, seed {spec.seed}')
    result = fit(spec.objective, seed=spec.seed, map_fn=map_fn, max_generations=spec.budget['generations'],
                 population=spec.budget['population'], polish_evaluations=spec.budget['polish_evaluations'],
                 profile_steps=spec.profile_steps, profile_delta_pp=spec.profile_delta_pp)
    log(f'  objective {result.objective_pp:.2f} pp after {result.evaluations} evaluations '
        f'({len(result.failed_evaluations)} failed), {time.perf_counter() - started:.0f} s')
    uncalibrated = spec.objective.predict({})
    report: dict[str, Any] = {'study': spec.name, 'seed': spec.seed, **result.as_dict(),
                              'uncalibrated_per_column': column_fit(spec.objective.observed, uncalibrated).as_dict()}
    if spec.leave_one_out:
        log('  leave-one-column-out fits ...')
        report['leave_one_out'] = leave_one_column_out(
            spec.objective, seed=spec.seed, map_fn=map_fn, max_generations=spec.budget['generations'],
            population=spec.budget['population'], polish_evaluations=spec.budget['polish_evaluations'])
    patient = spec.objective.predict.base
    calibrated = apply_parameters(dataclasses.replace(patient, rest_posture='data'), result.values)
    report['columns_pct'] = _columns_pct(spec.objective.observed, uncalibrated, result.predicted)
    if spec.predict:
        log('  predicting the clenches, capacities and tracking errors (not fitted) ...')
        run = spec.objective.predict.run
        report['predictions'] = predict_paper_outputs(
            {'uncalibrated': dataclasses.replace(run, model=patient),
             spec.result: dataclasses.replace(run, model=calibrated)}, map_fn)
    report['wall_time_s'] = time.perf_counter() - started
    header = (f'{spec.result}: patient calibrated by study {spec.name} (seed {spec.seed}) to the hinge observations;\n'
              f'objective {result.objective_pp:.2f} pp RMS over {", ".join(spec.objective.columns)}.\n'
              'REST is taken as observed (rest_posture: data). Use: jaw-lab run TASK --config THIS_FILE')
    (out_dir / f'{spec.result}.yaml').write_text(patient_yaml(calibrated, header))
    (out_dir / 'fit.json').write_text(json.dumps(report, indent=1))
    log(f'  wrote {out_dir / "fit.json"} and {out_dir / (spec.result + ".yaml")}')
    return result


def _columns_pct(observed: HingeColumns, uncalibrated: HingeColumns,
                 calibrated: HingeColumns) -> dict[str, dict[str, list[float]]]:
    """Observed, uncalibrated and calibrated activation (%) of the reported muscles, per column."""
    out = {}
    for label, columns in (('observed', observed), ('uncalibrated', uncalibrated), ('calibrated', calibrated)):
        rows = columns.rows(observed.names).activation
        out[label] = {n: (100 * rows[i]).tolist() for i, n in enumerate(observed.names)}
    return out
