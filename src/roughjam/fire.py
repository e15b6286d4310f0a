"""FIRE 2.0 minimisation over the coordinates (x_i, y_i, s_i = R_i u_i), compiled.

FIRE 2.0 (Guenole et al., Comput. Mater. Sci. 175, 109584 (2020)) with the
semi-implicit Euler integrator and the half-step back on uphill motion.  The
translations have unit mass; the angle u_i has the inertia R_i^2, i.e. the arc
length s_i = R_i u_i moves with unit mass under the force tau_i / R_i.  With
this choice every coordinate has the same units and, for mu ~ 1, comparable
stiffness, and FIRE's power F.v and the mixing are those of the arc lengths.
Converged means max_i |F_i|^2 + (tau_i / R_i)^2 < tol.  The choices behind the
defaults are in docs/minimisers.md.
"""
from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np

from . import checks, kernels, team
from .kernels import PAIR_BLOCK, PARTICLE_BLOCK, block, n_blocks
from .neighbours import (PairIndex, build_pairs, displacement_limit, index_pairs,
                         max_displacement2)
from .result import (BELOW_FLOOR, CONVERGED, LIST_FULL, MAX_ITER, NOT_FINITE, MinimiseResult,
                     Status)
from .surfaces import Surface
from .system import System

FireState = namedtuple("FireState", "dt alpha n_pos iterations npairs energy max_residual scale")
FireState.__doc__ = "Where a FIRE loop is (all float64; npairs is the pair count)."
FireConstants = namedtuple("FireConstants", "tol max_iter dt_max dt_min n_delay f_inc f_dec "
                                            "alpha_start f_alpha inv_inertia floor")
FireConstants.__doc__ = "FIRE's constants for one surface (float64); inv_inertia = 1 / inertia."
MEMBER_PARTICLES = 1024    # disks per member of the parallel engine's team, at least (on two
                           # threads 1024 a member made a jam 1.26 times faster, 2048 1.38)
Blocks = namedtuple("Blocks", "index pair_sums particle_sums moved sync shared out threads")
Blocks.__doc__ = """The buffers of FIRE's parallel engine: the pair list's ``neighbours.PairIndex``,
the energies of the pair blocks (``kernels.pair_block``), the sums of ``_residual_power``
of the particle blocks (one row each) and their largest moves; the team's ``team.SYNC``
counters (int64), the numbers member 0 tells the others (4), the result (9), and the
number of members, ``numba.get_num_threads()`` when the buffers were made."""


@dataclass(frozen=True)
class FireParams:
    """Parameters of FIRE 2.0 (defaults tuned for harmonic contacts of unit stiffness).

    Attributes:
        tol: convergence threshold on max_i |F_i|^2 + (tau_i/R_i)^2.
        max_iter: step cap of one minimisation.
        dt_start: first time step, at most the surface's dt_max limit.
        dt_max: largest time step, divided by sqrt(k / k_0) of the surface
            (``Surface.stiffness``), the stiffest mode relative to a normal contact.
        dt_min: smallest time step.
        n_delay: downhill steps before dt may grow.
        f_inc: factor by which dt grows.
        f_dec: factor by which dt shrinks on uphill motion.
        alpha_start: mixing parameter alpha at the start and after every reset.
        f_alpha: factor by which alpha shrinks.
        skin: Verlet skin as a fraction of the smallest radius.
        h_ref: the overlap at which the profile's curvature enters the time step.
        inertia: moment of inertia of u_i in units of R_i^2 (unit mass of the arc length).
        parallel_from: from this N on, FIRE runs its parallel engine (``Blocks``) on
            numba's threads (NUMBA_NUM_THREADS); 0 (the default): never.  Its results are
            the same on any number of threads, and differ from the serial engine's by
            rounding; on one thread (as in a sweep) it runs the serial kernels with its
            block sums, at the serial engine's cost.  The team has one member per thread,
            but at most one per ``MEMBER_PARTICLES`` = 1024 disks.  On two idle vCPUs two
            threads made a frictionless N = 4096 jam 1.38 times faster than one, and an
            N = 2048 one 1.26 times; with one of the two cores busy, a minimisation of 20
            steps at N = 4096 took 10 times longer on two threads than on one
            (docs/performance.md), which is why it is off by default.
    """

    tol: float = 1e-25
    max_iter: int = 1_000_000
    dt_start: float = 0.4
    dt_max: float = 0.4
    dt_min: float = 1e-4
    n_delay: int = 5
    f_inc: float = 1.1
    f_dec: float = 0.5
    alpha_start: float = 0.1
    f_alpha: float = 0.99
    skin: float = 0.05
    h_ref: float = 4e-5
    inertia: float = 1.0
    parallel_from: int = 0

    CHECKS: ClassVar[dict] = {
        "tol": checks.number(lo=0.0, lo_open=True), "max_iter": checks.integer(lo=1),
        "dt_start": checks.number(lo=0.0, lo_open=True),
        "dt_max": checks.number(lo=0.0, lo_open=True),
        "dt_min": checks.number(lo=0.0, lo_open=True), "n_delay": checks.integer(lo=1),
        "f_inc": checks.number(lo=1.0, lo_open=True),
        "f_dec": checks.number(lo=0.0, hi=1.0, lo_open=True, hi_open=True),
        "alpha_start": checks.number(lo=0.0, hi=1.0, lo_open=True, hi_open=True),
        "f_alpha": checks.number(lo=0.0, hi=1.0, lo_open=True, hi_open=True),
        "skin": checks.number(lo=0.0, lo_open=True), "h_ref": checks.number(lo=0.0, lo_open=True),
        "inertia": checks.number(lo=0.0, lo_open=True), "parallel_from": checks.integer(lo=0)}

    def __post_init__(self):
        checks.validate(self)
        if not self.dt_min <= self.dt_start <= self.dt_max:
            checks.fail("dt_start", f"in [dt_min, dt_max] = [{self.dt_min:g}, {self.dt_max:g}]",
                        self.dt_start)


@nb.njit(cache=True)
def _residual_power(force, vel, inv_inertia, u):
    """One pass over the particles after a force evaluation.

    Returns max_i |F_i|^2 + (tau_i/R_i)^2 (the residual), |F|^2, P = F.v, |v|^2,
    a.v, |a|^2 and the kinetic energy K = sum_i (v_x^2 + v_y^2 + I v_s^2) / 2, where
    a = (F_x, F_y, tau_i / (R_i I)) is the acceleration and I = 1/``inv_inertia``;
    |v|^2, a.v and |a|^2 give |v + dt a|^2 for any dt without another pass.
    With ``u`` None (frictionless disks) the angles are left out, at compile time.
    """
    return _with_kinetic(_sums(force, vel, inv_inertia, u, 0, force.shape[0]), inv_inertia)


@nb.njit(cache=True, inline="always")
def _with_kinetic(sums, inv_inertia):
    """``_residual_power``'s result from ``_sums``' (the last sum, of v_s^2, gives K)."""
    res, ff, P, vv, av, aa, vs2 = sums
    return res, ff, P, vv, av, aa, 0.5 * (vv + (1.0 / inv_inertia - 1.0) * vs2)


@nb.njit(cache=True, inline="always")
def _sums(force, vel, inv_inertia, u, lo, hi):
    """The residual and the sums of ``_residual_power`` over particles lo to hi - 1,
    added in order, with the sum of v_s^2 in place of K."""
    res = 0.0
    ff = 0.0
    P = 0.0
    vv = 0.0
    av = 0.0
    aa = 0.0
    vs2 = 0.0
    for i in range(lo, hi):
        fx, fy = force[i, 0], force[i, 1]
        vx, vy = vel[i, 0], vel[i, 1]
        fv = fx * vx + fy * vy
        f2 = fx * fx + fy * fy
        ff_i, P_i, vv_i, av_i, aa_i = f2, fv, vx * vx + vy * vy, fv, f2
        if u is not None:
            ft, vt = force[i, 2], vel[i, 2]
            ff_i += ft * ft
            P_i += ft * vt
            vv_i += vt * vt
            vs2 += vt * vt
            av_i += ft * inv_inertia * vt
            aa_i += (ft * inv_inertia) ** 2
        res = max(res, ff_i)
        ff += ff_i
        P += P_i
        vv += vv_i
        av += av_i
        aa += aa_i
    return res, ff, P, vv, av, aa, vs2


@nb.njit(cache=True, inline="always")
def _add_sums(a, s):
    """The sums ``a`` of earlier blocks (``_sums``) with those of the next block ``s``."""
    return (max(a[0], s[0]), a[1] + s[1], a[2] + s[2], a[3] + s[3], a[4] + s[4],
            a[5] + s[5], a[6] + s[6])


@nb.njit(cache=True, inline="always")
def _block_sums(sums, n):
    """The rows 0 to n - 1 of ``sums`` (blocks' ``_sums``) combined in block order."""
    a = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for b in range(n):
        a = _add_sums(a, (sums[b, 0], sums[b, 1], sums[b, 2], sums[b, 3], sums[b, 4],
                          sums[b, 5], sums[b, 6]))
    return a


@nb.njit(cache=True, inline="always")
def _sums_by_blocks(force, vel, inv_inertia, u):
    """``_sums`` of every particle block, combined in block order as the team does, in
    one pass over the particles."""
    N = force.shape[0]
    a = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for b in range(n_blocks(N, PARTICLE_BLOCK)):
        lo, hi = block(b, N, PARTICLE_BLOCK)
        a = _add_sums(a, _sums(force, vel, inv_inertia, u, lo, hi))
    return a


@nb.njit(cache=True, inline="always")
def _share(n, t, T):
    """(lo, hi): member t of a team of T takes blocks lo to hi - 1 of n (in order)."""
    return n * t // T, n * (t + 1) // T


@nb.njit(cache=True, inline="always")
def _evaluate(t, T, pos, u, arc, L, params, pairs, table, npairs, vel, force, inv_inertia, par):
    """V, then ``_residual_power``'s result, at the current state: by the serial kernels,
    or with ``par`` (``Blocks``) by member t of the parallel engine's team of T: its share
    of the pair blocks (``kernels.pair_block``), a barrier, its share of the particle
    blocks (``kernels.gather_forces``, then ``_sums``), a barrier, and every block's
    result added in block order, the same in every member.  A team of one takes the
    serial kernels with the sums in the team's blocks: the same bits (the forces are the
    serial ones anyway), at the serial engine's cost."""
    if par is None:
        V = kernels.energy_forces(pos, arc, L, pairs, table, npairs, params, force)
        return V, _residual_power(force, vel, inv_inertia, u)
    if T == 1:
        V = kernels.energy_forces(pos, arc, L, pairs, table, npairs, params, force, PAIR_BLOCK)
        return V, _with_kinetic(_sums_by_blocks(force, vel, inv_inertia, u), inv_inertia)
    n_pair_blocks = n_blocks(npairs, kernels.PAIR_BLOCK)
    lo, hi = _share(n_pair_blocks, t, T)
    for b in range(lo, hi):
        par.pair_sums[b] = kernels.pair_block(pos, arc, L, pairs, table, npairs, params, b)
    team.barrier(par.sync, T)
    N = force.shape[0]
    n = n_blocks(N, PARTICLE_BLOCK)
    start, entry, sign = par.index
    lo, hi = _share(n, t, T)
    for b in range(lo, hi):
        p_lo, p_hi = block(b, N, PARTICLE_BLOCK)
        kernels.gather_forces(table, start, entry, sign, force, arc, p_lo, p_hi)
        s = _sums(force, vel, inv_inertia, u, p_lo, p_hi)
        for k in range(len(s)):
            par.particle_sums[b, k] = s[k]
    team.barrier(par.sync, T)
    V = 0.0
    for b in range(n_pair_blocks):
        V += par.pair_sums[b]
    return V, _with_kinetic(_block_sums(par.particle_sums, n), inv_inertia)


@nb.njit(cache=True, inline="always")
def _index(pairs, npairs, par):
    """Fill the parallel engine's ``PairIndex`` after a build (nothing for the serial
    engine, nor for a team of one thread, which scatters the forces as the serial one)."""
    if par is not None and par.threads > 1:
        start, entry, sign = par.index
        index_pairs(pairs, npairs, start, entry, sign)


@nb.njit(cache=True, inline="always")
def _build(t, T, pos, rad, L, nbr, par):
    """Build the pair list (and the parallel engine's index, if the list holds every
    pair) and return its count: serially, or by member 0 of the team while the others
    wait at a barrier."""
    if par is None:
        return build_pairs(pos, rad, L, nbr.reach, nbr.skin, nbr.pairs, nbr.table, nbr.ref,
                           nbr.rank, nbr.angles)
    if t == 0:
        count = build_pairs(pos, rad, L, nbr.reach, nbr.skin, nbr.pairs, nbr.table, nbr.ref,
                            nbr.rank, nbr.angles)
        if count <= nbr.pairs.shape[0]:
            _index(nbr.pairs, count, par)
        par.shared[0] = count
    team.barrier(par.sync, T)
    return int(par.shared[0])


@nb.njit(cache=True, inline="always")
def _start(pos, u, arc, rad, L, nbr, npairs, scale, par):
    """Set ``arc`` = R_i u_i, and build the pair list if a particle has moved beyond
    ``displacement_limit`` since its build: returns (status, npairs, scale, limit)."""
    if u is not None:
        for i in range(pos.shape[0]):
            arc[i] = rad[i] * u[i]
    status = CONVERGED
    limit = displacement_limit(rad, nbr.reach, nbr.skin, scale)
    if limit <= 0.0 or max_displacement2(pos, nbr.ref, scale) > limit * limit:
        npairs = build_pairs(pos, rad, L, nbr.reach, nbr.skin, nbr.pairs, nbr.table, nbr.ref,
                             nbr.rank, nbr.angles)
        scale, limit = 1.0, 0.5 * nbr.skin
        if npairs > nbr.pairs.shape[0]:
            status = LIST_FULL
    if status == CONVERGED:
        _index(nbr.pairs, npairs, par)
    return status, npairs, scale, limit


@nb.njit(cache=True, inline="always")
def _started(t, T, pos, u, arc, rad, L, nbr, npairs, scale, par):
    """``_start``: serially, or by member 0 of the team, which tells the others."""
    if par is None:
        return _start(pos, u, arc, rad, L, nbr, npairs, scale, par)
    shared = par.shared
    if t == 0:
        shared[0], shared[1], shared[2], shared[3] = _start(pos, u, arc, rad, L, nbr, npairs,
                                                            scale, par)
    team.barrier(par.sync, T)
    return int(shared[0]), int(shared[1]), shared[2], shared[3]


@nb.njit(cache=True, inline="always")
def _particles(N, t, T, par):
    """The particles lo to hi - 1 that member t of the team of T moves (all, serially)."""
    if par is None:
        return 0, N
    lo, hi = _share(n_blocks(N, PARTICLE_BLOCK), t, T)
    return lo * PARTICLE_BLOCK, min(hi * PARTICLE_BLOCK, N)


@nb.njit(cache=True, inline="always")
def _step_back(pos, u, arc, rad, inv_rad, vel, dt, lo, hi):
    """x -= dt v / 2, v = 0 for particles lo to hi - 1: FIRE's half step back uphill."""
    for i in range(lo, hi):
        pos[i, 0] -= 0.5 * dt * vel[i, 0]
        pos[i, 1] -= 0.5 * dt * vel[i, 1]
        vel[i, 0] = 0.0
        vel[i, 1] = 0.0
        if u is not None:
            u[i] -= 0.5 * dt * vel[i, 2] * inv_rad[i]
            arc[i] = rad[i] * u[i]
            vel[i, 2] = 0.0


@nb.njit(cache=True, inline="always")
def _move(pos, u, arc, rad, inv_rad, vel, force, ref, scale, coef, lo, hi):
    """Kick, mix and drift particles lo to hi - 1 with ``coef`` = (keep, c_x, c_u, dt):
    v = keep v + c F (c_x for the centres, c_u for the arc lengths), x += dt v.
    Returns their largest |x_i - scale x_i^ref|^2."""
    keep, cx, cu, dt = coef
    moved2 = 0.0
    for i in range(lo, hi):
        vx = keep * vel[i, 0] + cx * force[i, 0]
        vy = keep * vel[i, 1] + cx * force[i, 1]
        vel[i, 0], vel[i, 1] = vx, vy
        pos[i, 0] += dt * vx
        pos[i, 1] += dt * vy
        if u is not None:
            vt = keep * vel[i, 2] + cu * force[i, 2]
            vel[i, 2] = vt
            u[i] += dt * vt * inv_rad[i]
            arc[i] = rad[i] * u[i]
        d2 = (pos[i, 0] - scale * ref[i, 0]) ** 2 + (pos[i, 1] - scale * ref[i, 1]) ** 2
        moved2 = max(moved2, d2)
    return moved2


@nb.njit(cache=True, inline="always")
def _moves(t, T, pos, u, arc, rad, inv_rad, vel, force, ref, scale, coef, par):
    """``_move`` of every particle; returns the largest move: serially, or by member t
    of the team of T, by blocks of ``PARTICLE_BLOCK`` into ``par.moved``, and after a
    barrier the largest of all blocks."""
    N = pos.shape[0]
    if par is None:
        return _move(pos, u, arc, rad, inv_rad, vel, force, ref, scale, coef, 0, N)
    n = n_blocks(N, PARTICLE_BLOCK)
    lo, hi = _share(n, t, T)
    for b in range(lo, hi):
        p_lo, p_hi = block(b, N, PARTICLE_BLOCK)
        par.moved[b] = _move(pos, u, arc, rad, inv_rad, vel, force, ref, scale, coef, p_lo, p_hi)
    team.barrier(par.sync, T)
    moved2 = 0.0
    for b in range(n):
        moved2 = max(moved2, par.moved[b])
    return moved2


@nb.njit(cache=True)
def fire_loop(pos, u, arc, rad, inv_rad, L, params, nbr, vel, force, state, c, par):
    """Run FIRE 2.0 until convergence, the cap, a full pair list or V + K < floor.

    One step: adapt dt and alpha from P = F.v (on P <= 0 step back by dt v / 2 and
    stop), kick v += dt a, mix v = (1 - alpha) v + alpha |v| F / |F|, drift
    x += dt v.  Kick and mix are one pass, with |v + dt a|^2 from the sums of
    ``_residual_power``.
    The pair list ``nbr`` (``system.Neighbours``) is rebuilt whenever a particle has
    moved beyond ``neighbours.displacement_limit`` since the build (also before the
    first step).  ``state`` (``FireState``) is where the loop starts, and the state it
    stopped in is returned with the status, so a call interrupted by a full list
    resumes exactly; ``state.scale`` is the pair list's rescaling since its build.
    ``c`` (``FireConstants``): FIRE also stops (BELOW_FLOOR) once V + K < c.floor, K
    the kinetic energy (FIRE never raises V + K, up to the integration error).
    ``vel[:, 2]`` is the arc-length velocity R_i du_i/dt; ``arc`` holds R_i u_i, set from
    ``u`` here and after every move, for the kernel.  ``u`` and ``arc`` None
    (frictionless disks) compile a loop over the translations alone (numba prunes the
    ``is None`` branches), with the angles fixed.  ``par`` None runs the serial engine;
    ``Blocks`` the parallel one: a team of ``par.threads`` members, one per thread, in one
    parallel loop for the whole call (``_team_fire``), which share the passes over the
    pairs and the particles by fixed blocks, meet at barriers between them and take every
    sum in block order, so that the result has the same bits on any number of threads;
    with ``par.threads`` 1 it runs on this thread, with the serial kernels and the sums in
    the team's blocks (``_evaluate``).  Returns (status code, FireState).
    """
    if par is None or par.threads == 1:
        return _fire(0, 1, pos, u, arc, rad, inv_rad, L, params, nbr, vel, force, state, c, par)
    return _team_fire(pos, u, arc, rad, inv_rad, L, params, nbr, vel, force, state, c, par)


@nb.njit(cache=True, parallel=True)
def _team_fire(pos, u, arc, rad, inv_rad, L, params, nbr, vel, force, state, c, par):
    """``_fire`` by a team of ``par.threads`` members, a parallel loop of one
    iteration per thread that lasts the whole minimisation (``team``); by one member on
    this thread if the gate calls the team off.  Every member takes the same decisions
    from the same block sums; member 0 keeps the result in ``par.out``."""
    T = par.threads
    par.sync[:] = 0
    start, entry, sign = par.index      # a parallel loop takes tuples of arrays, not of tuples
    pair_sums, particle_sums, moved = par.pair_sums, par.particle_sums, par.moved
    sync, shared, out = par.sync, par.shared, par.out
    for t in nb.prange(T):
        if team.gate(sync, T):
            member = Blocks(PairIndex(start, entry, sign), pair_sums, particle_sums, moved,
                            sync, shared, out, T)
            result = _fire(t, T, pos, u, arc, rad, inv_rad, L, params, nbr, vel, force, state,
                           c, member)
            if t == 0:
                _keep(out, result)
    if par.sync[team.VERDICT] != team.GO:
        par.sync[:] = 0
        _keep(par.out, _fire(0, 1, pos, u, arc, rad, inv_rad, L, params, nbr, vel, force,
                             state, c, par))
    out = par.out
    return int(out[0]), FireState(out[1], out[2], out[3], out[4], out[5], out[6], out[7],
                                  out[8])


@nb.njit(cache=True, inline="always")
def _keep(out, result):
    """Write ``_fire``'s (status, FireState) into ``out`` (9 numbers)."""
    status, fs = result
    out[0] = status
    for k in range(8):
        out[k + 1] = fs[k]


@nb.njit(cache=True)
def _fire(t, T, pos, u, arc, rad, inv_rad, L, params, nbr, vel, force, state, c, par):
    """``fire_loop`` as member t of a team of T (``par`` not None), or serially (t = 0,
    T = 1, ``par`` None).  The members share the passes over pairs and particles by blocks
    and meet at barriers between them; the decisions (convergence, dt, alpha, mixing,
    rebuilds) depend only on block sums that every member adds in the same order."""
    tol, max_iter, dt_max, dt_min = c.tol, c.max_iter, c.dt_max, c.dt_min
    n_delay, f_inc, f_dec, a0, f_alpha = c.n_delay, c.f_inc, c.f_dec, c.alpha_start, c.f_alpha
    inv_inertia, floor = c.inv_inertia, c.floor
    pairs, table, ref, skin = nbr.pairs, nbr.table, nbr.ref, nbr.skin
    dt, alpha, n_pos, it = state.dt, state.alpha, state.n_pos, state.iterations
    N = pos.shape[0]
    lo, hi = _particles(N, t, T, par)
    status, npairs, scale, limit = _started(t, T, pos, u, arc, rad, L, nbr, int(state.npairs),
                                            state.scale, par)
    if status == CONVERGED:
        V, sums = _evaluate(t, T, pos, u, arc, L, params, pairs, table, npairs, vel, force,
                            inv_inertia, par)
    else:
        V, sums = math.inf, _residual_power(force, vel, inv_inertia, u)
    res, ff, P, vv, av, aa, K = sums
    limit2 = limit * limit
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
            _step_back(pos, u, arc, rad, inv_rad, vel, dt, lo, hi)
            vv, av = 0.0, 0.0
        kicked2 = vv + 2.0 * dt * av + dt * dt * aa          # |v + dt a|^2
        mix = alpha * math.sqrt(max(kicked2, 0.0) / ff) if ff > 0.0 else 0.0
        keep = 1.0 - alpha
        cx = keep * dt + mix
        cu = keep * dt * inv_inertia + mix
        coef = (keep, cx, cu, dt)
        moved2 = _moves(t, T, pos, u, arc, rad, inv_rad, vel, force, ref, scale, coef, par)
        it += 1
        if moved2 > limit2:
            npairs = _build(t, T, pos, rad, L, nbr, par)
            scale, limit2 = 1.0, 0.25 * skin * skin
            if npairs > pairs.shape[0]:
                status = LIST_FULL
                break
        V, sums = _evaluate(t, T, pos, u, arc, L, params, pairs, table, npairs, vel, force,
                            inv_inertia, par)
        res, ff, P, vv, av, aa, K = sums
    return status, FireState(dt, alpha, n_pos, it, float(npairs), V, res, scale)


class Fire:
    """The FIRE minimiser: ``Fire(params).minimise(system, surface, floor)``."""

    name: ClassVar[str] = "fire"

    def __init__(self, params: FireParams = FireParams()):
        self.params = params

    def dt_limit(self, surface: Surface, r_min: float) -> float:
        """dt_max / sqrt(k / k_0), k / k_0 = ``surface.stiffness(h_ref, r_min)``."""
        if surface.smooth:
            return self.params.dt_max
        return self.params.dt_max / math.sqrt(surface.stiffness(self.params.h_ref, r_min))

    def blocks(self, system: System) -> Blocks | None:
        """The parallel engine's buffers for ``system`` if N >= ``parallel_from``
        (None: the serial engine), sized for its pair list as it is now, for a team of
        numba's threads but at most one member per ``MEMBER_PARTICLES`` disks."""
        if not 0 < self.params.parallel_from <= system.N:
            return None
        blocks = n_blocks(system.N, PARTICLE_BLOCK)
        members = min(nb.get_num_threads(), max(1, system.N // MEMBER_PARTICLES))
        return Blocks(system.plist.index(),
                      np.zeros(n_blocks(len(system.plist.pairs), kernels.PAIR_BLOCK)),
                      np.zeros((blocks, 7)), np.zeros(blocks),
                      np.zeros(team.SYNC, np.int64), np.zeros(4), np.zeros(9), members)

    def constants(self, surface: Surface, system: System, floor: float) -> FireConstants:
        p = self.params
        dt_max = self.dt_limit(surface, float(system.radii.min()))
        return FireConstants(p.tol, float(p.max_iter), dt_max, min(p.dt_min, dt_max),
                             float(p.n_delay), p.f_inc, p.f_dec, p.alpha_start, p.f_alpha,
                             1.0 / p.inertia, floor)

    def minimise(self, system: System, surface: Surface, floor: float = 0.0,
                 confirm: bool | None = None) -> MinimiseResult:
        """Minimise V from the system's state, velocities from rest.

        Args:
            floor: with floor > 0, stop (BELOW_FLOOR, not converged) as soon as
                V + K < floor, K the kinetic energy: FIRE's mixing keeps |v| and its
                resets only remove kinetic energy, so V + K never rises (up to the
                integration error) and the minimum it would reach lies below the floor.
            confirm: (default: for rough surfaces) confirm a minimum on a freshly built
                pair list, with wrapped positions and angles straight from atan2, as
                ``model.evaluate`` sees it; FIRE goes on from there in the rare case that
                the rounding of the angle series or of the images mattered.
        """
        system.prepare(surface)
        rough = not surface.smooth
        confirm = rough if confirm is None else confirm
        c = self.constants(surface, system, floor)
        params = surface.params
        state = FireState(min(self.params.dt_start, c.dt_max), self.params.alpha_start, 0.0,
                          0.0, 0.0, 0.0, 0.0, 1.0)
        system.vel.fill(0.0)
        u, arc = (system.u, system.arc) if rough else (None, None)

        def loop():
            nonlocal state
            state = state._replace(npairs=float(system.plist.count), scale=system.plist.scale)
            status, state = fire_loop(system.pos, u, arc, system.radii, system.inv_rad, system.L,
                                      params, system.neighbours(), system.vel, system.force,
                                      state, c, self.blocks(system))
            return status, int(state.npairs), state.scale

        while True:
            status = system.run(loop)
            if status == CONVERGED and confirm and not system.fresh():
                system.rebuild()
                continue
            return MinimiseResult(Status(status), int(state.iterations), 0, float(state.energy),
                                  float(state.max_residual))
