"""Calibration of a patient's unknown model parameters to observed hinge muscle patterns.

A fit has a few free :class:`Parameter` s (fields of :class:`~jaw_sim.model.ModelConfig` such as
``scar_stiffness_N_per_m``, or one coordinate ``scar_jaw_point_m[1]``), each with bounds, and an
objective: the RMS over the fitted columns of the per-column RMS activation difference (percentage
points) between the observed hinge columns and those the patient predicts
(:mod:`jaw_tasks.core.observations`). A prediction runs REST→OPEN and OPEN→CLOSE in the library
loop with the patient's REST taken as observed (``rest_posture='data'``).

The optimiser is scipy's differential evolution (derivative-free, global within the bounds, seeded),
whose population is evaluated through a map function given by the caller (``map_fn``), so a study
evaluates it in parallel on Dask; a bounded Powell search then polishes the best point. After the
fit, each parameter's objective profile (the others held at the optimum) tells how well it is
determined: the interval where the objective stays within ``profile_delta_pp`` of the optimum,
each end marked as a crossing, the parameter's bound, or the end of the probed range
(:data:`INTERVAL_ENDS`).

An evaluation that fails (a QP failure, a configuration the model refuses) scores
:data:`FAILED_OBJECTIVE_PP` and is counted and listed in the result, never dropped silently.
"""
from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml
from scipy.optimize import differential_evolution, minimize

from jaw_inverse.errors import InverseError
from jaw_sim.errors import JawSimError
from jaw_sim.model import ModelConfig, build_model
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.observations import COLUMNS, HingeColumns, column_fit, hinge_columns
from jaw_tasks.core.tasks import make_task

#: Objective given to an evaluation that failed, percentage points (above any real RMS, 100 pp).
FAILED_OBJECTIVE_PP = 1000.0
#: Offsets of a profile's points from the optimum, fractions of the parameter's bound range.
PROFILE_STEPS = (0.01, 0.03, 0.1, 0.3)
#: How an end of a profile interval was found: the profile crossed ``delta_pp`` there, or it stayed
#: within it up to the parameter's bound, or up to the largest step probed (the true end lies further).
INTERVAL_ENDS = ('crossed', 'bound', 'probe_end')
#: At most this many free parameters (issue: no over-fitting of five columns of eight muscles).
MAX_FREE_PARAMETERS = 6

MapFn = Callable[[Callable[[Any], Any], Iterable[Any]], Iterable[Any]]
_INDEXED = re.compile(r'^(\w+)\[(\d)\]$')


@dataclass(frozen=True)
class Parameter:
    """A free parameter of a fit.

    Parameters
    ----------
    name : str
        A numeric field of :class:`~jaw_sim.model.ModelConfig` (its unit is in the name, e.g.
        ``scar_pre_stretch_m``), or one coordinate of a vector field, ``scar_jaw_point_m[0]``.
    lower, upper : float
        Bounds, in the field's unit; ``lower < upper``.
    """

    name: str
    lower: float
    upper: float

    def __post_init__(self) -> None:
        field_name, _ = _split(self.name)
        fields = {f.name: f for f in dataclasses.fields(ModelConfig)}
        if field_name not in fields:
            numeric = [f.name for f in fields.values() if 'float' in str(f.type)]
            raise TaskError(f'fit parameter {self.name!r}: not a ModelConfig field; numeric fields are {numeric}')
        if not (np.isfinite(self.lower) and np.isfinite(self.upper) and self.lower < self.upper):
            raise TaskError(f'fit parameter {self.name!r}: bounds must be finite with lower < upper, '
                            f'got [{self.lower}, {self.upper}]')


def _split(name: str) -> tuple[str, int | None]:
    match = _INDEXED.match(name)
    return (match.group(1), int(match.group(2))) if match else (name, None)


def apply_parameters(base: ModelConfig, values: Mapping[str, float]) -> ModelConfig:
    """``base`` with the named parameters set (vector coordinates filled in from the built model).

    Raises
    ------
    ConfigError
        A value the model refuses (the message names the field and its range).
    """
    scalars: dict[str, Any] = {}
    vectors: dict[str, dict[int, float]] = {}
    for name, value in values.items():
        field_name, index = _split(name)
        if index is None:
            scalars[field_name] = float(value)
        else:
            vectors.setdefault(field_name, {})[index] = float(value)
    for field_name, coords in vectors.items():
        current = list(getattr(base, field_name)) or _model_default(base, field_name)
        for i, v in coords.items():
            current[i] = v
        scalars[field_name] = tuple(current)
    return dataclasses.replace(base, **scalars)


def _model_default(base: ModelConfig, field_name: str) -> list[float]:
    if field_name == 'scar_jaw_point_m':
        return [float(x) for x in build_model(base).scar_jaw_point_m[0]]
    raise TaskError(f'fit parameter {field_name!r}: give all of its coordinates (no default to fill in)')


@dataclass(frozen=True)
class HingePrediction:
    """Predict a patient's hinge columns: REST→OPEN and OPEN→CLOSE in the library loop.

    Parameters
    ----------
    base : ModelConfig
        The patient before calibration; REST is taken as observed (``rest_posture='data'``).
    run : RunConfig
        Time step and controller (its ``model`` is replaced by the calibrated patient).
    """

    base: ModelConfig
    run: RunConfig = field(default_factory=RunConfig)

    def __call__(self, values: Mapping[str, float]) -> HingeColumns:
        """The hinge columns of the patient with ``values`` applied."""
        patient = apply_parameters(dataclasses.replace(self.base, rest_posture='data'), values)
        config = dataclasses.replace(self.run, model=patient)
        r2o = run_task(make_task('rest_to_open', patient), config)
        o2c = run_task(make_task('open_to_close', patient), config)
        return hinge_columns(r2o, o2c)


@dataclass(frozen=True)
class Objective:
    """Picklable objective of a fit: vector of parameter values -> RMS difference, percentage points.

    Parameters
    ----------
    parameters : tuple of Parameter
        The free parameters, in the order of the vector.
    observed : HingeColumns
        The observations.
    predict : HingePrediction
        The patient's prediction.
    columns : tuple of str
        The columns fitted (all five by default; four for a leave-one-out fit).
    """

    parameters: tuple[Parameter, ...]
    observed: HingeColumns
    predict: HingePrediction
    columns: tuple[str, ...] = COLUMNS

    def values(self, x: Sequence[float] | np.ndarray) -> dict[str, float]:
        """The vector ``x`` as ``{parameter name: value}``."""
        return {p.name: float(v) for p, v in zip(self.parameters, x)}

    def evaluate(self, x: Sequence[float]) -> tuple[float, str]:
        """Objective at ``x`` (pp) and the error message of a failed evaluation ('' if none)."""
        try:
            fit = column_fit(self.observed, self.predict(self.values(x)))
        except (JawSimError, InverseError, TaskError) as err:
            return FAILED_OBJECTIVE_PP, f'{type(err).__name__}: {err}'
        return fit.objective(self.columns), ''

    def __call__(self, x: Sequence[float]) -> float:
        """Objective at ``x``, pp."""
        return self.evaluate(x)[0]


@dataclass(frozen=True)
class Profile:
    """The objective along one parameter, the others at the optimum.

    Parameters
    ----------
    parameter : str
        Its name.
    values, objective_pp : ndarray
        Grid of the parameter and the objective there (pp).
    interval : tuple of float
        The range of grid values within ``delta_pp`` of the optimum (the parameter's uncertainty).
    ends : tuple of str
        How each end of ``interval`` was found (:data:`INTERVAL_ENDS`): ``'crossed'``, ``'bound'``
        or ``'probe_end'`` (the profile stayed within ``delta_pp`` up to the largest step probed:
        the parameter is less determined than the interval says).
    """

    parameter: str
    values: np.ndarray
    objective_pp: np.ndarray
    interval: tuple[float, float]
    ends: tuple[str, str]


@dataclass(frozen=True)
class FitResult:
    """The outcome of a fit (JSON-ready through :meth:`as_dict`)."""

    values: dict[str, float]
    objective_pp: float
    per_column: dict[str, dict[str, float]]
    evaluations: int
    failed_evaluations: list[str]
    profiles: list[Profile]
    predicted: HingeColumns  # the calibrated patient's columns (not in :meth:`as_dict`)

    def as_dict(self) -> dict[str, Any]:
        """Plain data: values, objective, per-column fit, evaluation counts, profiles."""
        return {'values': self.values, 'objective_pp': self.objective_pp, 'per_column': self.per_column,
                'evaluations': self.evaluations, 'failed_evaluations': self.failed_evaluations,
                'profiles': {p.parameter: {'values': p.values.tolist(), 'objective_pp': p.objective_pp.tolist(),
                                           'interval': list(p.interval), 'interval_ends': list(p.ends)}
                             for p in self.profiles}}


class _Counted:
    """The objective, counting evaluations and collecting failures (runs in the caller's process)."""

    def __init__(self, objective: Objective, map_fn: MapFn) -> None:
        self.objective, self.map_fn = objective, map_fn
        self.evaluations = 0
        self.failures: list[str] = []

    def many(self, xs: Sequence[Sequence[float] | np.ndarray]) -> list[float]:
        results = list(self.map_fn(self.objective.evaluate, [list(map(float, x)) for x in xs]))
        self.evaluations += len(results)
        self.failures += [f'{self.objective.values(x)}: {msg}' for x, (_, msg) in zip(xs, results) if msg]
        return [value for value, _ in results]

    def one(self, x: Sequence[float]) -> float:
        return self.many([x])[0]

    def as_map(self, func: Callable[[Any], Any], xs: Iterable[Any]) -> list[float]:
        """A map for scipy's ``workers``: ``func`` is the objective itself."""
        return self.many(list(xs))


def fit(objective: Objective, *, seed: int, map_fn: MapFn = map, max_generations: int = 20, population: int = 6,
        polish_evaluations: int = 60, profile_steps: Sequence[float] = PROFILE_STEPS,
        profile_delta_pp: float = 1.0) -> FitResult:
    """Fit the free parameters: differential evolution, a Powell polish, then profiles.

    Parameters
    ----------
    objective : Objective
        What to minimise.
    seed : int
        Seed of the differential evolution (the same seed gives the same fit).
    map_fn : callable
        ``map_fn(func, items)`` evaluating ``func`` on each item, e.g. on a Dask cluster.
    max_generations, population : int
        Budget of the evolution: generations, and population per free parameter.
    polish_evaluations : int
        Budget of the bounded Powell polish (0: none).
    profile_steps : sequence of float
        Offsets of a parameter's profile from the optimum, as fractions of its bound range, each
        taken both ways (clipped to the bounds); empty: no profiles.
    profile_delta_pp : float
        Objective increase that bounds a parameter's interval, percentage points.

    Raises
    ------
    TaskError
        No parameter, more than :data:`MAX_FREE_PARAMETERS`, or every evaluation failed.
    """
    n = len(objective.parameters)
    if not 0 < n <= MAX_FREE_PARAMETERS:
        raise TaskError(f'fit: 1 to {MAX_FREE_PARAMETERS} free parameters, got {n}')
    counted = _Counted(objective, map_fn)
    bounds = [(p.lower, p.upper) for p in objective.parameters]
    evolution = differential_evolution(objective, bounds, rng=np.random.default_rng(seed), maxiter=max_generations,
                                       popsize=population, polish=False, updating='deferred', workers=counted.as_map)
    x, best = np.asarray(evolution.x, dtype=float), float(evolution.fun)
    if polish_evaluations > 0:
        polished = minimize(counted.one, x, method='Powell', bounds=bounds,
                            options={'maxfev': polish_evaluations, 'xtol': 1e-4, 'ftol': 1e-6})
        if polished.fun < best:
            x, best = np.asarray(polished.x, dtype=float), float(polished.fun)
    if best >= FAILED_OBJECTIVE_PP:
        raise TaskError(f'fit: every evaluation failed; first failure: {counted.failures[:1]}')
    profiles = _profiles(counted, x, best, profile_steps, profile_delta_pp) if len(profile_steps) else []
    predicted = objective.predict(objective.values(x))
    per_column = column_fit(objective.observed, predicted).as_dict()
    return FitResult(objective.values(x), best, per_column, counted.evaluations, counted.failures, profiles,
                     predicted)


def _profiles(counted: _Counted, x: np.ndarray, best: float, steps: Sequence[float], delta_pp: float) -> list[Profile]:
    grids, xs = [], []
    for i, p in enumerate(counted.objective.parameters):
        span = p.upper - p.lower
        offsets = np.concatenate([-np.asarray(steps)[::-1], [0.0], steps]) * span
        grid = np.unique(np.clip(x[i] + offsets, p.lower, p.upper))
        grids.append(grid)
        for v in grid:
            y = x.copy()
            y[i] = v
            xs.append(y)
    values = iter(counted.many(xs))
    profiles = []
    for p, grid in zip(counted.objective.parameters, grids):
        obj = np.array([next(values) for _ in grid])
        interval, ends = _interval(grid, obj, min(best, obj.min()) + delta_pp, (p.lower, p.upper))
        profiles.append(Profile(p.name, grid, obj, interval, ends))
    return profiles


def _interval(grid: np.ndarray, obj: np.ndarray, level: float,
              bounds: tuple[float, float]) -> tuple[tuple[float, float], tuple[str, str]]:
    """Where the profile stays below ``level`` around its minimum, and how each end was found.

    Crossings are interpolated linearly; an end the profile does not cross is the grid's end, a
    ``'bound'`` if that is the parameter's bound, else ``'probe_end'``.
    """
    k = int(np.argmin(obj))
    lo, hi = k, k
    while lo > 0 and obj[lo - 1] <= level:
        lo -= 1
    while hi < len(grid) - 1 and obj[hi + 1] <= level:
        hi += 1

    def crossing(inside: int, outside: int) -> float:
        w = (level - obj[inside]) / (obj[outside] - obj[inside])
        return float(grid[inside] + w * (grid[outside] - grid[inside]))

    def end(inside: int, outside: int, bound: float) -> tuple[float, str]:
        if 0 <= outside < len(grid):
            return crossing(inside, outside), 'crossed'
        return float(grid[inside]), 'bound' if grid[inside] == bound else 'probe_end'
    (low, low_end), (high, high_end) = end(lo, lo - 1, bounds[0]), end(hi, hi + 1, bounds[1])
    return (low, high), (low_end, high_end)


def leave_one_column_out(objective: Objective, *, seed: int, map_fn: MapFn = map,
                         **budget: int) -> dict[str, dict[str, float]]:
    """Fit on four columns, predict the fifth, for each column in turn.

    Returns
    -------
    dict
        Per left-out column: its RMS difference (pp) and cosine under the fit of the other four, and
        that fit's objective on them (pp).
    """
    out = {}
    for column in objective.columns:
        rest = tuple(c for c in objective.columns if c != column)
        result = fit(dataclasses.replace(objective, columns=rest), seed=seed, map_fn=map_fn, profile_steps=(),
                     **budget)
        out[column] = {'rms_pp': result.per_column[column]['rms_pp'], 'cosine': result.per_column[column]['cosine'],
                       'fit_objective_pp': result.objective_pp, **{f'value.{k}': v for k, v in result.values.items()}}
    return out


def patient_yaml(model: ModelConfig, header: str = '') -> str:
    """A run-configuration YAML (``jaw-lab run --config``) holding a patient.

    Every field of ``model`` that differs from the default, under ``model:``; ``header`` becomes
    leading comment lines.
    """
    default = ModelConfig()
    fields = {f.name: getattr(model, f.name) for f in dataclasses.fields(ModelConfig)
              if getattr(model, f.name) != getattr(default, f.name)}
    body = yaml.safe_dump({'model': {k: list(v) if isinstance(v, tuple) else v for k, v in fields.items()}},
                          sort_keys=False)
    comments = ''.join(f'# {line}\n' if line else '#\n' for line in header.splitlines())
    return comments + body
