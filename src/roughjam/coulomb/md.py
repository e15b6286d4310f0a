"""The Coulomb model's integrator, compiled: damped velocity Verlet until a stopping rule.

Viscous damping, the force -b v_i on the translations and the torque -b_r R_i^2 omega_i on
the rotations, with the damping of the second half-kick taken implicitly (g = b/m, 2 b_r/m):

    v(t + dt/2) = (1 - g dt/2) v(t) + (dt/2m) F(t)
    x(t + dt) = x(t) + dt v(t + dt/2);  xi += dt v_t(t + dt/2), clipped at x(t + dt)
    v(t + dt) = [v(t + dt/2) + (dt/2m) F(t + dt)] / (1 + g dt/2).

``md_loop`` takes the disks (``Disks``), the pair list (``SpringList``), where the loop is
(``MdState``) and its constants (``MdConstants``), and returns the status with the state
it stopped in, as ``fire.fire_loop`` does.
"""
from __future__ import annotations

import math
from collections import namedtuple

import numba as nb

from ..neighbours import displacement_limit
from ..result import BELOW_FLOOR, CONVERGED, LIST_FULL, MAX_ITER, NOT_FINITE
from .kernels import add_contact_forces
from .pairlist import rebuild

MdState = namedtuple("MdState", "steps count scale phase saved V_n V_t K K_max")
MdState.__doc__ = """Where an MD loop is (all float64): steps taken, the pair count, the
list's rescaling since its build, the phase (1: drifted, forces pending), the number of
states saved by the last rebuild, V_n, V_t, K and max_i K_i."""
MdConstants = namedtuple("MdConstants", "mu k_t dt ke_tol min_md_steps max_md_steps floor "
                                        "local_damping")
MdConstants.__doc__ = """The constants of one MD loop (float64): the model's mu, k_t, dt,
the stopping rules (ke_tol, min_md_steps, max_md_steps, floor: E < floor) and Cundall's
local damping alpha."""
Disks = namedtuple("Disks", "pos u vel force rad half keep div mass")
Disks.__doc__ = """The disks as the MD loop takes them, N x 3 per coordinate (x, y,
rotation) where not said: positions (N x 2), angles (N), velocities (v_x, v_y, omega),
forces (F_x, F_y, tau), radii (N), ``half`` = dt / 2m (dt / 2I), ``keep`` = 1 - g dt / 2,
``div`` = 1 / (1 + g dt / 2) and ``mass`` = m (I)."""
SpringList = namedtuple("SpringList", "pairs table ref rank skin xi keys saved")
SpringList.__doc__ = """The pair list as the MD loop takes it (``pairlist``): pairs sorted by
key, their table, the positions at the build, the orientation ``rank``, the skin (length),
the springs xi of the pairs, and the buffers (keys, xi) in which a rebuild saves them."""


V_TINY = 1e-150


@nb.njit(cache=True, inline="always")
def _local(f, v, alpha):
    """f - alpha |f| sign(v): Cundall's local damping of a force component (removes power)."""
    if alpha == 0.0 or v == 0.0:
        return f
    return f - alpha * abs(f) * math.copysign(1.0, v)


@nb.njit(cache=True)
def _kick_energy(vel, force, half, div, mass, alpha):
    """Second half-kick v = (v + half F_d) div; returns (K, max_i K_i).

    F_d = F - alpha |F| sign(v) per coordinate (Cundall's local damping, alpha = 0: none),
    v the velocity of the middle of the step.

    A velocity below ``V_TINY`` is set to 0: the velocity of a free disk (a rattler) decays
    geometrically under damping, and once v^2 (then v) is a subnormal number every
    operation on it is many times slower (an N = 128 jam ran at 6.8 instead of ~2 us per
    step); its kinetic energy, < 1e-300, is far below any stopping rule.
    """
    K = 0.0
    k_max = 0.0
    for i in range(vel.shape[0]):
        k_i = 0.0
        for a in range(3):
            v = (vel[i, a] + half[i, a] * _local(force[i, a], vel[i, a], alpha)) * div[i, a]
            if abs(v) < V_TINY:
                v = 0.0
            vel[i, a] = v
            k_i += mass[i, a] * v * v
        k_i *= 0.5
        K += k_i
        k_max = max(k_max, k_i)
    return K, k_max


@nb.njit(cache=True)
def md_loop(disks, L, springs, state, c):
    """Damped velocity Verlet (module docstring) until a stopping rule; (status, MdState).

    ``disks`` (``Disks``) and ``springs`` (``SpringList``) are changed in place; ``state``
    (``MdState``) is where the loop starts and the state it stopped in is returned, so
    that a call interrupted by a full list (LIST_FULL, ``saved`` states kept in
    ``springs``' buffers) resumes exactly once the caller has enlarged the list and
    rebuilt it from the saved state.  In phase 0 ``force`` and the state's energies must
    be those of the disks.  ``c`` (``MdConstants``): it stops when max_i K_i < ke_tol
    after min_md_steps steps (CONVERGED), once V_n + V_t + K < floor (BELOW_FLOOR), at
    max_md_steps (MAX_ITER), or on a non-finite energy (NOT_FINITE); alpha =
    c.local_damping is Cundall's local damping (``_local``).
    """
    pos, u, vel, force, rad = disks.pos, disks.u, disks.vel, disks.force, disks.rad
    half, keep, div, mass = disks.half, disks.keep, disks.div, disks.mass
    pairs, table, ref, rank, skin = (springs.pairs, springs.table, springs.ref, springs.rank,
                                     springs.skin)
    xi, keys, saved = springs.xi, springs.keys, springs.saved
    mu, k_t, dt, ke_tol, floor, alpha = c.mu, c.k_t, c.dt, c.ke_tol, c.floor, c.local_damping
    min_md_steps, max_md_steps = c.min_md_steps, c.max_md_steps
    N = pos.shape[0]
    steps, npairs, scale, phase = int(state.steps), int(state.count), state.scale, state.phase
    V_n, V_t, K, k_max, n_saved = state.V_n, state.V_t, state.K, state.K_max, state.saved
    limit = displacement_limit(rad, 1.0, skin, scale)
    limit2 = limit * limit if limit > 0.0 else -1.0
    status = CONVERGED
    while True:
        if phase == 0.0:
            if not (math.isfinite(V_n) and math.isfinite(K)):
                status = NOT_FINITE
                break
            if steps >= min_md_steps and k_max < ke_tol:
                break
            if V_n + V_t + K < floor:
                status = BELOW_FLOOR
                break
            if steps >= max_md_steps:
                status = MAX_ITER
                break
            moved2 = 0.0
            for i in range(N):
                for a in range(3):
                    vel[i, a] = keep[i, a] * vel[i, a] + half[i, a] * _local(force[i, a],
                                                                             vel[i, a], alpha)
                    force[i, a] = 0.0
                pos[i, 0] += dt * vel[i, 0]
                pos[i, 1] += dt * vel[i, 1]
                u[i] += dt * vel[i, 2]
                d2 = (pos[i, 0] - scale * ref[i, 0]) ** 2 + (pos[i, 1] - scale * ref[i, 1]) ** 2
                moved2 = max(moved2, d2)
            phase = 1.0
            if moved2 > limit2:
                npairs, kept = rebuild(pos, rad, L, skin, pairs, table, ref, rank, xi, npairs,
                                       keys, saved)
                scale, limit2 = 1.0, 0.25 * skin * skin
                if npairs > pairs.shape[0]:
                    n_saved = float(kept)
                    status = LIST_FULL
                    break
        V_n, V_t = add_contact_forces(pos, vel, rad, L, pairs, table, npairs, xi, k_t, mu, dt,
                                      force)
        K, k_max = _kick_energy(vel, force, half, div, mass, alpha)
        phase = 0.0
        steps += 1
    return status, MdState(float(steps), float(npairs), scale, phase, n_saved, V_n, V_t, K,
                           k_max)
