"""Damped molecular dynamics as a relaxation of the rough models (``minimiser = "md"``).

The Coulomb baseline's integrator (``coulomb.md_loop``) on a ``System``: the same pair list
and pair kernels as FIRE (``kernels.energy_forces``), which give the forces F_i and the
generalised forces G_i = tau_i / R_i on the arc lengths s_i = R_i u_i.  Units as the Coulomb
model: k_n = 1 (V = sum h^2 / 2), masses m_i = pi R_i^2 (unit areal density), moments of
inertia I_i = m_i R_i^2 / 2.  In the coordinates (x_i, y_i, s_i) that FIRE integrates
(``vel[:, 2]`` = v_s = R_i omega_i) the rotation has the mass I_i / R_i^2 = m_i / 2, so
K = sum (m v^2 + I omega^2) / 2 = sum m (v_x^2 + v_y^2 + v_s^2 / 2) / 2.

Damping: the force -b v_i on the translations and the torque -b_r R_i^2 omega_i on the
rotations, i.e. the force -b_r v_s on s_i; rates g = b / m (translations) and
g = b_r / (m / 2) = 2 b_r / m (rotations), as in ``coulomb``.  Cundall's local damping turns
each generalised force component F into F - alpha |F| sign(v).  Velocity Verlet with the
damping of the second half-kick taken implicitly (``coulomb`` module docstring):

    v(t + dt/2) = (1 - g dt/2) v(t) + (dt / 2M) F_d(t)           (M = m, m, m/2)
    x(t + dt)   = x(t) + dt v(t + dt/2)                           (u += dt v_s / R)
    v(t + dt)   = [v(t + dt/2) + (dt / 2M) F_d(t + dt)] / (1 + g dt/2)

Without damping (b = b_r = alpha = 0) the energy V + K is conserved to O(dt^2).

Stopping rule (the Coulomb model's): a relaxation starts at rest and converges when the
largest kinetic energy of one disk, max_i K_i, is below ``ke_tol`` after at least
``min_md_steps`` steps; it stops early (BELOW_FLOOR) once V + K < floor (damping only removes
energy, so the state it would reach lies below the floor); it fails at ``max_md_steps``
(MAX_ITER).  The compiled loop returns to Python every ``BATCH_STEPS`` steps, so that Ctrl-C
and SIGTERM are honoured (``System.run``, ``interrupts.deferred``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np

from . import checks, kernels
from .fire import _start
from .neighbours import build_pairs
from .result import BELOW_FLOOR, CONVERGED, LIST_FULL, MAX_ITER, NOT_FINITE, MinimiseResult, Status
from .system import System

BATCH_STEPS = 100_000      # MD steps per compiled call (a few tenths of a second at N = 128)
BATCH = -1                 # the loop's status for "batch done, not stopped"
H_REF = 4e-5               # overlap at which a profile's curvature enters the stiffness
                           # (``Surface.stiffness``; FireParams.h_ref's default)
V_TINY = 1e-150            # |v| below this is set to 0 (``coulomb._kick_energy``: subnormals)

# st: steps, pair count, list scale, phase (1: drifted, forces pending), V, K, max K_i
ST_STEPS, ST_COUNT, ST_SCALE, ST_PHASE, ST_V, ST_K, ST_KMAX = range(7)


@dataclass(frozen=True)
class MdParams:
    """Damped MD of a rough model: the Coulomb model's integrator and defaults.

    damping       -- b: viscous force -b v_i on the translations, >= 0
    damping_rot   -- b_r: torque -b_r R_i^2 omega_i on the rotations, >= 0
    local_damping -- alpha in [0, 1): Cundall's local damping F -> F - alpha |F| sign(v)
    dt            -- MD time step (units k_n = 1, m_i = pi R_i^2), > 0
    ke_tol        -- converged when max_i (m v_i^2 + I omega_i^2) / 2 < ke_tol, > 0
    min_md_steps  -- steps of a relaxation before ke_tol is tested, >= 0
    max_md_steps  -- step cap of one relaxation (status MAX_ITER), >= 1

    ``check_size`` refuses a time step or damping beyond the integrator's stability range
    for the lightest disk (called by ``protocol.check_jam`` and at the start of a relaxation).
    """

    damping: float = 0.05
    damping_rot: float = 0.05
    local_damping: float = 0.0
    dt: float = 0.1
    ke_tol: float = 1e-20
    min_md_steps: int = 200
    max_md_steps: int = 10_000_000

    CHECKS: ClassVar[dict] = {
        "damping": checks.number(lo=0.0), "damping_rot": checks.number(lo=0.0),
        "local_damping": checks.number(lo=0.0, hi=1.0, hi_open=True),
        "dt": checks.number(lo=0.0, lo_open=True), "ke_tol": checks.number(lo=0.0, lo_open=True),
        "min_md_steps": checks.integer(lo=0), "max_md_steps": checks.integer(lo=1)}
    HELP: ClassVar[dict] = {
        "damping": "viscous damping b of the translations",
        "damping_rot": "damping b_r of the rotations (torque -b_r R_i^2 omega_i)",
        "local_damping": "Cundall's local damping alpha in [0, 1)", "dt": "MD time step",
        "ke_tol": "converged when the largest kinetic energy of a disk is below this",
        "min_md_steps": "steps of a relaxation before ke_tol is tested",
        "max_md_steps": "step cap of one relaxation"}

    def __post_init__(self):
        checks.validate(self)

    def check_size(self, radius_small: float, stiffness: float = 1.0) -> None:
        """Refuse (ValueError naming the parameter) options beyond the stable range for the
        lightest disk, with the stiffest contact mode ``stiffness`` k / k_n
        (``md_stiffness``): ``checks.md_step``, the limits of the Coulomb model's MD."""
        checks.md_step(self.dt, self.damping, self.damping_rot, radius_small, stiffness,
                       "k")


def md_stiffness(surface, radius_small: float) -> float:
    """The stiffest contact mode k / k_n of ``surface`` (1 for smooth disks, else
    ``Surface.stiffness(H_REF, radius_small)``), for ``MdParams.check_size``."""
    if surface.smooth:
        return 1.0
    return float(surface.stiffness(H_REF, radius_small))


# ---------------------------------------------------------------- compiled loop

@nb.njit(cache=True, inline="always")
def _local(f, v, alpha):
    """f - alpha |f| sign(v): Cundall's local damping of a force component (``coulomb``)."""
    if alpha == 0.0 or v == 0.0:
        return f
    return f - alpha * abs(f) * math.copysign(1.0, v)


@nb.njit(cache=True, inline="always")
def _kinetic(vel, mass, u):
    """(K, max_i K_i) of ``vel``; the rotations only with ``u`` (rough surfaces)."""
    K = 0.0
    k_max = 0.0
    for i in range(vel.shape[0]):
        k_i = mass[i, 0] * vel[i, 0] ** 2 + mass[i, 1] * vel[i, 1] ** 2
        if u is not None:
            k_i += mass[i, 2] * vel[i, 2] ** 2
        k_i *= 0.5
        K += k_i
        k_max = max(k_max, k_i)
    return K, k_max


@nb.njit(cache=True, inline="always")
def _second_kick(vel, force, half, div, mass, alpha, u):
    """v = (v + half F_d) div per coordinate; returns (K, max_i K_i).  A velocity below
    ``V_TINY`` becomes 0 (a damped rattler's subnormal velocities slow every step)."""
    K = 0.0
    k_max = 0.0
    n = 3 if u is not None else 2
    for i in range(vel.shape[0]):
        k_i = 0.0
        for a in range(n):
            v = (vel[i, a] + half[i, a] * _local(force[i, a], vel[i, a], alpha)) * div[i, a]
            if abs(v) < V_TINY:
                v = 0.0
            vel[i, a] = v
            k_i += mass[i, a] * v * v
        k_i *= 0.5
        K += k_i
        k_max = max(k_max, k_i)
    return K, k_max


@nb.njit(cache=True, inline="always")
def _first_kick_drift(pos, u, arc, rad, inv_rad, vel, force, half, keep, alpha, dt, ref, scale):
    """v = keep v + half F_d, then x += dt v (u += dt v_s / R, arc = R u); returns the
    largest |x_i - scale x_i^ref|^2."""
    moved2 = 0.0
    for i in range(pos.shape[0]):
        for a in range(2):
            vel[i, a] = keep[i, a] * vel[i, a] + half[i, a] * _local(force[i, a], vel[i, a], alpha)
        pos[i, 0] += dt * vel[i, 0]
        pos[i, 1] += dt * vel[i, 1]
        if u is not None:
            vel[i, 2] = keep[i, 2] * vel[i, 2] + half[i, 2] * _local(force[i, 2], vel[i, 2], alpha)
            u[i] += dt * vel[i, 2] * inv_rad[i]
            arc[i] = rad[i] * u[i]
        d2 = (pos[i, 0] - scale * ref[i, 0]) ** 2 + (pos[i, 1] - scale * ref[i, 1]) ** 2
        moved2 = max(moved2, d2)
    return moved2


@nb.njit(cache=True)
def md_loop(pos, u, arc, rad, inv_rad, L, params, nbr, vel, force, half, keep, div, mass, st, c):
    """Damped velocity Verlet (module docstring) until a stopping rule, a full pair list
    (LIST_FULL) or the end of the batch (BATCH); returns the status.

    ``c = [dt, ke_tol, min_md_steps, max_md_steps, floor, alpha, batch_end]``; per particle
    and coordinate (x, y, s): ``half`` = dt / 2M, ``keep`` = 1 - g dt / 2,
    ``div`` = 1 / (1 + g dt / 2), ``mass`` = M (m, m, m / 2).  ``st`` (``ST_*``) is read and
    written: phase 1 means "drifted, forces pending", so that a call stopped by a full list
    resumes exactly once the caller has rebuilt the list (``System.run``).  The call starts
    by evaluating the forces at the current state (``force`` then holds F(t) for the first
    half-kick).  ``u`` and ``arc`` None (smooth disks): the translations alone.
    """
    dt, ke_tol, min_steps, max_steps, floor, alpha, batch_end = (c[0], c[1], c[2], c[3], c[4],
                                                                 c[5], c[6])
    pairs, table, ref, skin = nbr.pairs, nbr.table, nbr.ref, nbr.skin
    steps, phase = st[ST_STEPS], st[ST_PHASE]
    V, K, k_max = st[ST_V], st[ST_K], st[ST_KMAX]
    status, npairs, scale, limit = _start(pos, u, arc, rad, L, nbr, int(st[ST_COUNT]),
                                          st[ST_SCALE], None)
    if status == CONVERGED:
        V = kernels.energy_forces(pos, arc, L, pairs, table, npairs, params, force)
        if phase == 1.0:
            K, k_max = _second_kick(vel, force, half, div, mass, alpha, u)
            steps += 1.0
            phase = 0.0
        else:
            K, k_max = _kinetic(vel, mass, u)
    limit2 = limit * limit
    while status == CONVERGED:
        if not (math.isfinite(V) and math.isfinite(K)):
            status = NOT_FINITE
            break
        if steps >= min_steps and k_max < ke_tol:
            break
        if V + K < floor:
            status = BELOW_FLOOR
            break
        if steps >= max_steps:
            status = MAX_ITER
            break
        if steps >= batch_end:
            status = BATCH
            break
        moved2 = _first_kick_drift(pos, u, arc, rad, inv_rad, vel, force, half, keep, alpha,
                                   dt, ref, scale)
        phase = 1.0
        if moved2 > limit2:
            npairs = build_pairs(pos, rad, L, nbr.reach, skin, pairs, table, ref, nbr.rank,
                                 nbr.angles)
            scale, limit2 = 1.0, 0.25 * skin * skin
            if npairs > pairs.shape[0]:
                status = LIST_FULL
                break
        V = kernels.energy_forces(pos, arc, L, pairs, table, npairs, params, force)
        K, k_max = _second_kick(vel, force, half, div, mass, alpha, u)
        steps += 1.0
        phase = 0.0
    st[ST_STEPS], st[ST_COUNT], st[ST_SCALE], st[ST_PHASE] = steps, npairs, scale, phase
    st[ST_V], st[ST_K], st[ST_KMAX] = V, K, k_max
    return status


# ---------------------------------------------------------------- the minimiser

class DampedMd:
    """Damped MD on a ``System``: ``DampedMd(params).minimise(system, surface, floor)``, the
    ``Fire``/``Lbfgs`` interface; results count ``md_steps``."""

    name: ClassVar[str] = "md"

    def __init__(self, params: MdParams = MdParams()):
        checks.kind("md", params, MdParams, "an MdParams")
        self.params = params

    def coefficients(self, system: System):
        """(half, keep, div, mass), each (N, 3), for the coordinates (x, y, s)."""
        p = self.params
        m = math.pi * system.radii ** 2
        mass = np.column_stack([m, m, 0.5 * m])
        g = np.column_stack([p.damping / m, p.damping / m, 2.0 * p.damping_rot / m])
        half = p.dt / (2.0 * mass)
        return half, 1.0 - 0.5 * g * p.dt, 1.0 / (1.0 + 0.5 * g * p.dt), mass

    def minimise(self, system: System, surface, floor: float = 0.0,
                 confirm: bool | None = None) -> MinimiseResult:
        """Relax from rest by damped MD until the stopping rule (module docstring).

        ``floor``: stop (BELOW_FLOOR) once V + K < floor.  ``confirm`` (default: for rough
        surfaces): re-evaluate a converged state on a freshly built pair list, so that the
        energy and residual are those ``model.evaluate`` sees (the rule, on K, is then
        tested again: it holds unless the rounding moved the forces).
        """
        p = self.params
        return self._integrate(system, surface, floor, p.ke_tol, p.min_md_steps,
                               p.max_md_steps, confirm, at_rest=True)

    def run(self, system: System, surface, steps: int) -> MinimiseResult:
        """Integrate exactly ``steps`` MD steps from the system's positions and velocities
        ``vel`` (no stopping rule: status MAX_ITER)."""
        return self._integrate(system, surface, -math.inf, -1.0, steps, steps, False,
                               at_rest=False)

    def _integrate(self, system, surface, floor, ke_tol, min_steps, max_steps, confirm,
                   at_rest) -> MinimiseResult:
        system.prepare(surface)
        p = self.params
        p.check_size(float(system.radii.min()), md_stiffness(surface, float(system.radii.min())))
        rough = not surface.smooth
        confirm = rough if confirm is None else confirm
        params = surface.params
        half, keep, div, mass = self.coefficients(system)
        if at_rest:
            system.vel.fill(0.0)
        if not rough:
            system.vel[:, 2] = 0.0
        u, arc = (system.u, system.arc) if rough else (None, None)
        st = np.zeros(7)
        end = [0.0]

        def loop():
            st[ST_COUNT], st[ST_SCALE] = system.plist.count, system.plist.scale
            c = np.array([p.dt, ke_tol, min_steps, max_steps, floor, p.local_damping, end[0]])
            status = md_loop(system.pos, u, arc, system.radii, system.inv_rad, system.L, params,
                             system.neighbours(), system.vel, system.force, half, keep, div,
                             mass, st, c)
            return status, int(st[ST_COUNT]), float(st[ST_SCALE])

        while True:
            end[0] = st[ST_STEPS] + BATCH_STEPS
            status = system.run(loop)
            if status == BATCH:
                continue
            if status == CONVERGED and confirm and not system.fresh():
                system.rebuild()
                continue
            break
        residual = float(np.max(np.sum(system.force ** 2, axis=1)))
        return MinimiseResult(Status(status), 0, 0, float(st[ST_V]), residual,
                              int(st[ST_STEPS]))
