"""Compiled (numba) kernels of the line forces: a tension along a line, and the scar springs.

A force ``f = T e`` at a jaw point P along the unit vector ``e = (F - P) / l`` to a fixed point F,
with tension ``T(l, dl/dt) = T_el(l) + c dl/dt`` and ``dl/dt = -e . vP``, has the point Jacobians::

    Xp = df/dP  = -(dT_el/dl) e e^T + (c / l) e (vP - (e . vP) e)^T - (T / l) (I - e e^T)
    Xv = df/dvP = -c e e^T

(:func:`line_jacobians_to`; the muscles and the axial scar both use it). The scar springs
(:func:`scar_force_to`), a row ``(anchor (3), stiffness k, damping c, rest length L0, model)`` each:

* model 0, zero-rest-length spring with isotropic damping: ``f = k (anchor - P) - c vP``,
  ``Xp = -k I``, ``Xv = -c I`` (the recommended and the repository's springs);
* model 1, axial spring with a rest length, damped along its line (a Kelvin-Voigt band):
  ``f = [k (l - L0) + c dl/dt] e`` with ``l = |anchor - P|``; its elastic stiffness is
  ``Xp = -k [(1 - L0 / l) (I - e e^T) + e e^T]``. ``L0 = 0`` gives the zero-rest-length spring's
  elastic force (to rounding), and its damping only along the line. Undefined at ``l = 0``: below
  :data:`AXIAL_MIN_LENGTH_M` the force is NaN and the step fails (reported); the model keeps
  ``l >= 1 mm`` at IP.

numba's on-disk cache does not notice a change here in the kernels that call these
(:mod:`jaw_sim.kernels`, the fused steps): change their files too, or clear ``__pycache__``.
"""
from __future__ import annotations

import math

from jaw_sim.so3_kernels import jit_inline

#: ``model`` column of a scar row: zero-rest-length spring, isotropic damping.
SCAR_ZERO_REST_LENGTH = 0.0
#: ``model`` column of a scar row: axial spring with a rest length, damped along its line.
SCAR_AXIAL = 1.0
#: Below this length, m, the axial spring's line has no direction (rounding of world coordinates ~1e-17 m).
AXIAL_MIN_LENGTH_M = 1e-9


@jit_inline
def line_jacobians_to(e, length, rate, tension, stiffness, damping, vel, xp, xv):  # type: ignore[no-untyped-def]
    """``Xp = df/dP`` and ``Xv = df/dvP`` of ``f = T e`` (see the module docstring), into ``xp``, ``xv``.

    ``e`` is the unit vector from the point to the fixed end, ``length`` the distance (m),
    ``rate = dl/dt`` (m/s), ``tension`` T (N), ``stiffness = dT_el/dl`` (N/m), ``damping`` c
    (N s/m), ``vel`` the point's velocity (m/s).
    """
    # (v^T perp)_k = v_k - (v.e) e_k = v_k + rate e_k
    for a in range(3):
        for b in range(3):
            eab = e[a] * e[b]
            perp = (1.0 if a == b else 0.0) - eab
            xp[a, b] = -stiffness * eab + (damping / length) * e[a] * (vel[b] + rate * e[b]) - (tension / length) * perp
            xv[a, b] = -damping * eab


@jit_inline
def scar_force_to(scar, point, vel, f, xp, xv, e):  # type: ignore[no-untyped-def]
    """Force of one scar spring (row ``scar``) on its jaw point ``point`` moving at ``vel``, into ``f``.

    Its Jacobians go into ``xp`` (df/dP) and ``xv`` (df/dvP); ``e`` (3,) is scratch space.
    World frame, SI units; the row layout and the models are in the module docstring.
    """
    k, c, rest = scar[3], scar[4], scar[5]
    if scar[6] == SCAR_AXIAL:
        for a in range(3):
            e[a] = scar[a] - point[a]
        length = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        if length < AXIAL_MIN_LENGTH_M:  # no direction: a non-finite force fails the step, never a guess
            length = math.nan
        scale = k * (1.0 - rest / length)  # k (l - L0) / l, exactly k when L0 = 0
        for a in range(3):
            f[a] = scale * e[a]
            e[a] /= length
        rate = -(e[0] * vel[0] + e[1] * vel[1] + e[2] * vel[2])
        for a in range(3):
            f[a] += c * rate * e[a]
        line_jacobians_to(e, length, rate, k * (length - rest) + c * rate, k, c, vel, xp, xv)
        return
    for a in range(3):
        f[a] = k * (scar[a] - point[a]) - c * vel[a]
        for b in range(3):
            xp[a, b] = -k if a == b else 0.0
            xv[a, b] = -c if a == b else 0.0
