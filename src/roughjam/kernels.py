"""Compiled pair kernels of the rough-disk model (no Python objects inside).

For a pair (i, j) with minimum-image separation d = x_j - x_i, r = |d|,
theta = atan2(d_y, d_x), R = R_i + R_j:

    omega = (R_i u_i + R_j u_j) / R - theta
    h     = r - R + R f(omega)
    v(h)  = h^2 / 2  for h < 0, else 0

Gradients (n = d/r, t = (-d_y, d_x)/r):

    dh/dx_i = -n + (R f'(omega) / r) t,   dh/dx_j = -dh/dx_i
    dh/du_i = R_i f'(omega),              dh/du_j = R_j f'(omega)

so the force on i is F_i = -h dh/dx_i and the generalised force on u_i is
tau_i = -h R_i f'(omega).  Along n and t the contact force on j has the
components f_n = -h and f_t = h R f'(omega) / r, hence
|f_t / f_n| = R |f'(omega)| / r (paper).  With mu = 0 the angular part is
skipped and h = r - R exactly: harmonic disks.

The profile f is chosen by ``profile(omega, params)``, the one dispatch on the
surface model: the namedtuple type of ``params`` (``Surface.params``) selects the
``KERNEL`` of the surface in ``surfaces.PROFILES`` whose ``params`` have that type, when
numba compiles the caller, so each kernel is compiled once per model and cached, and no
branch on the model is left in the loops.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import types
from numba.extending import overload

from .neighbours import (ARC, COS, D_X, D_Y, F_X, F_Y, G, INV_R, M_X, M_Y, R_SUM,
                         SERIES_OK, SIN, THETA_REF, V)
from .surfaces import PROFILES


def profile_kernels() -> dict:
    """The surfaces' compiled profiles, by the type of their parameters (``params``)."""
    return {cls.PARAMS: cls.KERNEL for cls in PROFILES.values()}


def profile(omega, params):
    """(f, f', f'') at omega of the surface whose kernel parameters are ``params``.

    Compiled code only: numba picks the kernel from ``profile_kernels`` by the
    namedtuple type of ``params``.
    """
    raise TypeError("kernels.profile is callable from compiled code only")


@overload(profile, inline="always")
def _profile(omega, params):
    kernels = profile_kernels()
    if isinstance(params, types.BaseNamedTuple) and params.instance_class in kernels:
        kernel = kernels[params.instance_class]
        return lambda omega, params: kernel(omega, params)
    return None


@nb.njit(cache=True, inline="always")
def min_image(d, L):
    """Minimum image of a separation component, valid for |d| < 3L/2."""
    if d > 0.5 * L:
        return d - L
    if d < -0.5 * L:
        return d + L
    return d


@nb.njit(cache=True, inline="always")
def overlap(i, j, pos, u, rad, L, params, rough, reach2):
    """(dx, dy, r, h, f'(omega), omega) of a pair, or h = +inf when it cannot touch.

    A pair interacts only for r < (R_i + R_j)(1 + max f); ``reach2`` is
    (1 + max f)^2, so distant pairs are rejected before any sqrt or atan2.
    The profile is evaluated only if ``rough``.
    """
    dx = min_image(pos[j, 0] - pos[i, 0], L)
    dy = min_image(pos[j, 1] - pos[i, 1], L)
    R = rad[i] + rad[j]
    r2 = dx * dx + dy * dy
    if r2 >= reach2 * R * R:
        return dx, dy, 0.0, math.inf, 0.0, 0.0
    r = math.sqrt(r2)
    if not rough:
        return dx, dy, r, r - R, 0.0, 0.0
    omega = (rad[i] * u[i] + rad[j] * u[j]) / R - math.atan2(dy, dx)
    f, fp, _ = profile(omega, params)
    return dx, dy, r, r - R + R * f, fp, omega


@nb.njit(cache=True, inline="always")
def pair(pairs, k):
    """(i, j) of pair k, unsigned, so that indexing by them skips numba's wrap-around
    of negative indices (a branch per access in the pair loops)."""
    return np.uint32(pairs[k, 0]), np.uint32(pairs[k, 1])


@nb.njit(cache=True, inline="always")
def separation(i, j, k, pos, table, L):
    """Minimum-image d = x_j - x_i - m_k L and r^2, m_k the image of pair k at build."""
    dx = pos[j, 0] - pos[i, 0] - table[M_X, k] * L
    dy = pos[j, 1] - pos[i, 1] - table[M_Y, k] * L
    return dx, dy, dx * dx + dy * dy


T_MAX = 0.03            # |x| <= T_MAX: 5 terms of the asin series, remainder < 5e-19
# asin(x) = sum_k C_k x^(2k+1), C_k = (2k)! / (4^k (k!)^2 (2k + 1))
C0, C1, C2, C3, C4 = 1.0, 1.0 / 6.0, 3.0 / 40.0, 5.0 / 112.0, 35.0 / 1152.0


@nb.njit(cache=True, inline="always")
def asin_series(x):
    """asin(x) = sum_k C_k x^(2k+1), k < 5, by Estrin's scheme; exact to rounding
    for |x| <= T_MAX = 0.03 (the first term left out, C_5 x^11, is below 0.1 ulp).

    The pair angle is theta = theta_ref + asin(x), x = (c d_y - s d_x) / r = sin(theta -
    theta_ref), with (c, s) = (cos, sin) theta_ref stored at the list build: a turn of
    1.7 degrees since then, more than the default skin (0.05 R_min, so relative moves of
    at most 0.025 R_min before a rebuild) allows at contact; beyond it (or for a turn
    past 90 degrees, c d_x + s d_y <= 0) the kernel uses atan2, so a larger skin is
    exact too, only slower.  1/r is needed for the forces anyway, so the angle costs no
    division.
    """
    z = x * x
    z2 = z * z
    return x * ((C0 + z * C1) + z2 * ((C2 + z * C3) + z2 * C4))


PAIR_BLOCK = 256         # pairs per task of the parallel pair loop and per partial energy
PARTICLE_BLOCK = 256     # particles per task of the parallel loops over particles


@nb.njit(cache=True, inline="always")
def n_blocks(n, size):
    """The number of blocks of ``size`` items that cover n items."""
    return (n + size - 1) // size


@nb.njit(cache=True, inline="always")
def block(b, n, size):
    """(lo, hi): block b of n items in blocks of ``size`` holds items lo to hi - 1.

    Unsigned, so that the loops over a block index without numba's wrap-around of
    negative indices, a compare and a select per access (``_evaluate_pairs`` ran 4 times
    slower with signed bounds).
    """
    lo = b * size
    return np.uint64(lo), np.uint64(min(lo + size, n))


BRANCH_FREE_PAIRS = 12_000     # from this many pairs on, the harmonic-disk loop is branch-free


@nb.njit(cache=True, inline="always")
def _smooth_pair(i, j, dx, dy, r, h, force):
    """Adds the force of a pair at distance r with overlap h <= 0 to ``force``; returns h^2 / 2."""
    a = -h / r
    force[j, 0] += a * dx
    force[j, 1] += a * dy
    force[i, 0] -= a * dx
    force[i, 1] -= a * dy
    return 0.5 * h * h


@nb.njit(cache=True)
def energy_forces_smooth(pos, L, pairs, table, npairs, force, size):
    """Harmonic disks (mu = 0): V = sum (r - R_i - R_j)^2 / 2 over overlaps; fills ``force``.

    ``smooth_pairs``, skipping the pairs apart below ``BRANCH_FREE_PAIRS`` pairs."""
    return smooth_pairs(pos, L, pairs, table, npairs, force, npairs < BRANCH_FREE_PAIRS, size)


@nb.njit(cache=True, inline="always")
def smooth_pairs(pos, L, pairs, table, npairs, force, skip_apart, size):
    """``energy_forces_smooth`` by one of two loops that give the same bits.

    With ``skip_apart`` a pair with r^2 >= R^2 is skipped; without, every pair is
    evaluated with h = min(r - R, 0), and a pair apart (r >= R exactly) adds exactly
    +-0.  The branch on contact is often mispredicted, and once the pair loop's data
    (32 bytes a pair) no longer fits a core's L2 cache each misprediction also stalls
    the loads of the next pairs, so the branch-free loop pays off only for long lists
    (from ``BRANCH_FREE_PAIRS`` on; the measurements are in docs/minimisers.md).
    V is summed in pair order, or with ``size`` an int by blocks of ``size`` pairs
    (``by_blocks``).
    """
    for i in range(force.shape[0]):
        force[i, 0] = 0.0
        force[i, 1] = 0.0
        force[i, 2] = 0.0
    if size is None:
        return _smooth_range(pos, L, pairs, table, 0, npairs, force, skip_apart)
    V = 0.0
    for b in range(n_blocks(npairs, size)):
        lo, hi = block(b, npairs, size)
        V += _smooth_range(pos, L, pairs, table, lo, hi, force, skip_apart)
    return V


@nb.njit(cache=True, inline="always")
def _smooth_range(pos, L, pairs, table, lo, hi, force, skip_apart):
    """Adds the forces of harmonic-disk pairs lo to hi - 1 to ``force``; returns their
    energy, summed in order (``smooth_pairs``)."""
    V = 0.0
    if skip_apart:
        for k in range(lo, hi):
            i, j = pair(pairs, k)
            dx, dy, r2 = separation(i, j, k, pos, table, L)
            R = table[R_SUM, k]
            if r2 >= R * R:
                continue
            r = math.sqrt(r2)
            V += _smooth_pair(i, j, dx, dy, r, r - R, force)
        return V
    for k in range(lo, hi):
        i, j = pair(pairs, k)
        dx, dy, r2 = separation(i, j, k, pos, table, L)
        r = math.sqrt(r2)
        V += _smooth_pair(i, j, dx, dy, r, min(r - table[R_SUM, k], 0.0), force)
    return V


@nb.njit(cache=True, inline="always")
def rough_terms(dx, dy, r, inv_r, R, a, theta, params):
    """(F_x, F_y, g, v) of one pair: the force F_j = -F_i, g = -h f'(omega) (so that
    tau_i / R_i and tau_j / R_j both gain g) and v = h^2 / 2, with h = min(h_ij, 0).

    ``a`` = (R_i u_i + R_j u_j) / R, so omega = a - theta; r = |d|, inv_r = 1 / r.
    F_j = -h dh/dx_j = -h (n - (R f'/r) t).
    """
    f, fp, _ = profile(a - theta, params)
    h = min(r - R + R * f, 0.0)
    c_n = -h * inv_r
    c_t = h * R * fp * inv_r * inv_r
    return c_n * dx - c_t * dy, c_n * dy + c_t * dx, -h * fp, 0.5 * h * h


@nb.njit(cache=True, inline="always")
def rough_pair(dx, dy, R, a, theta, params):
    """``rough_terms`` of a pair at separation d, with the angle theta given."""
    r = math.sqrt(dx * dx + dy * dy)
    return rough_terms(dx, dy, r, 1.0 / r, R, a, theta, params)


@nb.njit(cache=True)
def _gather_rough(pos, arc, L, pairs, table, lo, hi):
    """Rows D_X, D_Y and ARC of pairs lo to hi - 1: d_x, d_y and R_i u_i + R_j u_j."""
    for k in range(lo, hi):
        i, j = pair(pairs, k)
        dx, dy, _ = separation(i, j, k, pos, table, L)
        table[D_X, k] = dx
        table[D_Y, k] = dy
        table[ARC, k] = arc[i] + arc[j]


@nb.njit(cache=True, error_model="numpy")
def _evaluate_pairs(table, lo, hi, params):
    """Rows F_X, F_Y, G, V of pairs lo to hi - 1 (``rough_terms`` of each) and
    SERIES_OK, 1 where the angle series holds (0: the pair needs atan2).  No branches,
    no division but 1/r, and contiguous rows (LLVM does not vectorise the loop, since
    it reads and writes rows of one array: docs/minimisers.md, "The pair table");
    ``error_model="numpy"`` lets a bad pair give inf/nan instead of raising (such
    pairs are flagged 0 and recomputed).  ``params`` is a tuple, so it cannot alias
    ``table``."""
    for k in range(lo, hi):
        c, s, dx, dy = table[COS, k], table[SIN, k], table[D_X, k], table[D_Y, k]
        r = math.sqrt(dx * dx + dy * dy)
        inv_r = 1.0 / r
        x = (c * dy - s * dx) * inv_r
        fx, fy, g, v = rough_terms(dx, dy, r, inv_r, table[R_SUM, k],
                                   table[ARC, k] * table[INV_R, k],
                                   table[THETA_REF, k] + asin_series(x), params)
        table[F_X, k] = fx
        table[F_Y, k] = fy
        table[G, k] = g
        table[V, k] = v
        table[SERIES_OK, k] = 1.0 if (c * dx + s * dy > 0.0 and abs(x) <= T_MAX) else 0.0


@nb.njit(cache=True, inline="always")
def _pair_terms(table, k, params):
    """(F_x, F_y, g, v) of evaluated pair k: its table rows, or recomputed with atan2
    where the angle series does not hold (SERIES_OK 0)."""
    if table[SERIES_OK, k] == 1.0:
        return table[F_X, k], table[F_Y, k], table[G, k], table[V, k]
    dx, dy = table[D_X, k], table[D_Y, k]
    return rough_pair(dx, dy, table[R_SUM, k], table[ARC, k] * table[INV_R, k],
                      math.atan2(dy, dx), params)


@nb.njit(cache=True)
def energy_forces_rough(pos, arc, L, pairs, table, npairs, params, force, size):
    """V = sum over listed pairs of h^2/2 Theta(-h); fills the exact forces.

    ``arc[i]`` = R_i u_i: the angles enter h only through these arc lengths.
    ``force[i] = (-dV/dx_i, -dV/dy_i, -(dV/du_i) / R_i)``: the torque in units of a
    force, the generalised force on the arc length R_i u_i.  ``pairs[:npairs]`` must
    hold every pair that can touch.  Three passes over the pair table
    (``neighbours.TABLE_ROWS``): gather each pair's geometry, evaluate every pair at
    once (``_evaluate_pairs``, branch-free), scatter to the particles.  V is summed by
    blocks of ``size`` pairs, then the blocks in order (``by_blocks``; 0 + x = x, so a
    single block, ``size`` >= ``npairs``, gives the sum in pair order).
    """
    _gather_rough(pos, arc, L, pairs, table, 0, npairs)
    _evaluate_pairs(table, 0, npairs, params)
    for i in range(force.shape[0]):
        force[i, 0] = 0.0
        force[i, 1] = 0.0
        force[i, 2] = 0.0
    total = 0.0
    for b in range(n_blocks(npairs, size)):
        lo, hi = block(b, npairs, size)
        total += _scatter_rough(pairs, table, lo, hi, params, force)
    return total


@nb.njit(cache=True, inline="always")
def _scatter_rough(pairs, table, lo, hi, params, force):
    """Adds the forces and torques of evaluated rough pairs lo to hi - 1 to ``force``;
    returns their energy, summed in order."""
    total = 0.0
    for k in range(lo, hi):
        i, j = pair(pairs, k)
        fx, fy, g, v = _pair_terms(table, k, params)
        total += v
        force[j, 0] += fx
        force[j, 1] += fy
        force[i, 0] -= fx
        force[i, 1] -= fy
        force[i, 2] += g
        force[j, 2] += g
    return total


@nb.njit(cache=True, inline="always")
def _smooth_block(pos, L, pairs, table, lo, hi):
    """Rows F_X, F_Y of harmonic-disk pairs lo to hi - 1, the force a d on j with
    a = -h / r and h = min(r - R, 0), as ``smooth_pairs`` adds it; returns their sum
    of h^2 / 2, in order."""
    total = 0.0
    for k in range(lo, hi):
        i, j = pair(pairs, k)
        dx, dy, r2 = separation(i, j, k, pos, table, L)
        r = math.sqrt(r2)
        h = min(r - table[R_SUM, k], 0.0)
        a = -h / r
        table[F_X, k] = a * dx
        table[F_Y, k] = a * dy
        total += 0.5 * h * h
    return total


@nb.njit(cache=True, inline="always")
def _rough_block(pos, arc, L, pairs, table, lo, hi, params):
    """Rows F_X, F_Y, G, V of rough pairs lo to hi - 1, as ``energy_forces_rough``
    computes them (atan2 where the angle series does not hold); returns their sum of
    v, in order."""
    _gather_rough(pos, arc, L, pairs, table, lo, hi)
    _evaluate_pairs(table, lo, hi, params)
    total = 0.0
    for k in range(lo, hi):
        if table[SERIES_OK, k] != 1.0:
            table[F_X, k], table[F_Y, k], table[G, k], table[V, k] = _pair_terms(table, k, params)
        total += table[V, k]
    return total


@nb.njit(cache=True, error_model="numpy")
def pair_block(pos, arc, L, pairs, table, npairs, params, b):
    """The force rows (F_X, F_Y and, unless ``arc`` is None, G) and V of the pairs of
    block b (``PAIR_BLOCK`` pairs): the parallel engine's task over the pairs.  Returns
    the block's energy, summed in pair order; the engine adds the blocks in block order,
    so that V has the same bits on any number of threads (and differs from the serial
    kernels' sum in pair order by rounding).  Two particles at one centre give a
    non-finite force here, never an exception, which would leave the engine's other
    threads waiting at a barrier (``team``)."""
    lo, hi = block(b, npairs, PAIR_BLOCK)
    if arc is None:
        return _smooth_block(pos, L, pairs, table, lo, hi)
    return _rough_block(pos, arc, L, pairs, table, lo, hi, params)


@nb.njit(cache=True)
def gather_forces(table, start, entry, sign, force, arc, lo, hi):
    """``force`` of particles lo to hi - 1 from the force rows of their pairs
    (``pair_block``): the parallel engine's task over the particles.

    ``start``, ``entry`` and ``sign`` (a ``neighbours.PairIndex``) list each particle's
    pairs in increasing order, and each sum starts from 0 and adds them in that order,
    as the serial kernels' scatter does (x - y is x + (-y) exactly): the forces have
    the serial kernels' bits.  With ``arc`` None (harmonic disks) the torques are 0.
    """
    for p in range(lo, hi):
        fx, fy, g = 0.0, 0.0, 0.0
        for e in range(start[p], start[p + 1]):
            k = entry[e]
            fx += sign[e] * table[F_X, k]
            fy += sign[e] * table[F_Y, k]
            if arc is not None:
                g += table[G, k]
        force[p, 0] = fx
        force[p, 1] = fy
        force[p, 2] = g


@nb.njit(cache=True)
def contact_data(pos, u, rad, L, pairs, npairs, params, reach2, rough, out):
    """Every overlapping pair (h < 0) of the list, written to ``out``.

    Columns of ``out[c]``: i, j, h, omega, f_n, f_t, f'(omega).  Returns the
    number of contacts.  f_n = -h > 0 and f_t = h R f'/r are the components of
    the force on j along n and t.
    """
    c = 0
    for k in range(npairs):
        i, j = pairs[k, 0], pairs[k, 1]
        dx, dy, r, h, fp, omega = overlap(i, j, pos, u, rad, L, params, rough, reach2)
        if h >= 0.0:
            continue
        R = rad[i] + rad[j]
        out[c, 0] = i
        out[c, 1] = j
        out[c, 2] = h
        out[c, 3] = omega
        out[c, 4] = -h
        out[c, 5] = h * R * fp / r
        out[c, 6] = fp
        c += 1
    return c


@nb.njit(cache=True)
def energy_forces(pos, arc, L, pairs, table, npairs, params, force, by_blocks=None):
    """V and ``force`` (N x 3: F_x, F_y, tau / R) from the centres and the arc lengths
    ``arc`` = R_i u_i: the rough kernel, or with ``arc`` None the harmonic-disk one
    (mu = 0), chosen when numba compiles the call (it prunes the ``is None`` branch).
    ``by_blocks`` None sums V in pair order; an int (``PAIR_BLOCK``) sums it by blocks of
    that many pairs, then the blocks in order, as the parallel engine's ``pair_block``
    tasks do, so that V has the engine's bits."""
    if arc is None:
        return energy_forces_smooth(pos, L, pairs, table, npairs, force, by_blocks)
    if by_blocks is None:
        return energy_forces_rough(pos, arc, L, pairs, table, npairs, params, force,
                                   max(npairs, 1))
    return energy_forces_rough(pos, arc, L, pairs, table, npairs, params, force, by_blocks)
