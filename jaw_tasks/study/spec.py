"""Study files: validation and expansion of a YAML study into runs, each with a content hash.

A study is a cohort of virtual patients (named overrides of :class:`~jaw_sim.model.ModelConfig`,
a controller's own model for plant/controller mismatch, per-muscle activation bounds), crossed with
tasks and controller settings (:class:`~jaw_inverse.settings.ControllerConfig` fields). Any value may
be a sweep:

* ``{values: [a, b, c]}``: a grid axis;
* ``{range: {start: a, stop: b, num: n}}``: ``numpy.linspace(a, b, n)``;
* ``{distribution: uniform, low: a, high: b}`` (or ``normal`` with ``mean, sd``, ``lognormal`` with
  ``mean, sigma`` of the log): ``samples`` random draws per patient, all from one
  ``numpy.random.Generator`` seeded by the study's ``seed``, drawn in the order of the file.

Grid axes are crossed; random fields are drawn together (one draw of every field per sample) and
crossed with the grid. Study kinds (``runs``, ``bite_force_map``, ``sensitivity``) differ only in how
they make the cohort and the tasks; see :mod:`jaw_tasks.study.kinds`. Every expanded run is
validated by building its :class:`~jaw_tasks.core.loop.RunConfig`, its models and its controller
(:func:`jaw_tasks.core.config_check.check_run_config`), so a bad value is refused before anything
runs, with a message naming the patient, the dotted field and the value.
"""
from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from jaw_sim.config import check_choice, check_range, dataclass_from_mapping, load_yaml
from jaw_sim.errors import ConfigError
from jaw_tasks.core.config_check import check_run_config
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.tasks import TASKS

KINDS = ('runs', 'bite_force_map', 'sensitivity')
DISTRIBUTIONS = {'uniform': ('low', 'high'), 'normal': ('mean', 'sd'), 'lognormal': ('mean', 'sigma')}
#: Options a task entry may set, by task family.
TASK_OPTIONS = {'movement': ('duration_s',), 'clench': ('bite_force_N', 'duration_s', 'force_ramp_s')}
PATIENT_KEYS = ('name', 'model', 'controller_model', 'bounds', 'samples', 'target_noise_m')
#: Largest number of runs a study may expand to (a typo in a range should not launch a million runs).
MAX_RUNS = 100_000


@dataclass(frozen=True)
class TaskSpec:
    """What one run does: a task of :data:`jaw_tasks.core.tasks.TASKS`, or a capacity search.

    ``posture`` (``{'opening_mm': .., 'deviation_mm': ..}``) replaces the clench's posture by a grid
    posture (:func:`jaw_tasks.study.postures.grid_posture`).
    """

    task: str
    options: dict[str, float] = field(default_factory=dict)
    capacity: bool = False
    posture: dict[str, float] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """Short name of the task for the table, e.g. ``'capacity clench_dev15'``."""
        text = ('capacity ' if self.capacity else '') + self.task
        if self.posture:
            text += f' @ open {self.posture["opening_mm"]:g} mm, dev {self.posture["deviation_mm"]:g} mm'
        options = ', '.join(f'{k}={v:g}' for k, v in sorted(self.options.items()))
        return f'{text} ({options})' if options else text


@dataclass(frozen=True)
class RunSpec:
    """One run of a study: labels, the overrides that made it, its configuration, its hash."""

    index: int
    study: str
    patient: str
    controller: str
    task: TaskSpec
    overrides: dict[str, Any]
    config: dict[str, Any]
    hash: str
    target_noise_m: float = 0.0
    noise_seed: int = 0

    def run_config(self) -> RunConfig:
        """The validated :class:`RunConfig` of the run."""
        return dataclass_from_mapping(RunConfig, self.config, 'run')


@dataclass(frozen=True)
class Study:
    """A parsed study file: its settings and every run it expands to."""

    name: str
    kind: str
    seed: int
    runs: tuple[RunSpec, ...]
    settings: dict[str, Any]
    source: str = ''


def is_sweep(node: Any) -> bool:
    """Whether a spec value is a sweep (``values``, ``range`` or ``distribution`` mapping)."""
    return isinstance(node, Mapping) and bool({'values', 'range', 'distribution'} & set(node))


def grid_values(where: str, node: Mapping[str, Any]) -> list[Any]:
    """The values of a grid sweep (``values`` or ``range``); raises ConfigError naming ``where``."""
    if 'values' in node:
        check_keys(where, node, ('values',))
        values = node['values']
        if not isinstance(values, list) or not values:
            raise ConfigError(f'{where}.values: expected a non-empty list, got {values!r}')
        return list(values)
    check_keys(where, node, ('range',))
    rng = node['range']
    if not isinstance(rng, Mapping):
        raise ConfigError(f'{where}.range: expected a mapping {{start, stop, num}}, got {rng!r}')
    check_keys(f'{where}.range', rng, ('start', 'stop', 'num'), required=True)
    start = check_range(f'{where}.range.start', rng['start'])
    stop = check_range(f'{where}.range.stop', rng['stop'])
    num = rng['num']
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        raise ConfigError(f'{where}.range.num: expected an integer >= 1, got {num!r}')
    return [float(v) for v in np.linspace(start, stop, num)]


def draw(where: str, node: Mapping[str, Any], rng: np.random.Generator, n: int) -> list[float]:
    """``n`` random values of a ``distribution`` sweep from ``rng``."""
    kind = check_choice(f'{where}.distribution', node['distribution'], tuple(DISTRIBUTIONS))
    a_name, b_name = DISTRIBUTIONS[kind]
    check_keys(where, node, ('distribution', a_name, b_name), required=True)
    a = check_range(f'{where}.{a_name}', node[a_name])
    b = check_range(f'{where}.{b_name}', node[b_name], 0.0 if kind != 'uniform' else a)
    values = {'uniform': lambda: rng.uniform(a, b, n), 'normal': lambda: rng.normal(a, b, n),
              'lognormal': lambda: rng.lognormal(a, b, n)}[kind]()
    return [float(v) for v in values]


def check_keys(where: str, node: Mapping[str, Any], allowed: tuple[str, ...], required: bool = False) -> None:
    """Refuse a ``node`` that is not a mapping, has a key outside ``allowed`` or (``required``) lacks one.

    Raises
    ------
    ConfigError
        Naming the key (``where.key``) and the allowed keys.
    """
    if not isinstance(node, Mapping):
        raise ConfigError(f'{where}: expected a mapping with keys {sorted(allowed)}, got {node!r}')
    unknown = sorted(set(node) - set(allowed))
    if unknown:
        raise ConfigError(f'{where}.{unknown[0]}: unknown key; allowed keys are {sorted(allowed)}')
    missing = [k for k in allowed if k not in node] if required else []
    if missing:
        raise ConfigError(f'{where}.{missing[0]}: missing (needs {list(allowed)})')


def flatten(prefix: str, node: Any) -> dict[str, Any]:
    """Nested mapping -> ``{'model.scar_pre_stretch_m': value}``; sweeps and lists are leaves."""
    if isinstance(node, Mapping) and not is_sweep(node) and node:
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(flatten(f'{prefix}.{key}' if prefix else str(key), value))
        return out
    return {prefix: node}


def unflatten(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Inverse of :func:`flatten`."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        node = out
        *parents, last = key.split('.')
        for p in parents:
            node = node.setdefault(p, {})
        node[last] = value
    return out


def expand_fields(where: str, flat: Mapping[str, Any], rng: np.random.Generator | None,
                  samples: int) -> list[dict[str, Any]]:
    """Every combination of the grid axes x the random draws of ``flat`` (plain values pass through)."""
    fixed = {k: v for k, v in flat.items() if not is_sweep(v)}
    grids = {k: grid_values(f'{where}.{k}', v) for k, v in flat.items() if is_sweep(v) and 'distribution' not in v}
    randoms = {k: v for k, v in flat.items() if is_sweep(v) and 'distribution' in v}
    if randoms and samples < 1:
        raise ConfigError(f'{where}.samples: random fields {sorted(randoms)} need samples >= 1, got {samples!r}')
    if randoms and rng is None:
        raise ConfigError(f'{where}: random fields {sorted(randoms)} need a seed (seed: <int>)')
    drawn = {k: draw(f'{where}.{k}', v, rng, samples) for k, v in randoms.items()} if randoms and rng else {}
    draws = [{k: drawn[k][i] for k in randoms} for i in range(samples)] if randoms else [{}]
    out = []
    for combo in itertools.product(*grids.values()):
        for sample in draws:
            out.append({**fixed, **dict(zip(grids, combo)), **sample})
    return out


def parse_task(where: str, entry: Any) -> list[TaskSpec]:
    """A ``tasks`` entry (a name, or ``{task, capacity, <options>}``) -> its task specs (options may sweep)."""
    if isinstance(entry, str):
        entry = {'task': entry}
    if not isinstance(entry, Mapping) or 'task' not in entry:
        raise ConfigError(f'{where}: expected a task name or a mapping with key task, got {entry!r}')
    name = check_choice(f'{where}.task', entry['task'], sorted(TASKS))
    family = 'clench' if name.startswith('clench') else 'movement'
    check_keys(where, entry, ('task', 'capacity') + TASK_OPTIONS[family])
    capacity = entry.get('capacity', False)
    if not isinstance(capacity, bool):
        raise ConfigError(f'{where}.capacity: expected true or false, got {capacity!r}')
    if capacity and family != 'clench':
        raise ConfigError(f'{where}.capacity: {name!r} is not a clench; only clenches have a capacity')
    options = {k: v for k, v in entry.items() if k not in ('task', 'capacity')}
    if capacity and 'bite_force_N' in options:
        raise ConfigError(f'{where}.bite_force_N: a capacity search chooses the force itself; remove it')
    combos = expand_fields(where, options, None, 0)
    for combo in combos:
        for key, value in combo.items():
            check_range(f'{where}.{key}', value, 0.0, lo_open=True)
    return [TaskSpec(name, combo, capacity) for combo in combos]


def run_hash(config: Mapping[str, Any], task: TaskSpec, labels: tuple[str, ...],
             noise: tuple[float, int] = (0.0, 0)) -> str:
    """Content hash (SHA-256, 16 hex digits) of a run's full configuration, task, labels and target noise."""
    content: dict[str, Any] = {'config': config, 'task': asdict(task), 'labels': labels}
    if noise[0]:
        content['target_noise'] = list(noise)
    payload = json.dumps(content, sort_keys=True, default=list)
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def resolved_config(where: str, h_s: float, model: dict[str, Any], controller_model: dict[str, Any] | None,
                    controller: dict[str, Any], kernel: str = RunConfig.kernel) -> dict[str, Any]:
    """The full run configuration as plain data, validated (every default spelled out).

    ``kernel`` is :attr:`RunConfig.kernel`: the default ``'compiled'`` needs the ``active_set`` solver
    and rigid contact; a study of other solvers or compliant contact states ``kernel: fused``.
    """
    mapping = {'h_s': h_s, 'model': model, 'controller': controller, 'controller_model': controller_model,
               'kernel': kernel}
    config = dataclass_from_mapping(RunConfig, mapping, where)
    check_run_config(config, where)
    plain = asdict(config)
    return json.loads(json.dumps(plain, default=list))  # tuples -> lists, as YAML would give them


def load_study(path: str | Path) -> Study:
    """Read, validate and expand a study file (see the module docstring).

    Raises
    ------
    ConfigError
        The file or one of its runs is invalid; the message names the file, the field and the value.
    """
    from jaw_tasks.study.kinds import expand_study  # noqa: PLC0415 - kinds import this module

    path = Path(path)
    return expand_study(load_yaml(path), path.name)
