"""What a jaw model is built from: :class:`ModelConfig` (validated) and the ranges it allows.

The model's options as one frozen dataclass: variant, fragment mass, scar (a named set and its
parameters), joint treatment and constraint set, bite planes, damping and the definition of REST.
:func:`jaw_sim.model.build_model` turns it into arrays; every value is checked here, with an error
that names the field and its allowed range.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from jaw_sim.config import check_choice, check_range
from jaw_sim.errors import ConfigError

FRAGMENT_MASS_VARIANTS = ('paper_126g', 'repo_as_coded_200g', 'intact_density_119g')
SCAR_VARIANTS = ('recommended', 'axial', 'repository', 'none')
#: Scar sets with one spring along the data's left/back/down direction: they take a jaw point and a pre-stretch.
SINGLE_SPRING_SCARS = ('recommended', 'axial')
BITE_PLANES = ('RBITE', 'LBITE')
#: Scar parameters that override the named set (``ModelConfig.scar``).
SCAR_PARAMETERS = ('scar_stiffness_N_per_m', 'scar_damping_Ns_per_m', 'scar_pre_stretch_m', 'scar_rest_length_m',
                   'scar_jaw_point_m')
#: Allowed scar stiffness per spring and axis, N/m: the paper gives 200 N/m, the repository 800 N/m
#: per axis; up to 4000 N/m (5x the repository) covers a stiff scar without making the step stiff.
SCAR_STIFFNESS_RANGE_N_PER_M = (0.0, 4000.0)
#: Allowed scar damping, N s/m: not given by the paper (README 3.5); 0 (repository) to 50 (above the
#: frame's 20 N s/m, so a scar can dominate the damping).
SCAR_DAMPING_RANGE_NS_PER_M = (0.0, 50.0)
#: Allowed pre-stretch, m: the package's 10 mm is a choice (README 3.5); 0 (force-free at IP, the
#: repository's set-up) to 30 mm (15 N at 200 N/m, an eighth of the paper's DEV15 bite force).
SCAR_PRE_STRETCH_RANGE_M = (0.0, 0.03)
#: Allowed rest length of the axial scar, m: not given by the paper (README 3.5); 0 (the zero-rest-length
#: spring's elastic force) to 60 mm, the span of the resected left body that a scar band bridges (the
#: repository's scar points lie 30-57 mm from the fragment surface).
SCAR_REST_LENGTH_RANGE_M = (0.0, 0.06)
#: Shortest axial scar at IP (rest length + pre-stretch), m: its line direction must be defined.
SCAR_AXIAL_MIN_LENGTH_M = 1e-3
#: A scar jaw point must lie within this distance of the world origin per coordinate, m (the fragment and
#: the resected body lie within +-60 mm in x, the jaw within 100 mm of the origin).
SCAR_POINT_EXTENT_M = 0.1
#: Largest bite-plane offset (bolus thickness), m.
MAX_BITE_PLANE_OFFSET_M = 0.03
LATERAL_WALLS = ('RLTRL', 'LLTRL')


@dataclass(frozen=True)
class ModelConfig:
    """Which model to build.

    Parameters
    ----------
    variant : {'hemi', 'intact'}
        ``hemi``: the resected fragment (paper); ``intact``: both sides, both joints, no scar.
    fragment_mass : str
        Mass variant of the fragment, see the data README section 3.1 (ignored by ``intact``,
        which uses the repository's 200 g intact jaw).
    scar : {'recommended', 'axial', 'repository', 'none'}
        Scar model: the data README's recommended single 200 N/m pre-stretched zero-rest-length
        spring (isotropic damping); ``axial``, the same spring with a rest length
        (``scar_rest_length_m``, required) and damping along its line; the repository's three
        800 N/m springs anchored at IP; or none (ignored by ``intact``, which has no scar).
        Data README 3.5.
    joint : {'bilateral', 'unilateral'}
        Treatment of the TMJ surface and posterior wall (paper: bilateral).
    bite_planes : tuple of str
        Bite planes present (``'RBITE'``; ``'LBITE'`` only on the intact model). Bilateral.
    rmy : {'both_parts', 'anterior_only', 'separate_parts'}
        Whether activation RMY drives both mylohyoid parts (recommended) or only the anterior
        (hemi: the posterior line removed); ``separate_parts`` keeps both lines and gives the
        posterior parts their own activations ``RMYP``/``LMYP`` (ArtiSynth's ``my`` exciters
        drive the anterior part only).
    gravity : bool
        Gravity (0, 0, -9.8) m/s^2 on.
    muscle_damping_Ns_per_m : float
        Linear damping of every muscle line, N s/m (data: 1).
    scar_stiffness_N_per_m, scar_damping_Ns_per_m : float, optional
        Stiffness (N/m, per axis) and damping (N s/m) of each spring of the scar named by ``scar``
        (``None``: that parameter set's value). Ranges :data:`SCAR_STIFFNESS_RANGE_N_PER_M`,
        :data:`SCAR_DAMPING_RANGE_NS_PER_M`.
    scar_pre_stretch_m : float, optional
        Stretch of the single spring at IP, m (``None``: the set's 10 mm): the anchor lies
        ``scar_rest_length_m + scar_pre_stretch_m`` (recommended: the pre-stretch alone) from the jaw
        point along the data's left/back/down direction, so the force at IP is K times it.
        ``recommended`` and ``axial`` only. Range :data:`SCAR_PRE_STRETCH_RANGE_M`.
    scar_rest_length_m : float, optional
        Rest length of the axial scar spring, m (required by ``scar: axial``, refused by the other
        sets). Range :data:`SCAR_REST_LENGTH_RANGE_M`; rest length + pre-stretch at least
        :data:`SCAR_AXIAL_MIN_LENGTH_M`.
    scar_jaw_point_m : tuple of 3 floats, optional
        Jaw attachment point in body (= IP world) coordinates, m (empty: the set's cut-face
        centroid); the anchor moves with it. ``recommended`` and ``axial`` only.
    bite_plane_offset_m : float
        The bite plane moved along its normal (into the allowed side, i.e. down), m: a bolus of this
        thickness between the molars, for clenching at an opened posture (0: the data's plane).
    tmj_surface : {'curvilinear', 'planar'}
        Articular surface of each TMJ: the repository's curvilinear eminence (JawLarynxDemo, the
        paper) or the 40 deg plane of the intact JawDemo.
    posterior_wall : {'as_joint', 'unilateral', 'absent'}
        The posterior walls follow ``joint``, are one-sided whatever ``joint`` is (JawDemo), or are
        absent (a data README unknown: whether the wall acts during clenching).
    bite_planes_unilateral : bool
        Bite planes one-sided (teeth may part; ArtiSynth) instead of bilateral (the paper's clench).
    lateral_walls : tuple of str
        One-sided lateral walls on the condyles: ``'RLTRL'``, ``'LLTRL'`` (intact model only).
    lateral_wall_clearance_m : float
        How far, m, each condyle may move laterally before its wall (``JawModel.java``: 1e-4;
        ``JawDemo``: 0).
    frame_damping_Ns_per_m, frame_damping_Nms_per_rad : float, optional
        Jaw frame damping at the body-frame origin; ``None``: the data's 20 N s/m and 2e-4
        N m s/rad (JawLarynxDemo). JawDemo uses 10 and 1e-4.
    contact_compliance_per_kg : float
        0 (default): the exact active-set contact solve, which needs linearly independent
        active constraints. > 0: every active constraint row gets this compliance, 1/kg
        (``G u = g - c lam``), and the one-sided set is found by Murty's least-index pivoting,
        which copes with redundant contacts (e.g. both TMJs, bite planes and posterior walls
        active at IP). 1e-6 changes an active contact velocity by ~1e-8 m/s.
    rest_posture : {'equilibrium', 'data'}
        What REST is for this patient: ``equilibrium``, the zero-activation static equilibrium of
        this model (computed by settling); ``data``, the REST pose given by the data package
        (``postures.json`` REST, the recommended-scar solution), held by the controller like any
        measured posture. A calibrated patient uses ``data``: REST is observed, not a property of
        the model's passive forces.
    """

    variant: Literal['hemi', 'intact'] = 'hemi'
    fragment_mass: str = 'paper_126g'
    scar: str = 'recommended'
    joint: Literal['bilateral', 'unilateral'] = 'bilateral'
    bite_planes: tuple[str, ...] = ()
    rmy: Literal['both_parts', 'anterior_only', 'separate_parts'] = 'both_parts'
    gravity: bool = True
    muscle_damping_Ns_per_m: float = 1.0
    scar_stiffness_N_per_m: float | None = None
    scar_damping_Ns_per_m: float | None = None
    scar_pre_stretch_m: float | None = None
    scar_rest_length_m: float | None = None
    scar_jaw_point_m: tuple[float, ...] = ()
    bite_plane_offset_m: float = 0.0
    tmj_surface: Literal['curvilinear', 'planar'] = 'curvilinear'
    posterior_wall: Literal['as_joint', 'unilateral', 'absent'] = 'as_joint'
    bite_planes_unilateral: bool = False
    lateral_walls: tuple[str, ...] = ()
    lateral_wall_clearance_m: float = 0.0
    frame_damping_Ns_per_m: float | None = None
    frame_damping_Nms_per_rad: float | None = None
    contact_compliance_per_kg: float = 0.0
    rest_posture: Literal['equilibrium', 'data'] = 'equilibrium'

    def __post_init__(self) -> None:
        check_choice('variant', self.variant, ('hemi', 'intact'))
        check_choice('fragment_mass', self.fragment_mass, FRAGMENT_MASS_VARIANTS)
        check_choice('scar', self.scar, SCAR_VARIANTS)
        check_choice('joint', self.joint, ('bilateral', 'unilateral'))
        check_choice('rmy', self.rmy, ('both_parts', 'anterior_only', 'separate_parts'))
        allowed = BITE_PLANES if self.variant == 'intact' else ('RBITE',)
        for i, name in enumerate(self.bite_planes):
            check_choice(f'bite_planes[{i}]', name, allowed)
        check_range('muscle_damping_Ns_per_m', self.muscle_damping_Ns_per_m, 0.0)
        check_range('bite_plane_offset_m', self.bite_plane_offset_m, 0.0, MAX_BITE_PLANE_OFFSET_M)
        self._check_scar()
        self._check_other()

    def _check_scar(self) -> None:
        overrides = {name: getattr(self, name) for name in SCAR_PARAMETERS if getattr(self, name) not in (None, ())}
        if overrides and (self.scar == 'none' or self.variant == 'intact'):
            raise ConfigError(f'{next(iter(overrides))}: the model has no scar (variant {self.variant!r}, '
                              f'scar {self.scar!r}); remove the scar parameters')
        single_only = [n for n in ('scar_pre_stretch_m', 'scar_jaw_point_m') if n in overrides]
        if single_only and self.scar not in SINGLE_SPRING_SCARS:
            raise ConfigError(f'{single_only[0]}: only the single spring (scar: recommended or axial) takes it; '
                              f'scar {self.scar!r} has its anchors at the jaw points (data README 3.5)')
        if self.scar_rest_length_m is not None and self.scar != 'axial':
            raise ConfigError(f'scar_rest_length_m: only the axial spring (scar: axial) has a rest length; '
                              f'scar {self.scar!r} is zero-rest-length (data README 3.5)')
        if self.scar_stiffness_N_per_m is not None:
            check_range('scar_stiffness_N_per_m', self.scar_stiffness_N_per_m, *SCAR_STIFFNESS_RANGE_N_PER_M)
        if self.scar_damping_Ns_per_m is not None:
            check_range('scar_damping_Ns_per_m', self.scar_damping_Ns_per_m, *SCAR_DAMPING_RANGE_NS_PER_M)
        if self.scar_pre_stretch_m is not None:
            check_range('scar_pre_stretch_m', self.scar_pre_stretch_m, *SCAR_PRE_STRETCH_RANGE_M)
        if self.scar_jaw_point_m:
            if len(self.scar_jaw_point_m) != 3:
                raise ConfigError(f'scar_jaw_point_m: expected 3 coordinates (m), got {list(self.scar_jaw_point_m)}')
            for i, x in enumerate(self.scar_jaw_point_m):
                check_range(f'scar_jaw_point_m[{i}]', x, -SCAR_POINT_EXTENT_M, SCAR_POINT_EXTENT_M)
        if self.scar == 'axial' and self.variant == 'hemi':
            self._check_axial()

    def _check_axial(self) -> None:
        if self.scar_rest_length_m is None:
            raise ConfigError(f'scar_rest_length_m: scar \'axial\' needs a rest length, m, in '
                              f'{list(SCAR_REST_LENGTH_RANGE_M)} (the data give none, README 3.5)')
        check_range('scar_rest_length_m', self.scar_rest_length_m, *SCAR_REST_LENGTH_RANGE_M)
        stretch = self.scar_pre_stretch_m
        if stretch is not None and self.scar_rest_length_m + stretch < SCAR_AXIAL_MIN_LENGTH_M:
            raise ConfigError(f'scar_rest_length_m + scar_pre_stretch_m: {self.scar_rest_length_m + stretch} m '
                              f'is too short; the axial scar needs at least {SCAR_AXIAL_MIN_LENGTH_M} m at IP '
                              f'(its line direction must be defined)')

    def _check_other(self) -> None:
        check_choice('tmj_surface', self.tmj_surface, ('curvilinear', 'planar'))
        check_choice('posterior_wall', self.posterior_wall, ('as_joint', 'unilateral', 'absent'))
        walls = LATERAL_WALLS if self.variant == 'intact' else ('RLTRL',)
        for i, name in enumerate(self.lateral_walls):
            check_choice(f'lateral_walls[{i}]', name, walls)
        check_range('lateral_wall_clearance_m', self.lateral_wall_clearance_m, 0.0, 0.005)
        for name in ('frame_damping_Ns_per_m', 'frame_damping_Nms_per_rad'):
            if getattr(self, name) is not None:
                check_range(name, getattr(self, name), 0.0)
        check_range('contact_compliance_per_kg', self.contact_compliance_per_kg, 0.0, 1e-2)
        check_choice('rest_posture', self.rest_posture, ('equilibrium', 'data'))
