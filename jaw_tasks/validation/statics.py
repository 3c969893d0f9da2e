"""Static balance of our JawDemo model at ArtiSynth's own recorded configurations (``incisorForce``).

With bilateral planar 40 deg TMJs and a symmetric load, the jaw has two degrees of freedom: a
hinge ``theta`` about the condyle axis and a slide ``s`` of both condyles along the plane; the
recorded incisor displacement gives both (:func:`hinge_and_slide`). The ramp load is slow (our
rotational time constant is about 0.08 s against a 5 s ramp), so at ArtiSynth's configuration at
time t our model's generalised static forces under the load applied at t should balance if the
two models are the same. :func:`static_residual` returns what is left, an opening moment (N m)
and a forward slide force (N), and each element's part (passive muscles, gravity, load). Muscle
forces are our Peck law with zero activation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import fsolve

from jaw_sim.model import JawModel, build_model, model_data
from jaw_tasks.io.artisynth_probes import read_probe_data
from jaw_tasks.validation.setups import JAW_DEMO, MILLINEWTON, MM, reference_dir

_EPS = 1e-7


@dataclass(frozen=True)
class StaticResidual:
    """Generalised forces (opening moment N m, forward slide force N) at one recorded configuration."""

    t_s: float
    theta_deg: float
    slide_mm: float
    load_N: float
    total: tuple[float, float]
    muscles: tuple[float, float]
    gravity: tuple[float, float]
    load: tuple[float, float]


def hinge_and_slide(displacement_mm: np.ndarray) -> tuple[float, float]:
    """(rotation deg, slide mm) of a symmetric opening that moves the incisor by ``displacement_mm`` (y, z).

    Rotation about the medio-lateral axis through the condyle points plus a slide of the condyles
    along the 40 deg plane of JawDemo's TMJs (the only motions its constraints allow a symmetric
    jaw), solved from the incisor displacement alone.
    """
    data = model_data()
    r0 = 1e3 * (np.asarray(data['landmarks']['lower_incisor']['pos_m']) -
                np.asarray(data['landmarks']['right_condyle_rtmj']['pos_m']))[1:]
    normal = np.asarray(data['constraints']['planar_TMJ_intact_JawDemo']['normal'])[1:]
    forward = np.array([normal[1], -normal[0]]) / np.linalg.norm(normal)  # along the plane, forward (-y) and down

    def residual(x: np.ndarray) -> np.ndarray:
        c, s = np.cos(x[0]), np.sin(x[0])
        return x[1] * forward + np.array([[c, -s], [s, c]]) @ r0 - r0 - displacement_mm

    angle, slide = fsolve(residual, [0.1, 1.0], xtol=1e-12)
    return float(np.degrees(angle)), float(slide)


def _pose(model: JawModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation of the jaw hinged by ``q[0]`` rad and slid by ``q[1]`` m."""
    data = model_data()
    condyle = np.asarray(data['landmarks']['right_condyle_rtmj']['pos_m'])
    normal = np.asarray(data['constraints']['planar_TMJ_intact_JawDemo']['normal'])
    forward = np.array([0.0, normal[2], -normal[1]]) / np.linalg.norm(normal)  # along the plane, forward and down
    c, s = np.cos(q[0]), np.sin(q[0])
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return rotation, condyle - rotation @ condyle + q[1] * forward


def _generalised(model: JawModel, q: np.ndarray, load_N: float) -> dict[str, np.ndarray]:
    def lengths(qq: np.ndarray) -> np.ndarray:
        rotation, t = _pose(model, qq)
        return np.linalg.norm(model.line_jaw_point_m @ rotation.T + t - model.line_fixed_point_m, axis=1)

    def point(qq: np.ndarray, p: np.ndarray) -> np.ndarray:
        rotation, t = _pose(model, qq)
        return rotation @ p + t

    law = model.muscle_law
    passive = law.max_force_N * law.passive_fraction * np.clip(
        (lengths(q) - law.opt_length_m) / (law.max_length_m - law.opt_length_m), 0.0, 1.0)
    incisor = model.body_points_m[model.point_index('lower_incisor')]
    out = {'muscles': np.zeros(2), 'gravity': np.zeros(2), 'load': np.zeros(2)}
    for k in range(2):
        dq = np.zeros(2)
        dq[k] = _EPS
        out['muscles'][k] = -passive @ ((lengths(q + dq) - lengths(q - dq)) / (2 * _EPS))
        com_rate = (point(q + dq, model.com_body_m) - point(q - dq, model.com_body_m)) / (2 * _EPS)
        out['gravity'][k] = model.mass_kg * model.gravity_m_s2 @ com_rate
        incisor_rate = (point(q + dq, incisor) - point(q - dq, incisor)) / (2 * _EPS)
        out['load'][k] = np.array([0.0, 0.0, -load_N]) @ incisor_rate
    return out


def residual_at(displacement_mm: np.ndarray, load_N: float, t_s: float = float('nan')) -> StaticResidual:
    """Our model's unbalanced static forces at a symmetric hinge-and-slide configuration.

    ``displacement_mm`` (x, y, z) is the incisor displacement that gives the configuration; the load
    is ``load_N`` downward at the incisor.
    """
    theta_deg, slide_mm = hinge_and_slide(np.asarray(displacement_mm)[1:])
    parts = _generalised(build_model(JAW_DEMO), np.array([np.radians(theta_deg), slide_mm * MM]), load_N)
    total = parts['muscles'] + parts['gravity'] + parts['load']

    def pair(v: np.ndarray) -> tuple[float, float]:
        return float(v[0]), float(v[1])
    return StaticResidual(t_s, theta_deg, slide_mm, load_N, pair(total), pair(parts['muscles']),
                          pair(parts['gravity']), pair(parts['load']))


def static_residual(t_s: float) -> StaticResidual:
    """Our model's unbalanced static forces at ArtiSynth's ``incisorForce`` configuration at ``t_s``."""
    folder = reference_dir() / 'incisorForce'
    load_N = float(-read_probe_data(folder / 'incForce.raw').at(t_s)[2] * MILLINEWTON)
    return residual_at(read_probe_data(folder / 'incDisp.raw').at(t_s), load_N, t_s)
