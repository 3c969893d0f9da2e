"""Compiled (numba) kernels of the step: forces with Jacobians, constraint rows, KKT solve.

The step runs at 1 kHz inside a control loop; the same work in vectorised numpy measured
~450 µs per step on the project machine, dominated by per-call overhead of small arrays, and
~15 µs compiled (``bench/bench_sim.py``). The maths is documented in :mod:`jaw_sim.evaluation`;
these functions take and return plain arrays. Returning an array to Python costs ~1 µs, so
:func:`prepare_step` packs its results into one.
"""
from __future__ import annotations

import math

import numpy as np

from jaw_sim.so3_kernels import cross_to, jit, mm_to, skew_to
from jaw_sim.spring_kernels import line_jacobians_to, scar_force_to


@jit
def _add_point_jacobians(K, D, rho, f, xp, xv, wx, work):
    """Add ``J^T (Xp J + Xv Kv) + [[0,0],[0,[f]x[rho]x]]`` to K and ``J^T Xv J`` to D.

    ``work`` is scratch space of shape (>= 6, 3, 3).
    """
    s, ws, y_rot, z_rot, tmp, fx = work[0], work[1], work[2], work[3], work[4], work[5]
    skew_to(rho, s)
    mm_to(wx, s, ws)
    mm_to(xp, s, y_rot)
    mm_to(xv, ws, tmp)
    mm_to(xv, s, z_rot)
    skew_to(f, fx)
    for i in range(3):
        for j in range(3):
            y_rot[i, j] = -(y_rot[i, j] + tmp[i, j])
            z_rot[i, j] = -z_rot[i, j]
    for i in range(3):
        for j in range(3):
            K[i, j] += xp[i, j]
            K[i, j + 3] += y_rot[i, j]
            D[i, j] += xv[i, j]
            D[i, j + 3] += z_rot[i, j]
            sxp = syr = sxv = szr = fs = 0.0
            for k in range(3):
                sxp += s[i, k] * xp[k, j]
                syr += s[i, k] * y_rot[k, j]
                sxv += s[i, k] * xv[k, j]
                szr += s[i, k] * z_rot[k, j]
                fs += fx[i, k] * s[k, j]
            K[i + 3, j] += sxp
            K[i + 3, j + 3] += syr + fs
            D[i + 3, j] += sxv
            D[i + 3, j + 3] += szr


@jit
def evaluate_forces(R, com, v, w, points_b, lines, scars, body, line_out, scar_force, wrench, inertia, K, D):
    """Passive wrench, line geometry and tensions, K = df_p/dx and D = df_p/du, into the outputs.

    ``points_b`` stacks, relative to the centre of mass in body coordinates, the jaw points of
    the muscle lines, the scar points, then the body-frame origin. ``lines`` rows are
    (fixed point (3), Fmax, lopt, lmax, tendon ratio, passive fraction, damping); ``scars`` rows
    (anchor (3), stiffness, damping, rest length, model; :mod:`jaw_sim.spring_kernels`); ``body`` is
    (inertia about the COM in body axes (9), translational and rotational frame damping, weight m g (3)).
    ``line_out`` rows receive (length, rate, Fmax FL, passive tension, e (3), rho x e (3)).
    """
    nl = lines.shape[0]
    ns = scars.shape[0]
    npts = points_b.shape[0]
    work = np.zeros((8, 3, 3))
    rho = np.zeros((npts, 3))
    vel = np.zeros((npts, 3))
    for k in range(npts):
        for i in range(3):
            rho[k, i] = R[i, 0] * points_b[k, 0] + R[i, 1] * points_b[k, 1] + R[i, 2] * points_b[k, 2]
        vel[k, 0] = v[0] + w[1] * rho[k, 2] - w[2] * rho[k, 1]
        vel[k, 1] = v[1] + w[2] * rho[k, 0] - w[0] * rho[k, 2]
        vel[k, 2] = v[2] + w[0] * rho[k, 1] - w[1] * rho[k, 0]
    inertia_b = body[:9].reshape(3, 3)
    frame_dt, frame_dr = body[9], body[10]
    mm_to(R, inertia_b, work[0])
    for i in range(3):
        for j in range(3):
            inertia[i, j] = work[0, i, 0] * R[j, 0] + work[0, i, 1] * R[j, 1] + work[0, i, 2] * R[j, 2]
    ang_mom = np.zeros(3)
    for i in range(3):
        ang_mom[i] = inertia[i, 0] * w[0] + inertia[i, 1] * w[1] + inertia[i, 2] * w[2]
    wx = np.zeros((3, 3))
    skew_to(w, wx)
    gyro = np.zeros(3)
    cross_to(w, ang_mom, gyro)
    for i in range(3):
        wrench[i] = body[11 + i]
        wrench[3 + i] = -frame_dr * w[i] - gyro[i]
    f = np.zeros(3)
    m = np.zeros(3)
    e = np.zeros(3)
    xp, xv = work[6], work[7]

    for i in range(nl):
        fmax, lopt, lmax = lines[i, 3], lines[i, 4], lines[i, 5]
        tendon, frac, damp = lines[i, 6], lines[i, 7], lines[i, 8]
        for j in range(3):
            e[j] = lines[i, j] - (com[j] + rho[i, j])
        li = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        for j in range(3):
            e[j] /= li
        ri = -(e[0] * vel[i, 0] + e[1] * vel[i, 1] + e[2] * vel[i, 2])
        fibre = (1.0 - tendon) * lopt
        n = (li - tendon * lopt) / fibre
        fl = 0.5 * (1.0 + math.cos(2.0 * math.pi * n)) if 0.5 < n < 1.5 else 0.0
        span = lmax - lopt
        ramp = (li - lopt) / span
        fp = min(max(ramp, 0.0), 1.0)
        dfp = 1.0 / span if 0.0 < ramp < 1.0 else 0.0
        tension = fmax * frac * fp + damp * ri
        for j in range(3):
            f[j] = tension * e[j]
        cross_to(rho[i], e, m)
        for j in range(3):
            wrench[j] += f[j]
            wrench[j + 3] += tension * m[j]
            line_out[i, 4 + j] = e[j]
            line_out[i, 7 + j] = m[j]
        line_out[i, 0], line_out[i, 1], line_out[i, 2], line_out[i, 3] = li, ri, fmax * fl, tension
        line_jacobians_to(e, li, ri, tension, fmax * frac * dfp, damp, vel[i], xp, xv)
        _add_point_jacobians(K, D, rho[i], f, xp, xv, wx, work)

    point = np.zeros(3)
    for j in range(ns):
        for a in range(3):
            point[a] = com[a] + rho[nl + j, a]
        scar_force_to(scars[j], point, vel[nl + j], f, xp, xv, e)
        for a in range(3):
            scar_force[j, a] = f[a]
            wrench[a] += f[a]
        cross_to(rho[nl + j], f, m)
        for a in range(3):
            wrench[3 + a] += m[a]
        _add_point_jacobians(K, D, rho[nl + j], f, xp, xv, wx, work)

    o = npts - 1
    for a in range(3):
        f[a] = -frame_dt * vel[o, a]
        wrench[a] += f[a]
    cross_to(rho[o], f, m)
    for a in range(3):
        wrench[3 + a] += m[a]
    xp[:, :] = 0.0
    xv[:, :] = 0.0
    for a in range(3):
        xv[a, a] = -frame_dt
    _add_point_jacobians(K, D, rho[o], f, xp, xv, wx, work)
    lx, wi, gyro = work[0], work[1], work[2]
    skew_to(ang_mom, lx)
    mm_to(wx, inertia, wi)
    mm_to(wi, wx, gyro)
    for i in range(3):
        for j in range(3):
            wl = wx[i, 0] * lx[0, j] + wx[i, 1] * lx[1, j] + wx[i, 2] * lx[2, j]
            K[i + 3, j + 3] += wl - gyro[i, j]
            D[i + 3, j + 3] += lx[i, j] - wi[i, j] - (frame_dr if i == j else 0.0)


@jit
def evaluate_constraints(R, com, w, h, points_b, segs, seg_offset, G, g, violation, segments):
    """Rows ``G``, right-hand side ``g``, violation and active segment of each constraint, into the outputs.

    ``segs`` rows are (segment start (3), segment step (3), normal (3)); constraint ``c`` owns
    rows ``seg_offset[c]:seg_offset[c + 1]``.
    """
    rho = np.zeros(3)
    p = np.zeros(3)
    m = np.zeros(3)
    wr = np.zeros(3)
    centripetal = np.zeros(3)
    for c in range(points_b.shape[0]):
        for i in range(3):
            rho[i] = R[i, 0] * points_b[c, 0] + R[i, 1] * points_b[c, 1] + R[i, 2] * points_b[c, 2]
            p[i] = com[i] + rho[i]
        first, last = seg_offset[c], seg_offset[c + 1]
        best, best_dist = first, np.inf
        for k in range(first, last):
            # Extruded along x: only the sagittal (y, z) distance to the segment counts.
            dy, dz = p[1] - segs[k, 1], p[2] - segs[k, 2]
            sy, sz = segs[k, 4], segs[k, 5]
            t = (dy * sy + dz * sz) / (sy * sy + sz * sz)
            if k > first:
                t = max(t, 0.0)
            if k < last - 1:
                t = min(t, 1.0)
            gy, gz = dy - t * sy, dz - t * sz
            dist = gy * gy + gz * gz
            if dist < best_dist:
                best, best_dist = k, dist
        n = segs[best, 6:9]
        violation[c] = n[0] * (p[0] - segs[best, 0]) + n[1] * (p[1] - segs[best, 1]) + n[2] * (p[2] - segs[best, 2])
        cross_to(rho, n, m)
        for j in range(3):
            G[c, j] = n[j]
            G[c, j + 3] = m[j]
        cross_to(w, rho, wr)
        cross_to(w, wr, centripetal)
        g[c] = -violation[c] / h - 0.5 * h * (n[0] * centripetal[0] + n[1] * centripetal[1] + n[2] * centripetal[2])
        segments[c] = best - first


@jit
def prepare_step(R, com, v, w, h, mass, points_b, lines, scars, body, cons_b, segs, seg_offset,
                 landmarks_b, activation_map, offsets):
    """Everything one step needs at a state, packed in one array (layout: ``offsets``).

    Blocks, in order: line outputs (nl, 10), total scar force (3), passive wrench (6), world
    inertia (3, 3), K (6, 6), D (6, 6), M^ (6, 6), free right-hand side (6), G (nc, 6), g (nc),
    violation (nc), active segment (nc), landmark world positions (nlm, 3), A = active wrench per
    unit activation (6, na) = line wrenches x Fmax FL x activation map. One returned array
    because boxing each returned array costs ~1 µs.
    """
    nl, ns, nc, nlm = lines.shape[0], scars.shape[0], cons_b.shape[0], landmarks_b.shape[0]
    out = np.zeros(offsets[-1])
    line_out = out[offsets[0]:offsets[1]].reshape(nl, 10)
    scar_force = np.zeros((ns, 3))
    wrench = out[offsets[2]:offsets[3]]
    inertia = out[offsets[3]:offsets[4]].reshape(3, 3)
    K = out[offsets[4]:offsets[5]].reshape(6, 6)
    D = out[offsets[5]:offsets[6]].reshape(6, 6)
    M_hat = out[offsets[6]:offsets[7]].reshape(6, 6)
    rhs = out[offsets[7]:offsets[8]]
    evaluate_forces(R, com, v, w, points_b, lines, scars, body, line_out, scar_force, wrench, inertia, K, D)
    scar_total = out[offsets[1]:offsets[2]]
    for j in range(ns):
        for i in range(3):
            scar_total[i] += scar_force[j, i]
    u = np.zeros(6)
    u[:3] = v
    u[3:] = w
    for i in range(6):
        acc = 0.0
        for j in range(6):
            mij = 0.0
            if i == j and i < 3:
                mij = mass
            elif i >= 3 and j >= 3:
                mij = inertia[i - 3, j - 3]
            M_hat[i, j] = mij - h * D[i, j] - h * h * K[i, j]
            acc += (mij - h * D[i, j]) * u[j]
        rhs[i] = acc + h * wrench[i]
    evaluate_constraints(R, com, w, h, cons_b, segs, seg_offset, out[offsets[8]:offsets[9]].reshape(nc, 6),
                         out[offsets[9]:offsets[10]], out[offsets[10]:offsets[11]], out[offsets[11]:offsets[12]])
    lm = out[offsets[12]:offsets[13]].reshape(nlm, 3)
    for k in range(nlm):
        for i in range(3):
            lm[k, i] = com[i] + R[i, 0] * landmarks_b[k, 0] + R[i, 1] * landmarks_b[k, 1] + R[i, 2] * landmarks_b[k, 2]
    na = activation_map.shape[1]
    A = out[offsets[13]:offsets[14]].reshape(6, na)
    for i in range(nl):
        for j in range(na):
            weight = activation_map[i, j] * line_out[i, 2]
            if weight != 0.0:
                for r in range(6):
                    A[r, j] += weight * line_out[i, 4 + r]
    return out


@jit
def integrate(R, com, u, h):
    """Pose update on SE(3): ``c + h v`` and ``exp(h [w]x) R`` (Rodrigues), packed as (R (9), c (3))."""
    out = np.zeros(12)
    phi = h * u[3:]
    theta2 = phi @ phi
    k = np.zeros((3, 3))
    skew_to(phi, k)
    k2 = k @ k
    if theta2 < 1e-16:
        a, b = 1.0, 0.5
    else:
        theta = math.sqrt(theta2)
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / theta2
    rot = np.eye(3) + a * k + b * k2
    out[:9] = (rot @ R).ravel()
    out[9:] = com + h * u[:3]
    return out


@jit
def solve_kkt(M_hat, G, rhs_free, g, impulses, free, active):
    """Solve ``[[M^, -G^T], [G, 0]] [u; lam] = [rhs_free free + impulses; g free]`` (k columns).

    Only the rows of ``G`` and ``g`` flagged in ``active`` take part.
    """
    G = G[active]
    g = g[active]
    nc = G.shape[0]
    n = 6 + nc
    k = impulses.shape[1]
    kkt = np.zeros((n, n))
    kkt[:6, :6] = M_hat
    kkt[:6, 6:] = -G.T
    kkt[6:, :6] = G
    rhs = np.zeros((n, k))
    for j in range(k):
        rhs[:6, j] = impulses[:, j] + free[j] * rhs_free
        rhs[6:, j] = free[j] * g
    return np.linalg.solve(kkt, rhs)


@jit
def solve_kkt_split(M_hat, G, rhs_free, g, impulses, free, active):
    """:func:`solve_kkt`, split into the velocities (6, k) and the impulses of every constraint (nc, k).

    The velocities are a view of the solution; the impulses are a new C-ordered array, zero for
    the inactive constraints.
    """
    solution = solve_kkt(M_hat, G, rhs_free, g, impulses, free, active)
    lam = np.zeros((active.shape[0], solution.shape[1]))
    row = 6
    for c in range(active.shape[0]):
        if active[c]:
            lam[c] = solution[row]
            row += 1
    return solution[:6], lam


@jit
def linear_response(M_hat, G, rhs_free, g, A, h, active):
    """:func:`solve_kkt_split` for the free term (column 0) and each unit activation (impulse ``h A``)."""
    k = A.shape[1] + 1
    impulses = np.zeros((6, k))
    impulses[:, 1:] = h * A
    free = np.zeros(k)
    free[0] = 1.0
    return solve_kkt_split(M_hat, G, rhs_free, g, impulses, free, active)


@jit
def all_within(a, lo, hi):
    """True iff ``lo <= a[i] <= hi`` for every entry (NaN is not)."""
    for x in a:
        if not (x >= lo and x <= hi):
            return False
    return True
