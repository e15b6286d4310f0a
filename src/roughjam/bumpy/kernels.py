"""Compiled kernels of bumpy disks: disk placement, pair energy, body forces and torques,
the pair list over all disks, FIRE 2.0 on the bodies and the contact table.

The disks are stored body by body, ``m`` = 1 + n_asperities of them per body: disk
d = i m + k of body i is its core (k = 0, at the centre) or its asperity k at the offset
``base[d]`` in the body's frame (c R_i (cos, sin)(2 pi (k - 1) / n)).  The body's
coordinates are (x_i, y_i, u_i); FIRE moves (x_i, y_i, s_i = R_i u_i) under the generalised
force (F_x, F_y, tau_i / R_i), as ``fire.fire_loop`` moves the rough disks.

A pair (a, b) of disks of two bodies i, j with overlap delta = r_a + r_b - |d|, d the
minimum image of x_b - x_a, has v = delta^2 / 2 and pushes b by delta d / |d|; the body
gets the force and the torque (x_b - x_j) x F about its centre.
"""
from __future__ import annotations

import math

import numba as nb

from ..neighbours import _fill_pairs, displacement_limit, max_displacement2, wrap
from ..result import BELOW_FLOOR, CONVERGED, LIST_FULL, MAX_ITER, NOT_FINITE

# FIRE's state and constants, as arrays (float64)
(ST_DT, ST_ALPHA, ST_NPOS, ST_IT, ST_NPAIRS, ST_V, ST_RES, ST_SCALE) = range(8)
(C_TOL, C_MAX_ITER, C_DT_MAX, C_DT_MIN, C_N_DELAY, C_F_INC, C_F_DEC, C_ALPHA, C_F_ALPHA,
 C_INV_INERTIA, C_FLOOR, C_SKIN, C_CORES) = range(13)


@nb.njit(cache=True)
def place(pos, u, m, base, doff, dpos):
    """Rotate every body's offsets by u_i into ``doff`` and set the disks' centres
    ``dpos`` = x_i + offset (one cos and sin per body)."""
    for i in range(pos.shape[0]):
        cu, su = math.cos(u[i]), math.sin(u[i])
        for d in range(i * m, (i + 1) * m):
            ox = cu * base[d, 0] - su * base[d, 1]
            oy = su * base[d, 0] + cu * base[d, 1]
            doff[d, 0], doff[d, 1] = ox, oy
            dpos[d, 0], dpos[d, 1] = pos[i, 0] + ox, pos[i, 1] + oy


@nb.njit(cache=True)
def energy_forces(inv_rad, L, dpos, doff, drad, m, pairs, npairs, cores_only, force):
    """V = sum over the listed pairs of delta^2 / 2 (delta > 0), and ``force`` = (F_x, F_y,
    tau / R) of every body.  ``cores_only``: the asperities are left out (the bodies as
    plain disks)."""
    force[:, :] = 0.0
    V = 0.0
    for p in range(npairs):
        a, b = pairs[p, 0], pairs[p, 1]
        if cores_only and (a % m != 0 or b % m != 0):
            continue
        dx = dpos[b, 0] - dpos[a, 0]
        dy = dpos[b, 1] - dpos[a, 1]
        dx -= L * round(dx / L)
        dy -= L * round(dy / L)
        s = drad[a] + drad[b]
        r2 = dx * dx + dy * dy
        if r2 >= s * s:
            continue
        r = math.sqrt(r2)
        delta = s - r
        V += 0.5 * delta * delta
        g = delta / r
        fx, fy = g * dx, g * dy
        i, j = a // m, b // m
        force[j, 0] += fx
        force[j, 1] += fy
        force[i, 0] -= fx
        force[i, 1] -= fy
        force[j, 2] += (doff[b, 0] * fy - doff[b, 1] * fx) * inv_rad[j]
        force[i, 2] -= (doff[a, 0] * fy - doff[a, 1] * fx) * inv_rad[i]
    return V


@nb.njit(cache=True)
def build(dpos, drad, L, skin, m, pairs, ref, scratch):
    """Fill ``pairs`` with the disk pairs of different bodies closer than r_a + r_b + skin
    (the engine's cell lists over all disks, ``neighbours``); ``ref`` = the disks' centres.
    Returns the count (beyond len(pairs): the list is full, enlarge it)."""
    scratch[:, :] = dpos
    wrap(scratch, L)
    count = _fill_pairs(scratch, drad, L, 1.0, skin, pairs)
    if count > pairs.shape[0]:
        return count
    ref[:, :] = dpos
    k = 0
    for p in range(count):
        a, b = pairs[p, 0], pairs[p, 1]
        if a // m != b // m:
            if a > b:
                a, b = b, a
            pairs[k, 0], pairs[k, 1] = a, b
            k += 1
    return k


@nb.njit(cache=True)
def residual_power(force, vel, inv_inertia):
    """max_i |F_i|^2 + (tau_i / R_i)^2, |F|^2, F.v, |v|^2, a.v, |a|^2 and K
    (``fire._residual_power`` of the bodies)."""
    res = ff = P = vv = av = aa = vs2 = 0.0
    for i in range(force.shape[0]):
        fx, fy, ft = force[i, 0], force[i, 1], force[i, 2]
        vx, vy, vt = vel[i, 0], vel[i, 1], vel[i, 2]
        f2 = fx * fx + fy * fy + ft * ft
        res = max(res, f2)
        ff += f2
        P += fx * vx + fy * vy + ft * vt
        vv += vx * vx + vy * vy + vt * vt
        vs2 += vt * vt
        av += fx * vx + fy * vy + ft * inv_inertia * vt
        aa += fx * fx + fy * fy + (ft * inv_inertia) ** 2
    return res, ff, P, vv, av, aa, 0.5 * (vv + (1.0 / inv_inertia - 1.0) * vs2)


@nb.njit(cache=True)
def fire_loop(pos, u, inv_rad, L, m, base, doff, dpos, drad, pairs, ref, scratch, vel, force,
              st, c):
    """FIRE 2.0 on the bodies (``fire.fire_loop``'s algorithm: semi-implicit Euler, the
    half step back uphill, the same parameters and stopping rule) until max_i |F_i|^2 +
    (tau_i / R_i)^2 < tol, the cap, V + K < floor or a full pair list.  The list is rebuilt
    whenever a disk has moved beyond ``neighbours.displacement_limit`` since its build.
    ``st`` (ST_*) is where the loop starts and is left where it stopped; returns the status."""
    tol, max_iter, dt_max, dt_min = c[C_TOL], c[C_MAX_ITER], c[C_DT_MAX], c[C_DT_MIN]
    n_delay, f_inc, f_dec, a0, f_alpha = c[C_N_DELAY], c[C_F_INC], c[C_F_DEC], c[C_ALPHA], \
        c[C_F_ALPHA]
    inv_inertia, floor, skin, cores = c[C_INV_INERTIA], c[C_FLOOR], c[C_SKIN], c[C_CORES] != 0
    dt, alpha, n_pos, it = st[ST_DT], st[ST_ALPHA], st[ST_NPOS], st[ST_IT]
    npairs, scale = int(st[ST_NPAIRS]), st[ST_SCALE]
    N = pos.shape[0]
    status = CONVERGED
    place(pos, u, m, base, doff, dpos)
    limit = displacement_limit(drad, 1.0, skin, scale)
    if limit <= 0.0 or max_displacement2(dpos, ref, scale) > limit * limit:
        npairs = build(dpos, drad, L, skin, m, pairs, ref, scratch)
        scale, limit = 1.0, 0.5 * skin
        if npairs > pairs.shape[0]:
            status = LIST_FULL
    limit2 = limit * limit
    V = math.inf
    res, ff, P, vv, av, aa, K = residual_power(force, vel, inv_inertia)
    if status == CONVERGED:
        V = energy_forces(inv_rad, L, dpos, doff, drad, m, pairs, npairs, cores, force)
        res, ff, P, vv, av, aa, K = residual_power(force, vel, inv_inertia)
    while status == CONVERGED:
        if not (math.isfinite(V) and math.isfinite(res) and math.isfinite(ff)):
            status = NOT_FINITE
            break
        if res < tol:
            break
        if V + K < floor:
            status = BELOW_FLOOR
            break
        if it >= max_iter:
            status = MAX_ITER
            break
        if P > 0.0:
            n_pos += 1
            if n_pos > n_delay:
                dt = min(dt * f_inc, dt_max)
                alpha *= f_alpha
        else:
            n_pos = 0
            dt = max(dt * f_dec, dt_min)
            alpha = a0
            for i in range(N):
                pos[i, 0] -= 0.5 * dt * vel[i, 0]
                pos[i, 1] -= 0.5 * dt * vel[i, 1]
                u[i] -= 0.5 * dt * vel[i, 2] * inv_rad[i]
                vel[i, 0] = vel[i, 1] = vel[i, 2] = 0.0
            vv, av = 0.0, 0.0
        kicked2 = vv + 2.0 * dt * av + dt * dt * aa
        mix = alpha * math.sqrt(max(kicked2, 0.0) / ff) if ff > 0.0 else 0.0
        keep = 1.0 - alpha
        cx = keep * dt + mix
        cu = keep * dt * inv_inertia + mix
        for i in range(N):
            vx = keep * vel[i, 0] + cx * force[i, 0]
            vy = keep * vel[i, 1] + cx * force[i, 1]
            vt = keep * vel[i, 2] + cu * force[i, 2]
            vel[i, 0], vel[i, 1], vel[i, 2] = vx, vy, vt
            pos[i, 0] += dt * vx
            pos[i, 1] += dt * vy
            u[i] += dt * vt * inv_rad[i]
        it += 1
        place(pos, u, m, base, doff, dpos)
        if max_displacement2(dpos, ref, scale) > limit2:
            npairs = build(dpos, drad, L, skin, m, pairs, ref, scratch)
            scale, limit2 = 1.0, 0.25 * skin * skin
            if npairs > pairs.shape[0]:
                status = LIST_FULL
                break
        V = energy_forces(inv_rad, L, dpos, doff, drad, m, pairs, npairs, cores, force)
        res, ff, P, vv, av, aa, K = residual_power(force, vel, inv_inertia)
    st[ST_DT], st[ST_ALPHA], st[ST_NPOS], st[ST_IT] = dt, alpha, n_pos, it
    st[ST_NPAIRS], st[ST_V], st[ST_RES], st[ST_SCALE] = npairs, V, res, scale
    return status


@nb.njit(cache=True)
def contact_table(pos, L, dpos, drad, m, pairs, npairs, out):
    """The touching pairs of disks (delta > 0): rows (i, j, k_i, k_j, delta, f_n, f_t, x, y)
    of ``out``, bodies i, j and their disks k (0: the core), the force on j resolved along
    the unit vector n from x_i to x_j (minimum image) and t = (-n_y, n_x), and the contact
    point, on the segment of the disks' centres at r_a - delta / 2 from a's.  Returns the count."""
    k = 0
    for p in range(npairs):
        a, b = pairs[p, 0], pairs[p, 1]
        dx = dpos[b, 0] - dpos[a, 0]
        dy = dpos[b, 1] - dpos[a, 1]
        dx -= L * round(dx / L)
        dy -= L * round(dy / L)
        s = drad[a] + drad[b]
        r2 = dx * dx + dy * dy
        if r2 >= s * s:
            continue
        r = math.sqrt(r2)
        delta = s - r
        fx, fy = delta * dx / r, delta * dy / r
        i, j = a // m, b // m
        X = pos[j, 0] - pos[i, 0]
        Y = pos[j, 1] - pos[i, 1]
        X -= L * round(X / L)
        Y -= L * round(Y / L)
        R = math.sqrt(X * X + Y * Y)
        nx, ny = X / R, Y / R
        w = (drad[a] - 0.5 * delta) / r
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = i, j, a % m, b % m
        out[k, 4] = delta
        out[k, 5] = fx * nx + fy * ny
        out[k, 6] = -fx * ny + fy * nx
        out[k, 7] = dpos[a, 0] + w * dx
        out[k, 8] = dpos[a, 1] + w * dy
        k += 1
    return k
