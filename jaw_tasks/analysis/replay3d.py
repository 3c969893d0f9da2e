"""An interactive 3D replay of recorded runs, embedded in the report's HTML page (works offline).

:func:`replay_section` returns one HTML block for all runs: per run a WebGL view of the skull
(maxilla, cranium, hyoid) and of the jaw fragment at its recorded pose, the muscles as rods
coloured by activation (light grey at 0 to red at 1), the target (green, dashed) and actual (blue)
incisor paths, the bite plane of a clench, and the constraint forces (joint, posterior wall, bite)
as arrows pushing on the jaw (the head at the constrained point); a time slider, play and a speed
choice. Everything is in the skull frame, in metres.

The 3D library is three.js 0.170.0 (``three.module.min.js`` and ``OrbitControls.js``, MIT licence,
``data/three/LICENSE``), vendored in the package from npm and embedded in the page once, so the
report needs no network, neither when it is written nor when it is opened. The page loads it
as a module from a blob URL (``replay3d.js``).

Size (measured on a clench report): three.js 0.72 MB per page, the decimated meshes
(``SKULL_MAX_TRIANGLES`` per skull mesh, ``FRAGMENT_MAX_TRIANGLES``) 0.25 MB once, each run 0.12 MB
(``MAX_FRAMES`` frames): 1.1 MB for a report of one run.

The model drawn is the default patient with the run's constraints (bite plane, posterior wall,
intact joint: from the recorded constraint names); its muscle and constraint names must equal
the recorded ones.
"""
from __future__ import annotations

import html
import json
from collections.abc import Mapping
from functools import cache
from importlib import resources
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from jaw_sim.errors import ConfigError
from jaw_sim.evaluation import Evaluator
from jaw_sim.meshes import TriangleMesh, load_model_mesh
from jaw_sim.model import BITE_PLANES, JawModel, ModelConfig, build_model
from jaw_sim.state import JawState
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.timeseries import TimeSeries

Array = NDArray[np.float64]

SKULL_MESH_NAMES = ('maxilla', 'cranium_t', 'hyoid_t')
FRAGMENT_MESH_NAME = 'postcan'
SKULL_MAX_TRIANGLES = 2500
FRAGMENT_MAX_TRIANGLES = 2000
MAX_FRAMES = 150
#: Arrow length per newton of constraint force (m/N): 200 N draws 50 mm.
ARROW_SCALE_M_PER_N = 2.5e-4
#: Coordinates are written to the page rounded to 1 µm.
DECIMALS_M = 6
THREE_VERSION = '0.170.0'
#: The masseter options of ModelConfig.rmy, tried in this order.
RMY_CHOICES: tuple[Literal['both_parts', 'anterior_only', 'separate_parts'], ...] = (
    'both_parts', 'anterior_only', 'separate_parts')
_DATA = ('data', 'three')


def model_for(series: TimeSeries) -> JawModel:
    """The model drawn for ``series``: the default patient with the recorded constraints and muscles.

    The variant (hemi, intact), bite planes and posterior wall follow the recorded constraint names;
    the masseter option (``rmy``) is the one whose muscle and activation names are the recorded ones.

    Raises
    ------
    TaskError
        No such model has the recorded muscle, activation and constraint names.
    """
    names = series.constraint_names
    recorded = (f'3D replay: recorded muscles {list(series.line_names)}, activations {list(series.activation_names)} '
                f'and constraints {list(names)}')
    try:
        models = [build_model(ModelConfig(variant='intact' if 'LTMJ' in names else 'hemi', rmy=rmy,
                                          bite_planes=tuple(n for n in names if n in BITE_PLANES),
                                          posterior_wall='as_joint' if 'RPOST' in names else 'absent'))
                  for rmy in RMY_CHOICES]
    except ConfigError as err:
        raise TaskError(f'{recorded} fit no model: {err}') from err
    for model in models:
        if (model.line_names, model.activation_names, model.constraint_names) == (
                series.line_names, series.activation_names, names):
            return model
    raise TaskError(f'{recorded} are not those of any model (the default: {list(models[0].line_names)}, '
                    f'{list(models[0].activation_names)}, {list(models[0].constraint_names)})')


def frame_rows(n_rows: int, max_frames: int = MAX_FRAMES) -> NDArray[np.intp]:
    """Rows shown as frames: all rows up to ``max_frames``, else ``max_frames`` evenly spaced, first and last kept."""
    if n_rows < 1 or max_frames < 2:
        raise ValueError(f'need at least one row and max_frames >= 2, got {n_rows} and {max_frames}')
    return np.unique(np.rint(np.linspace(0, n_rows - 1, min(n_rows, max_frames))).astype(np.intp))


def replay_data(series: TimeSeries, model: JawModel | None = None, max_frames: int = MAX_FRAMES) -> dict[str, Any]:
    """The numbers one run's view draws (JSON-ready lists, metres, newtons, seconds).

    Parameters
    ----------
    series : TimeSeries
        The recorded run.
    model : JawModel, optional
        The patient (default :func:`model_for`).
    max_frames : int
        At most this many frames (rows, :func:`frame_rows`).

    Returns
    -------
    dict
        ``t_s`` (frames), ``p_m`` and ``quaternion_xyzw`` (jaw pose per frame), ``muscle_jaw_m``
        (frames × lines × 3, world positions of the jaw ends), ``muscle_fixed_m`` (lines × 3),
        ``muscle_activation`` (frames × lines, each line's activation), ``incisor_m`` and
        ``target_incisor_m`` (frames × 3), ``constraint_names``, ``force_point_m`` and
        ``force_N`` (frames × constraints × 3: the constrained point and the force on the jaw there,
        ``force × normal``), ``bite_plane`` (``point_m``, ``normal``, or None), ``arrow_m_per_N``.
    """
    model = model_for(series) if model is None else model
    rows = frame_rows(series.n, max_frames)
    evaluator = Evaluator(model)
    ends, points, forces = [], [], []
    point_rows = [c.point_index for c in model.constraints]
    for i in rows:
        R, p = series.rotation(int(i)), series['p_m'][i]
        ends.append(model.line_jaw_point_m @ R.T + p)
        ev = evaluator.evaluate(JawState.from_pose(R, p, model.com_body_m), 1e-3)
        points.append(ev.landmarks_m[point_rows])
        forces.append(series['constraint_force_N'][i][:, None] * ev.G[:, :3])
    bite = [c for c in model.constraints if c.name in BITE_PLANES]
    return {
        't_s': _r(series['t_s'][rows]), 'p_m': _r(series['p_m'][rows]),
        'quaternion_xyzw': _r(series['quaternion'][rows], 9),
        'muscle_jaw_m': _r(np.array(ends)), 'muscle_fixed_m': _r(model.line_fixed_point_m),
        'muscle_activation': _r(series['activation'][rows] @ model.activation_map.T, 4),
        'line_names': list(model.line_names),
        'incisor_m': _r(series['incisor_m'][rows]), 'target_incisor_m': _r(series['target_incisor_m'][rows]),
        'constraint_names': list(model.constraint_names),
        'force_point_m': _r(np.array(points)), 'force_N': _r(np.array(forces), 3),
        'bite_plane': ({'point_m': _r(bite[0].points_m[0]), 'normal': _r(bite[0].normals[0], 9)} if bite else None),
        'arrow_m_per_N': ARROW_SCALE_M_PER_N,
    }


@cache
def mesh_data() -> str:
    """JSON of the decimated meshes: ``skull`` (world), ``fragment`` (body frame); ``vertices_m``, ``triangles``."""
    def entry(mesh: TriangleMesh) -> dict[str, Any]:
        return {'vertices_m': _r(mesh.vertices_m.reshape(-1)), 'triangles': mesh.triangles.reshape(-1).tolist()}
    return _json({'skull': [entry(load_model_mesh(n, SKULL_MAX_TRIANGLES)) for n in SKULL_MESH_NAMES],
                  'fragment': entry(load_model_mesh(FRAGMENT_MESH_NAME, FRAGMENT_MAX_TRIANGLES))})


def replay_section(series_by_label: Mapping[str, TimeSeries]) -> str:
    """The report's "3D replay" HTML section: the library, the meshes and one view per run.

    Parameters
    ----------
    series_by_label : mapping of str to TimeSeries
        The runs, by their report label (used as element ids; file-name-safe).

    Returns
    -------
    str
        HTML, '' if there is no run.

    Raises
    ------
    TaskError
        A run's model cannot be drawn (:func:`model_for`) or a drawn value is not finite (the message
        names the run).
    """
    if not series_by_label:
        return ''
    parts = ['<h2 id="replay3d">3D replay</h2>', '<style>.jaw-replay{display:inline-block}</style>',
             '<p>Skull frame, seen from the front right; drag to rotate, right-drag to pan, wheel to zoom. '
             'Muscles grey (activation 0) to red (1); incisor: target green (dashed), actual blue; '
             'constraint forces on the jaw as arrows ending at their point '
             f'({ARROW_SCALE_M_PER_N * 1e3:g} mm per N); a clench\'s bite plane in orange. '
             f'three.js {THREE_VERSION} (MIT), embedded.</p>',
             _script('text/plain', 'jaw-three-js', _vendored('three.module.min.js')),
             _script('text/plain', 'jaw-orbit-js', _vendored('OrbitControls.js')),
             _script('application/json', 'jaw-replay-meshes', mesh_data())]
    for label, series in series_by_label.items():
        source = f'jaw-replay-data-{label}'
        try:
            data = _json(replay_data(series))
        except ValueError as err:  # json: NaN or infinity in a column drawn
            raise TaskError(f'3D replay of {label}: {err}') from err
        parts += [f'<h3>{html.escape(label)}</h3>',
                  f'<div class="jaw-replay" data-run="{html.escape(label)}" data-source="{html.escape(source)}">'
                  '<canvas width="720" height="480"></canvas><div class="jaw-replay-controls">'
                  '<button type="button">play</button> <input type="range" min="0" value="0" step="1"> '
                  '<select><option value="0.1">0.1×</option><option value="0.25" selected>0.25×</option>'
                  '<option value="1">1×</option></select> <output></output></div></div>',
                  _script('application/json', source, data)]
    parts.append(f'<script type="module">{_viewer_js()}</script>')
    return '\n'.join(parts)


# --------------------------------------------------------------------------- helpers

def _r(values: Array, decimals: int = DECIMALS_M) -> Any:
    """Rounded nested lists of ``values``."""
    return np.round(np.asarray(values, dtype=np.float64), decimals).tolist()


def _json(data: Mapping[str, Any]) -> str:
    """Compact JSON that cannot end its ``<script>`` element."""
    return json.dumps(data, separators=(',', ':'), allow_nan=False).replace('</', '<\\/')


def _script(kind: str, element_id: str, text: str) -> str:
    if '</script' in text.lower():
        raise TaskError(f'3D replay: {element_id} contains "</script" and cannot be embedded')
    return f'<script type="{kind}" id="{html.escape(element_id)}">{text}</script>'


@cache
def _vendored(name: str) -> str:
    """A vendored three.js file (``jaw_tasks/analysis/data/three/<name>``)."""
    return resources.files('jaw_tasks.analysis').joinpath(*_DATA, name).read_text(encoding='utf-8')


@cache
def _viewer_js() -> str:
    return resources.files('jaw_tasks.analysis').joinpath('data', 'replay3d.js').read_text(encoding='utf-8')
