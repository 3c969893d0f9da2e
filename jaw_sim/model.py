"""The jaw model as arrays: body, muscle lines, activation groups, constraints, scar, damping.

:func:`build_model` turns the data package (``jaw_sim/data/model.json``, SI units, from the
ArtiSynth dynjaw model, Hannam et al. 2008) and a :class:`ModelConfig` into a :class:`JawModel`
whose arrays the force and step code use directly. Frame: +x patient left, +y posterior,
+z superior; the jaw body frame equals the world frame at the intercuspal position (IP), so every
jaw-fixed point is given in body coordinates = world coordinates at IP (metres).
:class:`ModelConfig` and its ranges live in :mod:`jaw_sim.model_config` and are re-exported here.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jaw_sim.errors import ModelError
from jaw_sim.model_config import (
    BITE_PLANES,
    FRAGMENT_MASS_VARIANTS,
    LATERAL_WALLS,
    MAX_BITE_PLANE_OFFSET_M,
    SCAR_AXIAL_MIN_LENGTH_M,
    SCAR_DAMPING_RANGE_NS_PER_M,
    SCAR_PARAMETERS,
    SCAR_POINT_EXTENT_M,
    SCAR_PRE_STRETCH_RANGE_M,
    SCAR_REST_LENGTH_RANGE_M,
    SCAR_STIFFNESS_RANGE_N_PER_M,
    SCAR_VARIANTS,
    ModelConfig,
)
from jaw_sim.muscles import MuscleLaw

__all__ = ['BITE_PLANES', 'FRAGMENT_MASS_VARIANTS', 'LATERAL_WALLS', 'MAX_BITE_PLANE_OFFSET_M',
           'SCAR_AXIAL_MIN_LENGTH_M', 'SCAR_DAMPING_RANGE_NS_PER_M', 'SCAR_PARAMETERS', 'SCAR_POINT_EXTENT_M',
           'SCAR_PRE_STRETCH_RANGE_M', 'SCAR_REST_LENGTH_RANGE_M', 'SCAR_STIFFNESS_RANGE_N_PER_M',
           'SCAR_VARIANTS', 'JawModel', 'ModelConfig', 'PlaneConstraint', 'build_model', 'line_activation_map',
           'model_data', 'posture_data']

Array = NDArray[np.float64]

@dataclass(frozen=True)
class PlaneConstraint:
    """A body point kept on a plane, or on a piecewise-planar curve extruded along x.

    ``points_m`` (k+1, 3) and ``normals`` (k, 3) describe k segments; a plane is k = 1 with
    ``points_m[1]`` a second point on it. The active plane is that of the nearest segment (end
    segments extend beyond their ends). Normals point into the allowed side.
    """

    name: str
    point_index: int
    points_m: Array
    normals: Array
    unilateral: bool


@dataclass(frozen=True)
class JawModel:
    """Arrays of one jaw model (SI units); see :func:`build_model`."""

    config: ModelConfig
    mass_kg: float
    com_body_m: Array
    inertia_com_kg_m2: Array
    gravity_m_s2: Array
    line_names: tuple[str, ...]
    activation_names: tuple[str, ...]
    activation_map: Array
    activation_csa_mm2: Array
    line_jaw_point_m: Array
    line_fixed_point_m: Array
    muscle_law: MuscleLaw
    constraints: tuple[PlaneConstraint, ...]
    scar_jaw_point_m: Array
    scar_anchor_m: Array
    scar_stiffness_N_per_m: Array
    scar_damping_Ns_per_m: Array
    scar_rest_length_m: Array
    scar_axial: Array
    frame_damping_Ns_per_m: float
    frame_damping_Nms_per_rad: float
    body_points_m: Array
    point_names: tuple[str, ...]
    landmarks_m: dict[str, Array] = field(default_factory=dict)

    @property
    def n_activations(self) -> int:
        """Number of activations (controls), e.g. 13 in the hemi model."""
        return len(self.activation_names)

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """Names of the constraints, in the order of the rows of G and of the multipliers."""
        return tuple(c.name for c in self.constraints)

    def point_index(self, name: str) -> int:
        """Index of a named body point in ``body_points_m`` (raises ModelError if unknown)."""
        try:
            return self.point_names.index(name)
        except ValueError:
            raise ModelError(f'unknown body point {name!r}; known: {list(self.point_names)}') from None


@lru_cache(maxsize=1)
def model_data() -> dict[str, Any]:
    """The parsed ``model.json`` of the data package (cached)."""
    return json.loads(resources.files('jaw_sim').joinpath('data/model.json').read_text())


@lru_cache(maxsize=1)
def posture_data() -> dict[str, Any]:
    """The parsed ``postures.json`` of the data package (cached)."""
    return json.loads(resources.files('jaw_sim').joinpath('data/postures.json').read_text())


def _get(data: dict[str, Any], path: str) -> Any:
    node: Any = data
    for key in path.split('.'):
        try:
            node = node[key]
        except (KeyError, TypeError):
            raise ModelError(f'model.json: missing field {path!r} (at {key!r})') from None
    return node


def _vec(data: dict[str, Any], path: str, shape: tuple[int, ...] = (3,)) -> Array:
    value = np.asarray(_get(data, path), dtype=float)
    if value.shape != shape or not np.all(np.isfinite(value)):
        raise ModelError(f'model.json: {path} must be a finite array of shape {shape}, got {value.shape}')
    return value


def _activation_code(muscle: dict[str, Any], by_name: dict[str, dict[str, Any]]) -> str:
    """Paper code of a muscle line's activation: RAT, LDI, RMY, ... (left codes by mirroring)."""
    name = muscle['name']
    right = by_name.get('r' + name[1:])
    code = (right or muscle).get('paper_code')
    if not code:
        raise ModelError(f'model.json: muscle {name!r} has no paper_code on its right-side twin')
    suffix = code.split()[0][1:]
    return name[0].upper() + suffix


def line_activation_map(line_names: tuple[str, ...], activation_names: tuple[str, ...]) -> Array:
    """0/1 matrix (lines x activations) of which activation drives which muscle line, by name.

    Raises
    ------
    ModelError
        A line name that is not a muscle of the data, or whose activation is not listed.
    """
    by_name = {m['name']: m for m in _get(model_data(), 'muscles')}
    mapping = np.zeros((len(line_names), len(activation_names)))
    for i, line in enumerate(line_names):
        if line not in by_name:
            raise ModelError(f'muscle line {line!r} is not in model.json; known: {sorted(by_name)}')
        code = _activation_code(by_name[line], by_name)
        if code not in activation_names:
            raise ModelError(f'muscle line {line!r} is driven by {code!r}, which is not among {list(activation_names)}')
        mapping[i, activation_names.index(code)] = 1.0
    return mapping


def _segments(data: dict[str, Any], path: str) -> tuple[Array, Array]:
    points = np.asarray(_get(data, path + '.segment_points_m'), dtype=float)
    normals = np.asarray(_get(data, path + '.segment_normals'), dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or normals.shape != (points.shape[0] - 1, 3):
        raise ModelError(f'model.json: {path}: need k+1 segment points and k normals (3-vectors)')
    return points, normals


def _plane(data: dict[str, Any], path: str) -> tuple[Array, Array]:
    point = _vec(data, path + '.point_m')
    normal = _vec(data, path + '.normal')
    normal = normal / np.linalg.norm(normal)
    tangent = np.cross(normal, [1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.cross(normal, [0.0, 1.0, 0.0])
    return np.stack([point, point + 1e-2 * tangent / np.linalg.norm(tangent)]), normal[None, :]


def _scar_springs(data: dict[str, Any],
                  config: ModelConfig) -> tuple[list[Array], list[Array], list[float], list[float], list[float]]:
    """Jaw points, anchors, stiffnesses, dampings and rest lengths of the scar springs: the named set, overridden.

    ``recommended`` and ``repository`` springs are zero-rest-length springs ``f = K (anchor - point) - d v``
    (README 3.5); the repository's three springs are each isotropic, i.e. three orthogonal axial springs of
    ``K``. ``axial`` is the recommended spring with a rest length, its anchor ``rest length + pre-stretch``
    from the jaw point (:mod:`jaw_sim.spring_kernels`).
    """
    points, anchors, k, d, rest = [], [], [], [], []
    if config.scar in ('recommended', 'axial'):
        rec = 'scar.recommended_reimplementation'
        point = _vec(data, rec + '.jaw_point_m')
        anchor = _vec(data, rec + '.anchor_m')
        rest_length = config.scar_rest_length_m or 0.0
        if config.scar_jaw_point_m or config.scar_pre_stretch_m is not None or config.scar == 'axial':
            direction = _vec(data, rec + '.anchor_offset_direction')
            stretch = (float(_get(data, rec + '.anchor_offset_m')) if config.scar_pre_stretch_m is None
                       else config.scar_pre_stretch_m)
            point = np.asarray(config.scar_jaw_point_m, dtype=float) if config.scar_jaw_point_m else point
            anchor = point + (rest_length + stretch) * direction / np.linalg.norm(direction)
        points.append(point)
        rest.append(rest_length)
        anchors.append(anchor)
        k.append(float(_get(data, rec + '.stiffness_N_per_m')))
        d.append(float(_get(data, rec + '.damping_Ns_per_m')))
    elif config.scar == 'repository':
        for key, spring in _get(data, 'scar.repo_JawHemi.springs').items():
            points.append(_vec(data, f'scar.repo_JawHemi.springs.{key}.jaw_point_m'))
            anchors.append(np.asarray(spring['anchor_m'], dtype=float))
            k.append(float(_get(data, 'scar.repo_JawHemi.stiffness_N_per_m_each_axis')))
            d.append(float(_get(data, 'scar.repo_JawHemi.damping')))
            rest.append(0.0)
    if config.scar_stiffness_N_per_m is not None:
        k = [config.scar_stiffness_N_per_m] * len(k)
    if config.scar_damping_Ns_per_m is not None:
        d = [config.scar_damping_Ns_per_m] * len(d)
    return points, anchors, k, d, rest


def _tmj(data: dict[str, Any], config: ModelConfig, path: str, landmark: str) -> tuple[Array, Array]:
    """Segments of a TMJ surface: the curvilinear eminence or the intact JawDemo's 40 deg plane."""
    if config.tmj_surface == 'curvilinear':
        return _segments(data, f'constraints.{path}')
    normal = _vec(data, 'constraints.planar_TMJ_intact_JawDemo.normal')
    point = _vec(data, f'landmarks.{landmark}.pos_m')
    tangent = np.cross([1.0, 0.0, 0.0], normal)
    return np.stack([point, point + 1e-2 * tangent / np.linalg.norm(tangent)]), (normal / np.linalg.norm(normal))[None]


def build_model(config: ModelConfig | None = None) -> JawModel:
    """Build the arrays of the jaw model described by ``config``.

    Rest lengths follow ArtiSynth: each muscle's optimal length is reset to its length at IP and
    its maximum length keeps the table's max/opt ratio, so at IP every muscle has FL = 1 and no
    passive force.

    Parameters
    ----------
    config : ModelConfig, optional
        Model choices; defaults to the paper's hemi model.

    Returns
    -------
    JawModel

    Raises
    ------
    ModelError
        The data package is malformed.
    """
    config = config or ModelConfig()
    data = model_data()
    hemi = config.variant == 'hemi'
    body = _get(data, f'bodies.jaw_fragment.{config.fragment_mass}' if hemi else 'bodies.jaw_intact_repo')
    muscles = [m for m in _get(data, 'muscles') if m['attaches_to_jaw'] and (m['in_hemi_model'] or not hemi)]
    if hemi and config.rmy == 'anterior_only':
        muscles = [m for m in muscles if m['name'] != 'rpm']
    by_name = {m['name']: m for m in _get(data, 'muscles')}
    codes = [_activation_code(m, by_name) for m in muscles]
    if config.rmy == 'separate_parts':
        codes = [c + 'P' if m['name'][1:] == 'pm' else c for c, m in zip(codes, muscles)]
    activation_names = tuple(dict.fromkeys(codes))
    activation_map = np.zeros((len(muscles), len(activation_names)))
    for i, code in enumerate(codes):
        activation_map[i, activation_names.index(code)] = 1.0
    first_member = [codes.index(a) for a in activation_names]

    jaw_points, fixed_points = [], []
    for m in muscles:
        origin_on_jaw = m['origin_body'] == 'jaw'
        jaw_points.append(m['origin_m'] if origin_on_jaw else m['insertion_m'])
        fixed_points.append(m['insertion_m'] if origin_on_jaw else m['origin_m'])
    jaw_points_m = np.asarray(jaw_points, dtype=float)
    fixed_points_m = np.asarray(fixed_points, dtype=float)
    opt_length = np.linalg.norm(fixed_points_m - jaw_points_m, axis=1)
    ratio = np.array([m['table_max_length_m'] / m['table_opt_length_m'] for m in muscles])

    point_names = ['lower_incisor', 'right_condyle', 'right_molar', 'left_condyle', 'left_molar', 'body_origin']
    points = [_vec(data, 'landmarks.lower_incisor.pos_m'), _vec(data, 'landmarks.right_condyle_rtmj.pos_m'),
              _vec(data, 'landmarks.right_first_molar_rbite.pos_m'), _vec(data, 'landmarks.left_condyle_ltmj.pos_m'),
              _vec(data, 'landmarks.left_first_molar_lbite.pos_m'), np.zeros(3)]
    unilateral = config.joint == 'unilateral'
    post_unilateral = unilateral or config.posterior_wall == 'unilateral'
    walls = config.posterior_wall != 'absent'
    constraints = [PlaneConstraint('RTMJ', 1, *_tmj(data, config, 'RTMJ', 'right_condyle_rtmj'), unilateral)]
    if walls:
        constraints.append(PlaneConstraint('RPOST', 1, *_plane(data, 'constraints.RPOST'), post_unilateral))
    if not hemi:
        constraints.append(
            PlaneConstraint('LTMJ', 3, *_tmj(data, config, 'intact_only_LTMJ', 'left_condyle_ltmj'), unilateral))
        if walls:
            constraints.append(
                PlaneConstraint('LPOST', 3, *_plane(data, 'constraints.intact_only_LPOST'), post_unilateral))
    for name in config.bite_planes:
        plane_points, plane_normal = _plane(data, f'constraints.{name}')
        if config.bite_plane_offset_m:
            plane_points = plane_points + config.bite_plane_offset_m * plane_normal
        constraints.append(PlaneConstraint(name, 2 if name == 'RBITE' else 4, plane_points, plane_normal,
                                           config.bite_planes_unilateral))
    for name in config.lateral_walls:
        wall_points, normal = _plane(data, f'constraints.{name}')
        constraints.append(PlaneConstraint(name, 1 if name == 'RLTRL' else 3,
                                           wall_points - config.lateral_wall_clearance_m * normal, normal, True))

    scar_points, scar_anchors, scar_k, scar_d, scar_rest = _scar_springs(data, config) if hemi else ([],) * 5

    gravity = _vec(data, 'gravity.gravity_m_s2') if config.gravity else np.zeros(3)
    return JawModel(
        config=config,
        mass_kg=float(body['mass_kg']),
        com_body_m=np.asarray(body['com_m'], dtype=float),
        inertia_com_kg_m2=np.asarray(body['inertia_about_com_kg_m2'], dtype=float),
        gravity_m_s2=gravity,
        line_names=tuple(m['name'] for m in muscles),
        activation_names=activation_names,
        activation_map=activation_map,
        activation_csa_mm2=np.array([muscles[i]['csa_mm2_equivalent'] for i in first_member], dtype=float),
        line_jaw_point_m=jaw_points_m,
        line_fixed_point_m=fixed_points_m,
        muscle_law=MuscleLaw(
            max_force_N=np.array([m['max_force_N'] for m in muscles], dtype=float),
            opt_length_m=opt_length,
            max_length_m=opt_length * ratio,
            tendon_ratio=np.array([m['tendon_ratio'] for m in muscles], dtype=float),
            passive_fraction=np.array([m['passive_fraction'] for m in muscles], dtype=float),
            damping_Ns_per_m=np.full(len(muscles), config.muscle_damping_Ns_per_m)),
        constraints=tuple(constraints),
        scar_jaw_point_m=np.asarray(scar_points, dtype=float).reshape(-1, 3),
        scar_anchor_m=np.asarray(scar_anchors, dtype=float).reshape(-1, 3),
        scar_stiffness_N_per_m=np.asarray(scar_k, dtype=float),
        scar_damping_Ns_per_m=np.asarray(scar_d, dtype=float),
        scar_rest_length_m=np.asarray(scar_rest, dtype=float),
        scar_axial=np.full(len(scar_k), hemi and config.scar == 'axial'),
        frame_damping_Ns_per_m=float(_get(data, 'damping.jaw_translational_Ns_per_m')
                                     if config.frame_damping_Ns_per_m is None else config.frame_damping_Ns_per_m),
        frame_damping_Nms_per_rad=float(_get(data, 'damping.jaw_rotational_Nms_per_rad')
                                        if config.frame_damping_Nms_per_rad is None
                                        else config.frame_damping_Nms_per_rad),
        body_points_m=np.asarray(points),
        point_names=tuple(point_names),
        landmarks_m={'upper_incisor': _vec(data, 'landmarks.upper_incisor.pos_m')},
    )
