"""Study kinds: how a study file's cohort, tasks and controllers become runs.

* ``runs``: ``patients`` x ``controllers`` x ``tasks``, as written.
* ``bite_force_map``: for every patient, a capacity search at every posture of ``grid``
  (``opening_mm`` x ``deviation_mm``, :func:`jaw_tasks.study.postures.grid_posture`), the bite plane
  moved to the molar of each opened posture (a bolus, ``model.bite_plane_offset_m``).
* ``sensitivity``: one ``baseline`` patient and, for every entry of ``parameters`` (a dotted field
  and its grid), one patient per value with only that field changed (one-at-a-time), crossed with
  ``tasks``.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from jaw_sim.config import check_choice, check_range
from jaw_sim.errors import ConfigError
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.study.noise import MAX_TARGET_NOISE_M
from jaw_tasks.study.spec import (
    KINDS,
    MAX_RUNS,
    PATIENT_KEYS,
    RunSpec,
    Study,
    TaskSpec,
    check_keys,
    expand_fields,
    flatten,
    grid_values,
    parse_task,
    resolved_config,
    run_hash,
    unflatten,
)

COMMON_KEYS = ('study', 'kind', 'seed', 'h_s', 'kernel', 'controllers', 'save_series')
KIND_KEYS = {'runs': ('patients', 'tasks'), 'bite_force_map': ('patients', 'grid'),
             'sensitivity': ('baseline', 'parameters', 'tasks')}
#: Sections of a patient whose fields become override columns, and where they go.
PATIENT_SECTIONS = ('model', 'controller_model', 'bounds')


def _patients(where: str, entries: Any, rng: np.random.Generator) -> list[tuple[str, dict[str, Any]]]:
    """``(name, flat overrides)`` of every expanded patient."""
    if not isinstance(entries, list) or not entries:
        raise ConfigError(f'{where}: expected a non-empty list of patients, got {entries!r}')
    out, names = [], set()
    for i, entry in enumerate(entries):
        at = f'{where}[{i}]'
        if not isinstance(entry, Mapping) or not isinstance(entry.get('name'), str):
            raise ConfigError(f'{at}.name: every patient needs a name (a string), got {entry!r}')
        at = f'{where}[{i}] ({entry["name"]})'
        check_keys(at, entry, PATIENT_KEYS)
        if entry['name'] in names:
            raise ConfigError(f'{at}.name: {entry["name"]!r} is used twice')
        names.add(entry['name'])
        samples = entry.get('samples', 0)
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 0:
            raise ConfigError(f'{at}.samples: expected an integer >= 0, got {samples!r}')
        flat: dict[str, Any] = {}
        if 'target_noise_m' in entry:
            flat['target_noise_m'] = entry['target_noise_m']
        for section in PATIENT_SECTIONS:
            node = entry.get(section)
            if node is not None and not isinstance(node, Mapping):
                raise ConfigError(f'{at}.{section}: expected a mapping, got {node!r}')
            flat.update(flatten(section, node) if node else {})
        variants = expand_fields(at, flat, rng, samples)
        for j, overrides in enumerate(variants):
            out.append((entry['name'] if len(variants) == 1 else f'{entry["name"]}[{j}]', overrides))
    return out


def _controllers(where: str, entries: Any) -> list[tuple[str, dict[str, Any]]]:
    """``(name, flat controller overrides)`` of every expanded controller setting (default: one, the defaults)."""
    if entries is None:
        return [('default', {})]
    if not isinstance(entries, list) or not entries:
        raise ConfigError(f'{where}: expected a non-empty list of controller settings, got {entries!r}')
    out = []
    for i, entry in enumerate(entries):
        at = f'{where}[{i}]'
        if not isinstance(entry, Mapping) or not isinstance(entry.get('name'), str):
            raise ConfigError(f'{at}.name: every controller setting needs a name (a string), got {entry!r}')
        check_keys(at, entry, ('name', 'settings'))
        settings = entry.get('settings') or {}
        if not isinstance(settings, Mapping):
            raise ConfigError(f'{at}.settings: expected a mapping of ControllerConfig fields, got {settings!r}')
        variants = expand_fields(at, flatten('controller', settings) if settings else {}, None, 0)
        for j, overrides in enumerate(variants):
            out.append((entry['name'] if len(variants) == 1 else f'{entry["name"]}[{j}]', overrides))
    return out


def _tasks(where: str, entries: Any) -> list[TaskSpec]:
    if not isinstance(entries, list) or not entries:
        raise ConfigError(f'{where}: expected a non-empty list of tasks, got {entries!r}')
    return [spec for i, entry in enumerate(entries) for spec in parse_task(f'{where}[{i}]', entry)]


def _configs(where: str, h_s: float, kernel: str, patient: dict[str, Any],
             controller: dict[str, Any]) -> dict[str, Any]:
    """The full run configuration of a patient x controller (patient bounds merged into the controller's)."""
    nested = unflatten({**patient, **controller})
    model = nested.get('model', {})
    controller_model = nested.get('controller_model')
    settings = dict(nested.get('controller', {}))
    bounds = {**settings.get('bounds', {}), **nested.get('bounds', {})}
    if bounds:
        settings['bounds'] = bounds
    return resolved_config(where, h_s, model, {**model, **controller_model} if controller_model else None, settings,
                           kernel)


def _sensitivity_patients(where: str, spec: Mapping[str, Any], rng: np.random.Generator) -> list[tuple[str, dict]]:
    baseline = spec['baseline']
    if not isinstance(baseline, Mapping):
        raise ConfigError(f'{where}.baseline: expected a patient mapping (model, controller_model, bounds)')
    (_, base), = _patients(f'{where}.baseline', [{'name': 'baseline', **baseline}], rng)
    parameters = spec['parameters']
    if not isinstance(parameters, Mapping) or not parameters:
        raise ConfigError(f'{where}.parameters: expected a mapping of dotted fields to sweeps, got {parameters!r}')
    out = [('baseline', {**base, 'sensitivity.parameter': 'baseline', 'sensitivity.value': ''})]
    for key, sweep in parameters.items():
        at = f'{where}.parameters.{key}'
        check_choice(f'{at} (section)', str(key).split('.')[0], PATIENT_SECTIONS)
        if not isinstance(sweep, Mapping) or not ({'values', 'range'} & set(sweep)):
            raise ConfigError(f'{at}: expected a grid sweep ({{values: [...]}} or {{range: ...}}), got {sweep!r}')
        for value in grid_values(at, sweep):
            out.append((f'{key}={value}', {**base, key: value, 'sensitivity.parameter': key,
                                           'sensitivity.value': str(value)}))
    return out


def _map_tasks(where: str, grid: Any) -> list[TaskSpec]:
    from jaw_tasks.study.postures import DEVIATION_RANGE_MM, OPENING_RANGE_MM  # noqa: PLC0415

    if not isinstance(grid, Mapping):
        raise ConfigError(f'{where}.grid: expected a mapping with opening_mm and deviation_mm')
    check_keys(f'{where}.grid', grid, ('opening_mm', 'deviation_mm'), required=True)
    axes = {}
    for key, rng in (('opening_mm', OPENING_RANGE_MM), ('deviation_mm', DEVIATION_RANGE_MM)):
        node = grid[key]
        values = grid_values(f'{where}.grid.{key}', node) if isinstance(node, Mapping) else node
        if not isinstance(values, list) or not values:
            raise ConfigError(f'{where}.grid.{key}: expected a list or a sweep, got {node!r}')
        axes[key] = [check_range(f'{where}.grid.{key}', v, *rng) for v in values]
    return [TaskSpec('clench_ip', {}, True, {'opening_mm': o, 'deviation_mm': d})
            for o in axes['opening_mm'] for d in axes['deviation_mm']]


def expand_study(spec: Mapping[str, Any], where: str = 'study') -> Study:
    """Validate a parsed study mapping and expand it into its runs (see :mod:`jaw_tasks.study.spec`)."""
    kind = check_choice(f'{where}: kind', spec.get('kind', 'runs'), KINDS)
    check_keys(where, spec, COMMON_KEYS + KIND_KEYS[kind])
    missing = [k for k in ('study',) + KIND_KEYS[kind] if k not in spec]
    if missing:
        raise ConfigError(f'{where}.{missing[0]}: missing (a {kind} study needs {["study", *KIND_KEYS[kind]]})')
    name = spec['study']
    if not isinstance(name, str) or not name:
        raise ConfigError(f'{where}.study: expected a name (a non-empty string), got {name!r}')
    seed = spec.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f'{where}.seed: expected an integer >= 0, got {seed!r}')
    h_s = check_range(f'{where}.h_s', spec.get('h_s', 1e-3), 0.0, 0.01, lo_open=True)
    kernel = spec.get('kernel', RunConfig.kernel)
    save_series = spec.get('save_series', True)
    if not isinstance(save_series, bool):
        raise ConfigError(f'{where}.save_series: expected true or false, got {save_series!r}')
    rng = np.random.default_rng(seed)  # the study's one generator: every random draw, in file order
    if kind == 'sensitivity':
        patients = _sensitivity_patients(where, spec, rng)
    else:
        patients = _patients(f'{where}.patients', spec['patients'], rng)
    tasks = _map_tasks(where, spec['grid']) if kind == 'bite_force_map' else _tasks(f'{where}.tasks', spec['tasks'])
    controllers = _controllers(f'{where}.controllers', spec.get('controllers'))
    n = len(patients) * len(controllers) * len(tasks)
    if n > MAX_RUNS:
        raise ConfigError(f'{where}: expands to {n} runs, more than {MAX_RUNS}; check the grids')
    runs: list[RunSpec] = []
    for patient, overrides in patients:
        noise = check_range(f'{where}: patient {patient!r}.target_noise_m', overrides.get('target_noise_m', 0.0), 0.0,
                            MAX_TARGET_NOISE_M)
        for ctrl, ctrl_overrides in controllers:
            base = _configs(f'{where}: patient {patient!r}, controller {ctrl!r}', h_s, kernel,
                            {k: v for k, v in overrides.items() if not k.startswith('sensitivity.')
                             and k != 'target_noise_m'}, ctrl_overrides)
            for task in tasks:
                if noise and task.capacity:
                    raise ConfigError(f'{where}: patient {patient!r}.target_noise_m: a capacity search runs without '
                                      f'target noise; give the noisy patient plain tasks')
                config = base
                if task.posture:
                    from jaw_tasks.study.postures import bolus_offset_m  # noqa: PLC0415

                    config = {**base, 'model': {**base['model'], 'bite_plane_offset_m': bolus_offset_m(**task.posture)}}
                    if base['controller_model'] is not None:
                        config['controller_model'] = {**base['controller_model'],
                                                      'bite_plane_offset_m': config['model']['bite_plane_offset_m']}
                columns = {**overrides, **ctrl_overrides, **{f'task.{k}': v for k, v in task.options.items()},
                           **{f'grid.{k}': v for k, v in task.posture.items()}}
                labels = (patient, ctrl, task.label)
                runs.append(RunSpec(len(runs), name, patient, ctrl, task, columns, config,
                                    run_hash(config, task, labels, (noise, seed)), noise, seed))
    settings = {'h_s': h_s, 'save_series': save_series}
    if kind == 'bite_force_map':
        settings['grid'] = spec['grid']
    return Study(name, kind, seed, tuple(runs), settings, where)
