"""L-BFGS minimisation over the coordinates (x_i, y_i, s_i = R_i u_i), compiled.

Limited-memory BFGS (Nocedal, Math. Comp. 35, 773 (1980); Nocedal & Wright,
*Numerical Optimization*, Algs. 7.4-7.5) with the generalised forces
F = -dV/dq, q = (x_i, y_i, s_i), the same coordinates and residual as FIRE.
One iteration:

- direction d = H F by the two-loop recursion over the last m pairs
  s_k = q_{k+1} - q_k, y_k = F_k - F_{k+1}, with H_0 = gamma I, gamma = s.y / y.y
  of the newest pair (``gamma0`` before there is one);
- trial step q + t d with t = min(1, max_step / max_i |d_i|), max_step bounding
  the move of any particle (|(d_x, d_y)|) and of any arc length;
- backtracking until the Armijo condition V(q + t d) <= V(q) - c1 t F.d holds,
  each new t the minimiser of the parabola through V(q), its slope -F.d and
  V(q + t d), kept in [t/10, t/2].

A pair with s.y <= 0 is not stored (H stays positive definite); a direction
that is not downhill is replaced by gamma0 F.  Every accepted step lowers V, so
once V < floor the minimum that the descent reaches lies below the floor too
(BELOW_FLOOR).  The loop also stops at max_i |F_i|^2 + (tau_i/R_i)^2 < tol
(CONVERGED), after max_iter force evaluations (MAX_ITER), or when even the
steepest direction gives no decrease (STALLED); ``Lbfgs.minimise`` hands the last
two over to FIRE.
"""
from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np

from . import checks, kernels
from .fire import Fire
from .neighbours import build_pairs, displacement_limit, max_displacement2
from .result import (BELOW_FLOOR, CONVERGED, LIST_FULL, MAX_ITER, NOT_FINITE, STALLED,
                     MinimiseResult, Status)
from .surfaces import Surface, n_coordinates
from .system import System

LbfgsState = namedtuple("LbfgsState", "evaluations npairs energy max_residual scale")
LbfgsState.__doc__ = "Where an L-BFGS loop is (float64; npairs is the pair count)."
LbfgsConstants = namedtuple("LbfgsConstants", "tol max_iter floor gamma0 max_step c1")
LbfgsConstants.__doc__ = "L-BFGS's constants (float64); max_step in units of length."
LbfgsWork = namedtuple("LbfgsWork", "S Y rho alph d g x_old f_old")
LbfgsWork.__doc__ = """Work arrays: S, Y (m, N, nc); rho, alph (m,); d, g, x_old, f_old (N, nc), with
nc the coordinates of a particle: 3, or 2 for frictionless disks (angles fixed)."""


@dataclass(frozen=True)
class LbfgsParams:
    """Parameters of L-BFGS (the convergence threshold is ``FireParams.tol``).

    Attributes:
        memory: number m of stored pairs (s_k, y_k).
        max_iter: force evaluations before the minimisation is handed over to FIRE.
        max_step: largest move of a particle or an arc length in one step, as a
            fraction of the smallest radius.
        gamma0: H_0 = gamma0 I for the first step (a steepest-descent step).
        c1: Armijo constant of the backtracking line search.
    """

    memory: int = 5
    max_iter: int = 3000
    max_step: float = 0.02
    gamma0: float = 0.1
    c1: float = 1e-4

    CHECKS: ClassVar[dict] = {"memory": checks.integer(lo=1), "max_iter": checks.integer(lo=1),
                              "max_step": checks.number(lo=0.0, lo_open=True),
                              "gamma0": checks.number(lo=0.0, lo_open=True),
                              "c1": checks.number(lo=0.0, hi=1.0, lo_open=True, hi_open=True)}

    def __post_init__(self):
        checks.validate(self)


@nb.njit(cache=True, inline="always")
def dot(a, b):
    """a . b of two flat arrays, summed in four interleaved partial sums (a fixed order,
    so the same bits everywhere, without the dependency chain of one running sum)."""
    s0 = s1 = s2 = s3 = 0.0
    n4 = a.size - a.size % 4
    for k in range(0, n4, 4):
        s0 += a[k] * b[k]
        s1 += a[k + 1] * b[k + 1]
        s2 += a[k + 2] * b[k + 2]
        s3 += a[k + 3] * b[k + 3]
    for k in range(n4, a.size):
        s0 += a[k] * b[k]
    return (s0 + s1) + (s2 + s3)


@nb.njit(cache=True, inline="always")
def axpy(a, x, y):
    """y += a x on flat arrays."""
    for k in range(y.size):
        y[k] += a * x[k]


@nb.njit(cache=True, inline="always")
def residual(force, ncoord):
    """max_i of |F_i|^2 over the first ``ncoord`` components."""
    res = 0.0
    for i in range(force.shape[0]):
        r = 0.0
        for a in range(ncoord):
            r += force[i, a] * force[i, a]
        res = max(res, r)
    return res


@nb.njit(cache=True, inline="always")
def _direction(g, d, S, Y, rho, alph, stored, newest, gamma):
    """d = H g by the two-loop recursion, on flat arrays: g, d (N nc,), S, Y (m, N nc)."""
    m = S.shape[0]
    d[:] = g
    k = newest
    for _ in range(stored):             # newest to oldest: alpha_k = rho_k s_k . d, d -= alpha_k y_k
        alph[k] = rho[k] * dot(S[k], d)
        axpy(-alph[k], Y[k], d)
        k = (k - 1) % m
    for q in range(d.size):
        d[q] *= gamma
    k = (newest - stored + 1) % m
    for _ in range(stored):             # oldest to newest: d += (alpha_k - rho_k y_k . d) s_k
        beta = rho[k] * dot(Y[k], d)
        axpy(alph[k] - beta, S[k], d)
        k = (k + 1) % m


@nb.njit(cache=True, inline="always")
def _move(pos, u, arc, inv_rad, x_old, d, t, ref, scale):
    """q = q_old + t d; returns max_i |x_i - scale x_i^ref|^2 for the list check."""
    moved2 = 0.0
    for i in range(pos.shape[0]):
        pos[i, 0] = x_old[i, 0] + t * d[i, 0]
        pos[i, 1] = x_old[i, 1] + t * d[i, 1]
        if u is not None:
            arc[i] = x_old[i, 2] + t * d[i, 2]
            u[i] = arc[i] * inv_rad[i]
        moved2 = max(moved2, (pos[i, 0] - scale * ref[i, 0]) ** 2
                     + (pos[i, 1] - scale * ref[i, 1]) ** 2)
    return moved2


@nb.njit(cache=True)
def lbfgs_loop(pos, u, arc, rad, inv_rad, L, params, nbr, force, work, state, c):
    """Run L-BFGS (module docstring) until a stop; returns (status code, LbfgsState).

    ``work`` (``LbfgsWork``) holds the work arrays; ``state`` (``LbfgsState``) is where
    the loop starts (the history starts empty); ``c`` (``LbfgsConstants``).  The pair
    list ``nbr`` is kept and rebuilt as in ``fire.fire_loop``; ``u`` and ``arc`` None
    (frictionless disks) restrict the loop to the translations, with work arrays of
    nc = 2 coordinates a particle (``Lbfgs.work``).

    No fastmath here: compiling a fastmath caller first changed the cached code of the
    force kernels it calls, and with it FIRE's trajectories.
    """
    tol, max_iter, floor, gamma0, max_step, c1 = c.tol, c.max_iter, c.floor, c.gamma0, \
        c.max_step, c.c1
    S, Y, rho, alph, d, g, x_old, f_old = work
    pairs, table, ref, rank = nbr.pairs, nbr.table, nbr.ref, nbr.rank
    reach, skin, angles = nbr.reach, nbr.skin, nbr.angles
    it, npairs, scale = state.evaluations, int(state.npairs), state.scale
    N = pos.shape[0]
    nc = 2 if u is None else 3
    if d.shape[1] != nc:
        raise ValueError("lbfgs_loop: work arrays need nc = 2 (frictionless, u None) or 3")
    n = N * nc
    # flat views for the recursion, made once a call (each numba reshape calls a C helper)
    d_, g_ = d.reshape(n), g.reshape(n)
    S_, Y_ = S.reshape(S.shape[0], n), Y.reshape(Y.shape[0], n)
    if u is not None:
        for i in range(N):
            arc[i] = rad[i] * u[i]
    limit = displacement_limit(rad, reach, skin, scale)
    if limit <= 0.0 or max_displacement2(pos, ref, scale) > limit * limit:
        npairs = build_pairs(pos, rad, L, reach, skin, pairs, table, ref, rank, angles)
        scale, limit = 1.0, 0.5 * skin
        if npairs > pairs.shape[0]:
            return LIST_FULL, LbfgsState(state.evaluations, float(npairs), state.energy,
                                         state.max_residual, state.scale)
    limit2 = limit * limit
    V = kernels.energy_forces(pos, arc, L, pairs, table, npairs, params, force)
    res = residual(force, nc)
    stored, newest, gamma = 0, -1, gamma0
    status = CONVERGED
    while True:
        if not (math.isfinite(V) and math.isfinite(res)):
            status = NOT_FINITE
            break
        if res < tol:
            break
        if V < floor:
            status = BELOW_FLOOR
            break
        if it >= max_iter:
            status = MAX_ITER
            break
        for i in range(N):
            for a in range(nc):
                g[i, a] = force[i, a]
        _direction(g_, d_, S_, Y_, rho, alph, stored, newest, gamma)
        Fd = dot(g_, d_)
        if not Fd > 0.0:
            stored, gamma = 0, gamma0
            _direction(g_, d_, S_, Y_, rho, alph, 0, newest, gamma0)
            Fd = dot(g_, d_)
        dm = 0.0
        for i in range(N):
            x_old[i, 0], x_old[i, 1] = pos[i, 0], pos[i, 1]
            f_old[i, 0], f_old[i, 1] = g[i, 0], g[i, 1]
            dm = max(dm, d[i, 0] ** 2 + d[i, 1] ** 2)
            if u is not None:
                x_old[i, 2], f_old[i, 2] = arc[i], g[i, 2]
                dm = max(dm, d[i, 2] ** 2)
        dmax = math.sqrt(dm)
        t = min(1.0, max_step / dmax) if dmax > 0.0 else 1.0
        V_old = V
        while True:
            if _move(pos, u, arc, inv_rad, x_old, d, t, ref, scale) > limit2:
                npairs = build_pairs(pos, rad, L, reach, skin, pairs, table, ref, rank, angles)
                if npairs > pairs.shape[0]:
                    status = LIST_FULL
                    break
                for i in range(N):      # the build wrapped pos: shift x_old alike
                    x_old[i, 0] = pos[i, 0] - t * d[i, 0]
                    x_old[i, 1] = pos[i, 1] - t * d[i, 1]
                scale, limit2 = 1.0, 0.25 * skin * skin
            V = kernels.energy_forces(pos, arc, L, pairs, table, npairs, params, force)
            it += 1
            if V <= V_old - c1 * t * Fd or t * dmax < 1e-14 or it >= max_iter:
                break
            if math.isfinite(V):
                t = min(max(0.5 * Fd * t * t / (V - V_old + Fd * t), 0.1 * t), 0.5 * t)
            else:
                t *= 0.1
        if status == LIST_FULL:
            break
        if not V <= V_old - c1 * t * Fd:
            _move(pos, u, arc, inv_rad, x_old, d, 0.0, ref, scale)
            V = kernels.energy_forces(pos, arc, L, pairs, table, npairs, params, force)
            res = residual(force, nc)
            if it >= max_iter:
                continue
            if stored == 0:
                status = STALLED
                break
            stored, gamma = 0, gamma0
            continue
        res = residual(force, nc)
        newest = (newest + 1) % S.shape[0]
        s_k, y_k = S[newest], Y[newest]
        for i in range(N):
            for a in range(nc):
                s_k[i, a] = t * d[i, a]
                y_k[i, a] = f_old[i, a] - force[i, a]
        sy = dot(S_[newest], Y_[newest])
        yy = dot(Y_[newest], Y_[newest])
        if sy > 0.0 and yy > 0.0:
            rho[newest] = 1.0 / sy
            gamma = sy / yy
            stored = min(stored + 1, S.shape[0])
        else:
            newest = (newest - 1) % S.shape[0]
    return status, LbfgsState(it, float(npairs), V, res, scale)


class Lbfgs:
    """L-BFGS handing over to a FIRE: ``Lbfgs(params, fire).minimise(system, surface, floor)``.

    L-BFGS runs first and stops below the floor (every step of it lowers V); otherwise
    it hands the minimisation over to ``fire`` once it has converged (FIRE then only
    confirms the minimum), stalled or spent ``LbfgsParams.max_iter`` evaluations.
    """

    name: ClassVar[str] = "lbfgs"

    def __init__(self, params: LbfgsParams = LbfgsParams(), fire: Fire | None = None):
        self.params = params
        self.fire = fire if fire is not None else Fire()
        self._work = None

    def work(self, N: int, nc: int) -> LbfgsWork:
        """Work arrays for N particles of nc coordinates each, kept between calls."""
        m = self.params.memory
        if self._work is None or self._work.d.shape != (N, nc):
            self._work = LbfgsWork(np.zeros((m, N, nc)), np.zeros((m, N, nc)), np.zeros(m),
                                   np.zeros(m), *(np.zeros((N, nc)) for _ in range(4)))
        return self._work

    def constants(self, system: System, floor: float) -> LbfgsConstants:
        """L-BFGS's constants for ``system`` with the floor ``floor``."""
        p = self.params
        return LbfgsConstants(self.fire.params.tol, float(p.max_iter), floor, p.gamma0,
                              p.max_step * float(system.radii.min()), p.c1)

    def minimise(self, system: System, surface: Surface, floor: float = 0.0,
                 confirm: bool | None = None) -> MinimiseResult:
        """L-BFGS, then (unless it stopped below the floor) FIRE with ``confirm``."""
        system.prepare(surface)
        u, arc = (None, None) if surface.smooth else (system.u, system.arc)
        c = self.constants(system, floor)
        state = LbfgsState(0.0, 0.0, 0.0, 0.0, 1.0)
        work, params = self.work(system.N, n_coordinates(surface)), surface.params

        def loop():
            nonlocal state
            state = state._replace(npairs=float(system.plist.count), scale=system.plist.scale)
            status, state = lbfgs_loop(system.pos, u, arc, system.radii, system.inv_rad, system.L,
                                       params, system.neighbours(), system.force, work, state, c)
            return status, int(state.npairs), state.scale

        status = system.run(loop)
        done = int(state.evaluations)
        if status in (BELOW_FLOOR, NOT_FINITE):
            return MinimiseResult(Status(status), 0, done, float(state.energy),
                                  float(state.max_residual))
        r = self.fire.minimise(system, surface, floor, confirm)
        return MinimiseResult(r.status, r.fire_steps, done, r.energy, r.max_residual)
