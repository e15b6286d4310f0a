"""The Coulomb model's contact law, compiled: the forces, torques and springs of the pair list.

Per listed pair k (``neighbours``' pair table: image m_k and R_i + R_j), with
d = x_j - x_i - m_k L, r = |d|, n = d / r, t = (-n_y, n_x) and delta = R_i + R_j - r > 0:
f_n = delta, f_t = -k_t xi[k], the force f_n n + f_t t on j (minus that on i) and the
torques -R_i f_t, -R_j f_t; xi[k] advances by dt v_t and is clipped to |k_t xi| <= mu delta.
"""
from __future__ import annotations

import math

import numba as nb

from ..kernels import pair
from ..neighbours import M_X, M_Y, R_SUM


@nb.njit(cache=True)
def contact_forces(pos, vel, rad, L, pairs, table, npairs, xi, k_t, mu, dt, force):
    """Advance and clip xi by dt v_t, then fill ``force`` (N x 3: F_x, F_y, tau); (V_n, V_t).

    Per listed pair k: if delta = R - r <= 0, xi[k] = 0 and no force; else
    xi[k] <- clip(xi[k] + dt v_t, |xi| <= mu delta / k_t), v_t from ``vel`` (N x 3: v_x,
    v_y, omega, the velocities of the middle of the step) along t at the middle of the
    step; the pair adds f_n n + f_t t to j, minus that to i, and -R f_t to the torques of
    both, f_n = delta, f_t = -k_t xi (n, t at the end of the step).  With dt = 0 the state
    is only clipped.
    """
    for i in range(force.shape[0]):
        force[i, 0] = 0.0
        force[i, 1] = 0.0
        force[i, 2] = 0.0
    return add_contact_forces(pos, vel, rad, L, pairs, table, npairs, xi, k_t, mu, dt, force)


@nb.njit(cache=True, inline="always")
def add_contact_forces(pos, vel, rad, L, pairs, table, npairs, xi, k_t, mu, dt, force):
    """``contact_forces`` without zeroing ``force`` first (the MD loop zeroes it in its
    drift pass).

    The slip rate along t at the middle of the step, where d_m = d - (dt/2) w, w = v_j - v_i:
    (w x d_m) / |d_m| = (w . t) r / |d_m| = (w . t)(1 + (dt/2) d.w / r^2) + O(dt^2 w^2 / r^2).
    With t at the end of the step instead, the energy balance of a step is only first
    order: undamped MD with elastic springs drifted by O(dt) per unit time.  (A
    gather / branch-free evaluation / scatter split of this loop, as the rough
    kernel has, was not measurably faster at N = 128.)
    """
    V_n = 0.0
    V_t = 0.0
    for k in range(npairs):
        i, j = pair(pairs, k)
        dx = pos[j, 0] - pos[i, 0] - table[M_X, k] * L
        dy = pos[j, 1] - pos[i, 1] - table[M_Y, k] * L
        R = table[R_SUM, k]
        r2 = dx * dx + dy * dy
        if r2 >= R * R:
            xi[k] = 0.0
            continue
        r = math.sqrt(r2)
        inv_r = 1.0 / r
        nx = dx * inv_r
        ny = dy * inv_r
        delta = R - r
        wx = vel[j, 0] - vel[i, 0]
        wy = vel[j, 1] - vel[i, 1]
        v_t = (wy * nx - wx * ny) * (1.0 + 0.5 * dt * (dx * wx + dy * wy) * inv_r * inv_r) - (
            rad[i] * vel[i, 2] + rad[j] * vel[j, 2])
        x = xi[k] + dt * v_t
        limit = mu * delta / k_t
        if x > limit:
            x = limit
        elif x < -limit:
            x = -limit
        xi[k] = x
        f_t = -k_t * x
        fx = delta * nx - f_t * ny
        fy = delta * ny + f_t * nx
        force[j, 0] += fx
        force[j, 1] += fy
        force[i, 0] -= fx
        force[i, 1] -= fy
        force[i, 2] -= rad[i] * f_t
        force[j, 2] -= rad[j] * f_t
        V_n += 0.5 * delta * delta
        V_t += 0.5 * k_t * x * x
    return V_n, V_t


@nb.njit(cache=True)
def contact_table(pos, rad, L, pairs, table, npairs, xi, k_t, out):
    """Every touching pair: rows (i, j, delta, xi, f_n, f_t, r) of ``out``; returns the count."""
    c = 0
    for k in range(npairs):
        i, j = pairs[k, 0], pairs[k, 1]
        dx = pos[j, 0] - pos[i, 0] - table[M_X, k] * L
        dy = pos[j, 1] - pos[i, 1] - table[M_Y, k] * L
        r = math.sqrt(dx * dx + dy * dy)
        delta = table[R_SUM, k] - r
        if delta <= 0.0:
            continue
        out[c, 0], out[c, 1], out[c, 2], out[c, 3] = i, j, delta, xi[k]
        out[c, 4], out[c, 5], out[c, 6] = delta, -k_t * xi[k], r
        c += 1
    return c
