"""Controller settings and presets.

The ``paper`` preset reproduces Stavness et al. (2010): ``w_m = 1``, ``w_c = 1``, ``w_a = 0.1``,
regulariser ``1/2 a^T W^-1 a`` with ``W = diag(CSA)``, no normalisation. Those weights were
chosen in ArtiSynth's units (lengths in mm, force unit 1 mN = kg mm/s^2, CSA in mm^2), so the
preset expresses every term in those units before weighting:

* movement rows: translational velocities in mm/s (SI value x 1e3), angular velocities in rad/s
  (x 1); the motion residual is ``S (v* - J u)`` with ``S = diag(1e3, 1e3, 1e3, 1, 1, 1)``;
* constraint-force rows: impulses in mN s (SI value x 1e3);
* regulariser: ``W`` = CSA in mm^2 (paper Table 1 / data README).

In plain SI the same weights let the regulariser dominate the (1e6 times smaller) motion term
and the incisor lags by several mm; in these units it tracks to about 0.1 mm.

The ``normalized`` preset divides each least-squares term (H, b) by ``||H||_F`` and the
regulariser matrix by its trace, as ArtiSynth has done since 2024, so the weights are
unit-free ratios.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from jaw_inverse.activation import (
    THELEN_ACTIVATION_TIME_CONSTANT_S,
    THELEN_DEACTIVATION_TIME_CONSTANT_S,
    ActivationDynamics,
)
from jaw_inverse.errors import ControllerConfigError
from jaw_sim.config import check_choice, check_range
from jaw_sim.errors import ConfigError
from jaw_sim.model_config import BITE_PLANES

#: Constraints that ``unilateral_constraints`` may name (those of either model variant; one absent
#: from a model, such as a bite plane outside clenches, is not in its QP).
ONE_SIDED_CANDIDATES = ('RTMJ', 'RPOST', 'LTMJ', 'LPOST', *BITE_PLANES)

PRESET_SCALES = {
    # preset: (translational velocity scale, angular velocity scale, impulse scale)
    'paper': (1e3, 1.0, 1e3),
    'normalized': (1.0, 1.0, 1.0),
}


@dataclass(frozen=True)
class ControllerConfig:
    """Weights, regularisers, bounds and solver of the tracking QP (paper Eq. 11).

    Parameters
    ----------
    preset : {'paper', 'normalized'}
        Units of the terms (see the module docstring).
    w_motion, w_force : float
        Weights of the movement and constraint-force terms (paper ``w_m``, ``w_c``).
    w_l2 : float
        Weight of the L2 regulariser (paper ``w_a``); must be > 0 so the QP is strictly convex.
    l2_weights : {'inverse_csa', 'uniform'}
        ``W^-1 = diag(1 / CSA)`` (paper) or the identity.
    w_l1 : float
        Weight of the L1 term ``sum(a)`` (selects fewer active muscles).
    w_damping : float
        Weight of ``1/2 ||a - a_prev||^2`` (smooths activations in time).
    chase_time_s : float
        Time constant ``T`` of the position correction ``v* = v_t + (x_t - x) / T``, s;
        0 means one step (the paper's finite-difference scheme).
    solver : {'active_set', 'daqp', 'osqp', 'osqp_refined'}
        QP backend (``jaw_inverse.qp.registry``). ``active_set`` (the default) is compiled and runs
        inside the fused and compiled kernels; it agrees with ``daqp`` to about 2e-8 in activations.
    failure_policy : {'raise', 'hold_previous'}
        On a failed QP solve: raise :class:`~jaw_inverse.errors.SolverError`, or apply the
        previous activations and report the step as ``held`` in the diagnostics.
    bounds : mapping of activation name to (lower, upper)
        Per-muscle activation bounds within [0, 1] (e.g. ``{'RSM': (0, 0.3)}`` for a weakened
        muscle, ``(0, 0)`` for a missing one); others are [0, 1].
    max_target_displacement_m : float
        Targets moving the incisor (or a targeted point) further than this from IP are refused, m.
    max_target_force_N : float
        Largest allowed constraint-force target magnitude, N.
    unilateral_constraints : tuple of str
        Constraints the QP treats as one-sided (push, never pull; may open), e.g.
        ``('RTMJ', 'RPOST', 'RBITE')``; the others are bilateral as in the paper
        (:mod:`jaw_inverse.extended`; needs ``solver='daqp'``).
    activation_dynamics : {'none', 'first_order'}
        ``'first_order'``: the QP's variables are excitations, the activations follow the
        Thelen/Winters first-order dynamics (:mod:`jaw_inverse.activation`).
    activation_time_constant_s, deactivation_time_constant_s : float
        Its time constants, s, in (0, 1] (defaults: OpenSim's Thelen2003Muscle, 15 and 50 ms).
    """

    preset: Literal['paper', 'normalized'] = 'paper'
    w_motion: float = 1.0
    w_force: float = 1.0
    w_l2: float = 0.1
    l2_weights: Literal['inverse_csa', 'uniform'] = 'inverse_csa'
    w_l1: float = 0.0
    w_damping: float = 0.0
    chase_time_s: float = 0.0
    solver: Literal['daqp', 'osqp', 'osqp_refined', 'active_set'] = 'active_set'
    failure_policy: Literal['raise', 'hold_previous'] = 'raise'
    bounds: dict[str, tuple[float, ...]] = field(default_factory=dict)
    max_target_displacement_m: float = 0.05
    max_target_force_N: float = 1000.0
    unilateral_constraints: tuple[str, ...] = ()
    activation_dynamics: Literal['none', 'first_order'] = 'none'
    activation_time_constant_s: float = THELEN_ACTIVATION_TIME_CONSTANT_S
    deactivation_time_constant_s: float = THELEN_DEACTIVATION_TIME_CONSTANT_S

    def __post_init__(self) -> None:
        try:
            check_choice('preset', self.preset, tuple(PRESET_SCALES))
            check_choice('l2_weights', self.l2_weights, ('inverse_csa', 'uniform'))
            check_choice('solver', self.solver, ('daqp', 'osqp', 'osqp_refined', 'active_set'))
            check_choice('failure_policy', self.failure_policy, ('raise', 'hold_previous'))
            for name in ('w_motion', 'w_force', 'w_l1', 'w_damping', 'chase_time_s'):
                check_range(name, getattr(self, name), 0.0)
            check_range('w_l2', self.w_l2, 0.0, lo_open=True)
            check_range('max_target_displacement_m', self.max_target_displacement_m, 0.0, lo_open=True)
            check_range('max_target_force_N', self.max_target_force_N, 0.0, lo_open=True)
            for i, name in enumerate(self.unilateral_constraints):
                check_choice(f'unilateral_constraints[{i}]', name, ONE_SIDED_CANDIDATES)
            check_choice('activation_dynamics', self.activation_dynamics, ('none', 'first_order'))
            ActivationDynamics(self.activation_time_constant_s, self.deactivation_time_constant_s)
            for name, bound in self.bounds.items():
                if len(bound) != 2:
                    raise ControllerConfigError(f'bounds[{name}]: expected (lower, upper), got {bound!r}')
                lo = check_range(f'bounds[{name}][0]', bound[0], 0.0, 1.0)
                check_range(f'bounds[{name}][1]', bound[1], lo, 1.0)
        except ConfigError as err:
            raise ControllerConfigError(str(err)) from None

    @property
    def extensions(self) -> tuple[str, ...]:
        """The settings beyond the paper's QP that are on (one-sided constraints, activation dynamics)."""
        on = (('unilateral_constraints', bool(self.unilateral_constraints)),
              ('activation_dynamics', self.activation_dynamics != 'none'))
        return tuple(name for name, is_on in on if is_on)
