"""The ArtiSynth demos' set-ups of the intact jaw, as :class:`~jaw_sim.model.ModelConfig`, and a forward runner.

Read from ``JawModel.java``, ``JawDemo.java`` and ``JawLarynxDemo.java`` (artisynth_models,
``src/artisynth/models/dynjaw``; facts only, no code):

* **JawDemo** (``incisorForce``, ``stiffness``, ``stability``, ``inverse``): fixed larynx and
  hyoid; planar bilateral TMJs at 40 deg; one-sided posterior walls, bite planes (both molars)
  and lateral walls, lateral-wall offset set to 0; medial walls disabled; jaw frame damping
  10 N s/m and 100 kg mm^2/s = 1e-4 N m s/rad; muscle damping 0; backward Euler, 1 ms.
* **JawLarynxDemo** (``hingeopenchew``, ``leftchew``): curvilinear one-sided TMJs (the eminence
  curve, 20 segments); the same one-sided walls and bite planes, lateral-wall offset 0 (its
  ``build`` is ``JawDemo.build``, which sets it after ``loadModel``; ``JawModel``'s own default is
  0.1 mm: measured, 0.1 mm changes the runs by <= 0.01 mm, but the jaw then rests 0.1 mm off the
  midline, ArtiSynth's 0.01 mm); jaw damping 20 N s/m and 2e-4 N m s/rad; muscle damping 1 N s/m;
  symplectic Euler, 0.1 ms; **dynamic hyoid and larynx**, which our model cannot represent
  (the hyoid is fixed here; the report measures what that costs where it can).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from jaw_sim.loads import PointLoad
from jaw_sim.model import JawModel, ModelConfig
from jaw_sim.simulator import Simulator

Array = NDArray[np.float64]

#: Compliance of the contact rows, 1/kg: makes redundant contacts at IP solvable (jaw_sim.contact).
CONTACT_COMPLIANCE_PER_KG = 1e-6

JAW_DEMO = ModelConfig(
    variant='intact', tmj_surface='planar', joint='bilateral', posterior_wall='unilateral',
    bite_planes=('RBITE', 'LBITE'), bite_planes_unilateral=True, lateral_walls=('RLTRL', 'LLTRL'),
    lateral_wall_clearance_m=0.0, frame_damping_Ns_per_m=10.0, frame_damping_Nms_per_rad=1e-4,
    muscle_damping_Ns_per_m=0.0, contact_compliance_per_kg=CONTACT_COMPLIANCE_PER_KG)

JAW_LARYNX_DEMO = ModelConfig(
    variant='intact', tmj_surface='curvilinear', joint='unilateral', posterior_wall='unilateral',
    bite_planes=('RBITE', 'LBITE'), bite_planes_unilateral=True, lateral_walls=('RLTRL', 'LLTRL'),
    lateral_wall_clearance_m=0.0, frame_damping_Ns_per_m=20.0, frame_damping_Nms_per_rad=2e-4,
    muscle_damping_Ns_per_m=1.0, contact_compliance_per_kg=CONTACT_COMPLIANCE_PER_KG)

#: Unit conversions at the edge: ArtiSynth files are in mm and mN (kg mm / s^2).
MM = 1e-3
MILLINEWTON = 1e-3


def reference_dir() -> Path:
    """The installed copy of ArtiSynth's reference runs (``jaw_sim/data/reference``)."""
    return Path(str(resources.files('jaw_sim').joinpath('data/reference')))


def with_changes(config: ModelConfig, **changes: object) -> ModelConfig:
    """``config`` with some fields replaced (for the explanation experiments)."""
    return replace(config, **changes)  # type: ignore[arg-type]


@dataclass(frozen=True)
class ForwardRun:
    """What a forward run recorded at each step start: time and world positions of body points."""

    t_s: Array
    points_m: Array  # (n_steps, n_points, 3)
    tensions_N: Array  # (n_steps, n_lines)
    constraint_force_N: Array  # (n_steps, n_constraints)
    constraint_names: tuple[str, ...] = ()


def run_forward(model: JawModel, duration_s: float, h_s: float, body_points_m: Array,
                activations: Callable[[float], Array] | None = None,
                loads: Callable[[float], Sequence[PointLoad]] | None = None,
                progress: Callable[[float], None] | None = None,
                line_fixed_points: Callable[[float], Array] | None = None,
                stepper: type[Simulator] = Simulator) -> ForwardRun:
    """Simulate from rest at IP for ``duration_s`` and record ``body_points_m`` (body coordinates).

    ``activations(t)``, ``loads(t)`` and ``line_fixed_points(t)`` (prescribed far ends of the muscle
    lines, e.g. a recorded hyoid path) are evaluated at each step's end time ``t + h`` (ArtiSynth
    applies its input probes at the end time of the step they drive). ``progress(fraction)`` is
    called every 1000 steps. ``stepper`` is the simulator class (e.g.
    :class:`jaw_sim.backward_euler.BackwardEulerSimulator`, ArtiSynth's ``BackwardEuler``).
    """
    sim = stepper(model, h_s)
    n = round(duration_s / h_s)
    zero = np.zeros(model.n_activations)
    t = np.empty(n)
    points = np.empty((n, len(body_points_m), 3))
    tensions = np.empty((n, len(model.line_names)))
    forces = np.empty((n, len(model.constraints)))
    for k in range(n):
        t_end = (k + 1) * h_s
        if line_fixed_points is not None:
            sim.set_line_fixed_points(line_fixed_points(t_end))
        rec = sim.step(zero if activations is None else activations(t_end), () if loads is None else loads(t_end))
        t[k] = rec.t_s
        points[k] = rec.p_m + body_points_m @ rec.R.T
        tensions[k] = rec.muscle_tension_N
        forces[k] = rec.constraint_force_N
        if progress is not None and k % 1000 == 999:
            progress((k + 1) / n)
    return ForwardRun(t, points, tensions, forces, model.constraint_names)


def on_times(run_t_s: Array, values: Array, t_s: Array) -> Array:
    """Columns of ``values`` (n, k) sampled at ``run_t_s`` interpolated linearly to ``t_s``."""
    return np.column_stack([np.interp(t_s, run_t_s, values[:, j]) for j in range(values.shape[1])])
