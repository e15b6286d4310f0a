"""Energy minimisation over the 3N coordinates (x_i, y_i, u_i): FIRE, or L-BFGS.

FIRE 2.0 (Guenole et al., Comput. Mater. Sci. 175, 109584 (2020)) with the
semi-implicit Euler integrator and the half-step back on uphill motion.  The
translations have unit mass; the angle u_i has the inertia R_i^2, i.e. the arc
length s_i = R_i u_i moves with unit mass under the force tau_i / R_i.  With
this choice every coordinate has the same units and, for mu ~ 1, comparable
stiffness, and FIRE's power F.v and the mixing are those of the arc lengths.

Converged means max_i |F_i|^2 + (tau_i / R_i)^2 < tol.  ``Workspace.minimise``
runs FIRE, or with ``method="lbfgs"`` L-BFGS (``lbfgs``) in the same coordinates,
handing over to FIRE when L-BFGS stalls or spends its evaluations.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numba as nb
import numpy as np

from . import kernels
from .lbfgs import BELOW_FLOOR, CONVERGED, LIST_FULL, MAX_ITER, NOT_FINITE, LbfgsParams, lbfgs_loop
from .model import Configuration, Surface, check_box
from .neighbours import PairList, build_pairs, displacement_limit, max_displacement2

MESSAGES = {CONVERGED: "converged", MAX_ITER: "iteration cap reached", LIST_FULL: "pair list full",
            NOT_FINITE: "non-finite energy or force",
            BELOW_FLOOR: "energy plus kinetic energy below the floor"}


@dataclass(frozen=True)
class FireParams:
    """Parameters of FIRE 2.0 (defaults tuned for harmonic contacts of unit stiffness).

    tol        -- convergence threshold on max_i |F_i|^2 + (tau_i/R_i)^2
    max_iter   -- iteration cap of one minimisation
    dt_start, dt_max, dt_min -- time steps: a minimisation starts at min(dt_start, the
                  dt_max limit), which its first step (at rest, P = 0) halves; a
                  protocol step starts from a nearly relaxed state, where the full
                  step is safe; dt_max is divided by sqrt(k / k_0), the
                  estimated stiffness of the stiffest mode relative to a normal contact,
                  k / k_0 = 1 + mu^2 + h_ref mu n / (2 pi eps R_min) (``dt_limit``)
    h_ref      -- the overlap at which the corner curvature of the profile is estimated
    inertia    -- moment of inertia of u_i in units of R_i^2 (unit mass of the arc length)
    n_delay    -- downhill steps before dt may grow
    f_inc, f_dec, alpha_start, f_alpha -- the usual FIRE constants
    skin       -- Verlet skin as a fraction of the smallest radius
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

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"{f.name} must be a finite number > 0 (got {v!r})")
        if not isinstance(self.max_iter, int) or not isinstance(self.n_delay, int):
            raise ValueError("max_iter and n_delay must be integers")
        if not self.dt_min <= self.dt_start <= self.dt_max:
            raise ValueError("time steps must satisfy dt_min <= dt_start <= dt_max")
        if not (self.f_inc > 1 and 0 < self.f_dec < 1 and 0 < self.f_alpha < 1
                and self.alpha_start < 1):
            raise ValueError("need f_inc > 1, 0 < f_dec < 1, 0 < f_alpha < 1, alpha_start < 1")


@dataclass(frozen=True)
class FireResult:
    """Outcome of one minimisation (compare scipy's OptimizeResult).

    converged    -- True iff max residual < tol
    status       -- CONVERGED, MAX_ITER, NOT_FINITE or BELOW_FLOOR (stopped early at
                    V + K < floor: not a minimum); ``message`` says which
    iterations   -- FIRE steps taken, plus the force evaluations of L-BFGS before them
    energy       -- final V_N
    max_residual -- final max_i |F_i|^2 + (tau_i / R_i)^2
    """

    converged: bool
    status: int
    message: str
    iterations: int
    energy: float
    max_residual: float


@nb.njit(cache=True)
def _residual_power(force, vel, inv_inertia, u):
    """One pass over the particles after a force evaluation.

    Returns max_i |F_i|^2 + (tau_i/R_i)^2 (the residual), |F|^2, P = F.v, |v|^2,
    a.v, |a|^2 and the kinetic energy K = sum_i (v_x^2 + v_y^2 + I v_s^2) / 2, where
    a = (F_x, F_y, tau_i / (R_i I)) is the acceleration and I = 1/``inv_inertia``;
    |v|^2, a.v and |a|^2 give |v + dt a|^2 for any dt without another pass.
    With ``u`` None (frictionless disks) the angles are left out, at compile time.
    """
    res = 0.0
    ff = 0.0
    P = 0.0
    vv = 0.0
    av = 0.0
    aa = 0.0
    vs2 = 0.0
    for i in range(force.shape[0]):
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
    K = 0.5 * (vv + (1.0 / inv_inertia - 1.0) * vs2)
    return res, ff, P, vv, av, aa, K


@nb.njit(cache=True)
def fire_loop(pos, u, arc, rad, inv_rad, L, params, reach, skin, pairs, table, ref, rank,
              angles, vel, force, st, c):
    """Run FIRE 2.0 until convergence, the cap, a full pair list or V + K < floor.

    One step: adapt dt and alpha from P = F.v (on P <= 0 step back by dt v / 2 and
    stop), kick v += dt a, mix v = (1 - alpha) v + alpha |v| F / |F|, drift
    x += dt v.  Kick and mix are one pass, with |v + dt a|^2 from the sums of
    ``_residual_power``.
    The pair list is rebuilt whenever a particle has moved beyond
    ``neighbours.displacement_limit`` since the build (also before the first step).
    ``st = [dt, alpha, n_pos, iterations, npairs, energy, max_residual, scale]`` is
    read and written, so a call interrupted by a full list resumes exactly; ``scale``
    is the pair list's rescaling since its build.
    ``c = [tol, max_iter, dt_max, dt_min, n_delay, f_inc, f_dec, alpha_start, f_alpha,
    1/inertia, floor]``: FIRE also stops (BELOW_FLOOR) once V + K < floor, K the
    kinetic energy (FIRE never raises V + K, up to the integration error).
    ``vel[:, 2]`` is the arc-length velocity R_i du_i/dt; ``arc`` holds R_i u_i, set from
    ``u`` here and after every move, for the kernel.  ``u`` and ``arc`` None
    (frictionless disks) compile a loop over the translations alone (numba prunes the
    ``is None`` branches), with the angles fixed.  Returns a status code.
    """
    tol, max_iter, dt_max, dt_min = c[0], c[1], c[2], c[3]
    n_delay, f_inc, f_dec, a0, f_alpha, inv_inertia = c[4], c[5], c[6], c[7], c[8], c[9]
    floor = c[10]
    dt, alpha, n_pos, it, npairs, scale = st[0], st[1], st[2], st[3], int(st[4]), st[7]
    N = pos.shape[0]
    if u is not None:
        for i in range(N):
            arc[i] = rad[i] * u[i]
    status = CONVERGED
    limit = displacement_limit(rad, reach, skin, scale)
    if limit <= 0.0 or max_displacement2(pos, ref, scale) > limit * limit:
        npairs = build_pairs(pos, rad, L, reach, skin, pairs, table, ref, rank, angles)
        scale, limit = 1.0, 0.5 * skin
        if npairs > pairs.shape[0]:
            status = LIST_FULL
    if status == CONVERGED:
        V = kernels.energy_forces(pos, arc, L, pairs, table, npairs, params, force)
    else:
        V = math.inf
    res, ff, P, vv, av, aa, K = _residual_power(force, vel, inv_inertia, u)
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
            for i in range(N):
                pos[i, 0] -= 0.5 * dt * vel[i, 0]
                pos[i, 1] -= 0.5 * dt * vel[i, 1]
                vel[i, 0] = 0.0
                vel[i, 1] = 0.0
                if u is not None:
                    u[i] -= 0.5 * dt * vel[i, 2] * inv_rad[i]
                    arc[i] = rad[i] * u[i]
                    vel[i, 2] = 0.0
            vv, av = 0.0, 0.0
        kicked2 = vv + 2.0 * dt * av + dt * dt * aa          # |v + dt a|^2
        mix = alpha * math.sqrt(max(kicked2, 0.0) / ff) if ff > 0.0 else 0.0
        keep = 1.0 - alpha
        cx = keep * dt + mix
        cu = keep * dt * inv_inertia + mix
        moved2 = 0.0
        for i in range(N):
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
        it += 1
        if moved2 > limit2:
            npairs = build_pairs(pos, rad, L, reach, skin, pairs, table, ref, rank, angles)
            scale, limit2 = 1.0, 0.25 * skin * skin
            if npairs > pairs.shape[0]:
                status = LIST_FULL
                break
        V = kernels.energy_forces(pos, arc, L, pairs, table, npairs, params, force)
        res, ff, P, vv, av, aa, K = _residual_power(force, vel, inv_inertia, u)
    st[0], st[1], st[2], st[3], st[4], st[5], st[6], st[7] = (dt, alpha, n_pos, it, npairs, V,
                                                              res, scale)
    return status


def cell_order(pos: np.ndarray, L: float, size: float) -> np.ndarray:
    """A permutation sorting particles by square cells of side >= ``size``, row by row."""
    nc = max(1, int(L / size))
    cell = np.floor(np.mod(pos, L) / L * nc).astype(np.int64).clip(0, nc - 1)
    return np.lexsort((cell[:, 1], cell[:, 0]))


class Workspace:
    """Mutable state of one system under minimisation and compression.

    Holds positions, angles, the pair list and FIRE's buffers, so that a
    protocol of thousands of minimisations allocates nothing per step.
    Internally the particles are stored in cell order (``order``), so that
    neighbours are close in memory; ``config`` gives them back in input order.
    """

    METHODS = ("fire", "lbfgs")

    def __init__(self, config: Configuration, surface: Surface, fire: FireParams = FireParams(),
                 lbfgs: LbfgsParams = LbfgsParams()):
        self.surface = surface
        self.fire = fire
        self.lbfgs = lbfgs
        self._lbfgs_work = None
        self.order = cell_order(config.positions, config.box_length, 2 * config.radii.max())
        self.radii = config.radii[self.order]
        self.pos = config.positions[self.order]
        self.u = config.angles[self.order]
        self.L = config.box_length
        self.skin = fire.skin * float(self.radii.min())
        self.reach = check_box(config, surface, self.skin)
        self.plist = PairList(config.N, self.reach, self.skin, rank=self.order,
                              angles=not surface.smooth)
        self.vel = np.zeros((config.N, 3))
        self.force = np.zeros((config.N, 3))          # F_x, F_y, tau_i / R_i
        self.inv_rad = 1.0 / self.radii
        self.arc = self.radii * self.u      # R_i u_i, kept by fire_loop on rough surfaces
        # the smallest side for which the minimum-image convention holds
        self.min_box_length = 2.0 * (2.0 * float(self.radii.max()) * self.reach + self.skin)
        self._constants = {}
        self._last = (None, None, None)
        self.plist.build(self.pos, self.radii, self.L)

    @property
    def config(self) -> Configuration:
        """The current state as a Configuration, particles in input order."""
        back = np.empty_like(self.order)
        back[self.order] = np.arange(len(self.order))
        return Configuration(self.pos[back], self.u[back], self.radii[back], self.L)

    @property
    def phi(self) -> float:
        return float(np.pi * np.sum(self.radii**2) / self.L**2)

    def set_box(self, L: float) -> None:
        """Rescale the box to side L, moving the centres affinely (angles unchanged).

        The pair list is kept (its ``scale`` records the rescaling); FIRE rebuilds it
        when the rescaling and the moves since the build have used up the skin.
        """
        lam = L / self.L
        self.pos *= lam
        self.plist.scale *= lam
        self.L = L

    def dt_limit(self, surface: Surface) -> float:
        """dt_max / sqrt(1 + mu^2 + h_ref mu n / (2 pi eps R_min)).

        A contact adds the stiffness 1 + (R f'/r)^2 <= 1 + mu^2 along x and, on
        a rounded corner of the profile, |h| |f''| / R = |h| mu n / (2 pi eps R)
        along the arc lengths; R_min is the smallest R_i + R_j.
        """
        s = surface
        if s.smooth:
            return self.fire.dt_max
        corner = self.fire.h_ref * s.mu * s.n / (2 * math.pi * s.eps * 2 * self.radii.min())
        return self.fire.dt_max / math.sqrt(1.0 + s.mu**2 + corner)

    def fire_constants(self, surface: Surface) -> tuple:
        """(FIRE's constants ``c``, the profile's parameters) for ``surface``.

        Computed once per (surface, FIRE parameters); the last pair is kept by identity,
        which a protocol step finds without hashing.
        """
        if surface is self._last[0] and self.fire is self._last[1]:
            return self._last[2]
        if 1.0 + surface.max_f > self.reach:
            raise ValueError(f"surface reaches beyond this workspace's pair range (max f = "
                             f"{surface.max_f:.3g}); make the Workspace with the roughest surface")
        key = (surface, self.fire)
        if key not in self._constants:
            self._constants[key] = (self._fire_constants(surface), surface.params)
        self._last = (surface, self.fire, self._constants[key])
        return self._last[2]

    def _fire_constants(self, surface: Surface) -> np.ndarray:
        fire = self.fire
        dt_max = self.dt_limit(surface)
        return np.array([fire.tol, fire.max_iter, dt_max, min(fire.dt_min, dt_max),
                         fire.n_delay, fire.f_inc, fire.f_dec, fire.alpha_start, fire.f_alpha,
                         1.0 / fire.inertia, 0.0])

    def minimise(self, surface: Surface | None = None, floor: float = 0.0,
                 confirm: bool | None = None, method: str = "fire") -> FireResult:
        """Minimise V from the current state with FIRE (velocities start at rest).

        With ``method="lbfgs"``, L-BFGS (``lbfgs.lbfgs_loop``) runs first; it stops
        below the floor (every step of it lowers V), or hands over to FIRE once it has
        converged (for the confirmation below), stalled or spent
        ``LbfgsParams.max_iter`` force evaluations.

        With ``floor`` > 0, FIRE stops (status BELOW_FLOOR, not converged) as soon
        as V + K < floor, K the kinetic energy: FIRE's mixing keeps |v| and its
        resets only remove kinetic energy, so V + K never rises (up to the
        integration error) and the minimum FIRE would reach lies below the floor.

        With ``confirm`` (default: for rough surfaces) a minimum is confirmed on a
        freshly built pair list, with wrapped positions and angles straight from
        atan2, as in ``model.evaluate``; FIRE goes on from there in the rare case
        that the rounding of the angle series or of the images mattered.
        """
        surface = surface or self.surface
        c, params = self.fire_constants(surface)
        rough = not surface.smooth
        confirm = rough if confirm is None else confirm
        if rough and not self.plist.angles:
            self.plist.angles = True
            self.plist.build(self.pos, self.radii, self.L)
        done = 0
        if method == "lbfgs":
            status, done, V, res = self._lbfgs(params, rough, floor)
            if status in (BELOW_FLOOR, NOT_FINITE):
                return FireResult(False, status, MESSAGES[status], done, V, res)
        elif method != "fire":
            raise ValueError(f"method must be one of {self.METHODS} (got {method!r})")
        c[10] = floor
        st = np.array([min(self.fire.dt_start, c[2]), self.fire.alpha_start, 0.0, 0.0,
                       self.plist.count, 0.0, 0.0, self.plist.scale])
        self.vel.fill(0.0)
        while True:
            status = fire_loop(self.pos, self.u if rough else None,
                               self.arc if rough else None, self.radii,
                               self.inv_rad, self.L, params, self.reach, self.skin,
                               self.plist.pairs, self.plist.table, self.plist.ref,
                               self.plist.rank, self.plist.angles, self.vel, self.force, st, c)
            if status == LIST_FULL or (status == CONVERGED and confirm and self._stale(st)):
                self.plist.build(self.pos, self.radii, self.L)
                st[4], st[7] = self.plist.count, 1.0
                continue
            break
        self.plist.count, self.plist.scale = int(st[4]), float(st[7])
        return FireResult(status == CONVERGED, status, MESSAGES[status], done + int(st[3]),
                          float(st[5]), float(st[6]))

    def _lbfgs(self, params, rough: bool, floor: float):
        """L-BFGS from the current state: (status, force evaluations, V, max residual)."""
        N, m = len(self.radii), self.lbfgs.memory
        if self._lbfgs_work is None:
            self._lbfgs_work = (np.zeros((m, N, 3)), np.zeros((m, N, 3)), np.zeros(m), np.zeros(m),
                                np.zeros((N, 3)), np.zeros((N, 3)), np.zeros((N, 3)))
            lb = self.lbfgs
            self._lbfgs_c = np.array([self.fire.tol, lb.max_iter, 0.0, lb.gamma0,
                                      lb.max_step * float(self.radii.min()), lb.c1])
        self._lbfgs_c[2] = floor
        st = np.array([0.0, self.plist.count, 0.0, 0.0, self.plist.scale])
        while True:
            status = lbfgs_loop(self.pos, self.u if rough else None, self.arc if rough else None,
                                self.radii, self.inv_rad, self.L, params, self.reach, self.skin,
                                self.plist.pairs, self.plist.table, self.plist.ref,
                                self.plist.rank, self.plist.angles, self.force,
                                *self._lbfgs_work, st, self._lbfgs_c)
            if status != LIST_FULL:
                break
            self.plist.build(self.pos, self.radii, self.L)
            st[1], st[4] = self.plist.count, 1.0
        self.plist.count, self.plist.scale = int(st[1]), float(st[4])
        return status, int(st[0]), float(st[2]), float(st[3])


    def _stale(self, st) -> bool:
        """True unless the pair list was built at exactly the current positions."""
        return st[7] != 1.0 or not np.array_equal(self.pos, self.plist.ref)


def minimise(config: Configuration, surface: Surface, fire: FireParams = FireParams(),
             method: str = "fire", lbfgs: LbfgsParams = LbfgsParams()):
    """Minimise V_N of ``config`` with FIRE (or L-BFGS, then FIRE: ``Workspace.minimise``);
    returns (FireResult, final Configuration)."""
    ws = Workspace(config, surface, fire, lbfgs)
    result = ws.minimise(method=method)
    return result, ws.config
