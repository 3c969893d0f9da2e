"""Grid postures for bite-force maps: incisor opening x lateral deviation, condyle on its joint.

The bilateral joint (TMJ surface and posterior wall, both through the right condyle point) leaves
the jaw 4 degrees of freedom: 3 rotations and a medio-lateral slide of the condyle. Fixing the
incisor's opening and deviation takes 2; the other 2 are chosen as in the data's postures
(``postures.json``): the condyle does not slide (it stays at its IP point, on both surfaces), and
the jaw only rotates about the two axes the data use through that point,

* the hinge axis (world x): opening by ``theta`` such that the incisor moves ``opening_mm`` (chord),
  as the data's OPEN/CLOSE;
* the bite-plane normal: deviation toward the patient's left by ``phi`` such that the incisor of the
  closed jaw moves ``deviation_mm`` (chord), as the data's DEV10/DEV15,

applied in that order, ``R = R_dev(phi) R_hinge(theta)`` about the condyle point. So
``grid_posture(0, 10)`` is the data's DEV10 and ``grid_posture(0, 15)`` its DEV15. Rotating about the
bite-plane normal keeps the molar's height above the bite plane, so the bolus a clench at an opened
posture bites on (:func:`bolus_offset_m`) depends on the opening only.
"""
from __future__ import annotations

import math

import numpy as np

from jaw_sim.config import check_range
from jaw_sim.model import model_data
from jaw_sim.rotations import exp_so3
from jaw_tasks.core.postures import Posture

#: Allowed incisor opening (chord of the hinge), mm; 25 mm is beyond the data's 20 mm OPEN.
OPENING_RANGE_MM = (0.0, 25.0)
#: Allowed lateral deviation (chord of the rotation, + = left, the resected side), mm.
DEVIATION_RANGE_MM = (-20.0, 20.0)


def _point(name: str) -> np.ndarray:
    return np.asarray(model_data()['landmarks'][name]['pos_m'], dtype=float)


def _bite_normal() -> np.ndarray:
    n = np.asarray(model_data()['constraints']['RBITE']['normal'], dtype=float)
    return n / np.linalg.norm(n)


def _chord_angle(point_m: np.ndarray, pivot_m: np.ndarray, axis: np.ndarray, chord_m: float) -> float:
    """Rotation angle about ``axis`` through ``pivot_m`` that moves ``point_m`` by ``chord_m``."""
    arm = point_m - pivot_m
    radius = float(np.linalg.norm(arm - (arm @ axis) * axis))
    return 2.0 * math.asin(chord_m / (2.0 * radius))


def grid_posture(opening_mm: float, deviation_mm: float) -> Posture:
    """The jaw posture with the incisor opened by ``opening_mm`` and deviated by ``deviation_mm`` (see above).

    Raises
    ------
    ConfigError
        A value outside :data:`OPENING_RANGE_MM` or :data:`DEVIATION_RANGE_MM`.
    """
    check_range('opening_mm', opening_mm, *OPENING_RANGE_MM)
    check_range('deviation_mm', deviation_mm, *DEVIATION_RANGE_MM)
    condyle, incisor = _point('right_condyle_rtmj'), _point('lower_incisor')
    x_axis = np.array([1.0, 0.0, 0.0])
    dev_axis = -_bite_normal()  # positive rotation about -n moves the incisor to the left (+x)
    theta = _chord_angle(incisor, condyle, x_axis, 1e-3 * opening_mm)
    phi = math.copysign(_chord_angle(incisor, condyle, dev_axis, 1e-3 * abs(deviation_mm)), deviation_mm)
    R = exp_so3(phi * dev_axis) @ exp_so3(theta * x_axis)
    name = f'GRID_O{opening_mm:g}_D{deviation_mm:g}'
    return Posture(name, R, condyle - R @ condyle)


def bolus_offset_m(opening_mm: float, deviation_mm: float) -> float:
    """Distance the right molar moved along the bite-plane normal (down) in the grid posture, m."""
    pose = grid_posture(opening_mm, deviation_mm)
    molar = _point('right_first_molar_rbite')
    return max(0.0, float(_bite_normal() @ (pose.point_m(molar) - molar)))
