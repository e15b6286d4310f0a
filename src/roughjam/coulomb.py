"""The Coulomb-friction baseline: frictional disks relaxed by damped molecular dynamics.

Disks i, j (radii R_i, R_j, centres x_i, angles u_i, angular velocities omega_i) touch
when delta = R_i + R_j - r > 0, r = |x_j - x_i| (minimum image).  With n = (x_j - x_i)/r
and t = (-n_y, n_x), the contact carries

    normal:      f_n = k_n delta                        (k_n = 1: roughjam's harmonic repulsion)
    tangential:  f_t = -k_t xi,   d xi / dt = v_t,   |k_t xi| <= mu k_n delta   (Cundall-Strack)
    v_t = (v_j - v_i) . t - (R_i omega_i + R_j omega_j)   (slip of j on i at the contact point)

The force on j is f_n n + f_t t (minus that on i); the torques are tau_i = -R_i f_t and
tau_j = -R_j f_t.  xi is created at 0 when a contact forms, clipped to the Coulomb limit
(a contact at the clip is fully mobilised: it slides) and forgotten when the contact opens.
xi, f_n and f_t are symmetric under i <-> j.  mu = 0 clips xi to 0: harmonic disks exactly.

Masses m_i = pi R_i^2 (unit areal density), moments of inertia I_i = m_i R_i^2 / 2.
Energies: V_n = sum delta^2 / 2, V_t = sum k_t xi^2 / 2, K = sum (m v^2 + I omega^2) / 2.

Integrator (``md_loop``): velocity Verlet with viscous damping, the force -b v_i on the
translations and the torque -b_r R_i^2 omega_i on the rotations (the rim speed R_i omega_i
damped like a translation), the damping of the second half-kick taken implicitly:

    v(t + dt/2) = (1 - g dt/2) v(t) + (dt/2m) F(t)                  (g = b/m, 2 b_r/m)
    x(t + dt) = x(t) + dt v(t + dt/2);  xi += dt v_t(t + dt/2), clipped at x(t + dt)
                (v_t along t at x(t + dt/2), so that the energy balance is second order)
    v(t + dt) = [v(t + dt/2) + (dt/2m) F(t + dt)] / (1 + g dt/2).

Springs (below the clip) are conservative; damping and sliding only remove energy, so
E = V_n + V_t + K never rises (up to the integration error).

A relaxation (``CoulombWorkspace.minimise``) starts at rest and ends when the largest
kinetic energy of one disk is below ``ke_tol`` (1e-20, Xiong et al.) after at least
``min_md_steps`` steps (CONVERGED); early when E < floor (BELOW_FLOOR: the state it would reach
has V_n < floor); or at ``max_md_steps`` (MAX_ITER, a failure).

The pair list (``neighbours``: cell lists, the pair table's images and R_i + R_j) is kept
sorted by pair key; ``xi[k]`` belongs to its pair k.  A rebuild saves the pairs with
xi != 0 (sorted keys), builds and sorts the new list and merges: the state survives
rebuilds and box rescalings exactly.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import ClassVar

import numba as nb
import numpy as np

from . import checks
from .analysis import Analysis, Measurements, contact_frames, find_rattlers
from .kernels import pair
from .model import Configuration
from .result import (BELOW_FLOOR, CONVERGED, LIST_FULL, MAX_ITER, NOT_FINITE, MinimiseResult,
                     Status)
from .neighbours import (M_X, M_Y, R_SUM, _fill_pairs, displacement_limit, max_displacement2,
                         pair_directions, pair_table, wrap)

MESSAGES = {CONVERGED: "converged (largest kinetic energy of a disk below ke_tol)",
            MAX_ITER: "MD step cap reached", LIST_FULL: "pair list full",
            NOT_FINITE: "non-finite energy or force",
            BELOW_FLOOR: "total energy below the floor"}
ENGINE = "damped MD"


@dataclass(frozen=True)
class CoulombModel:
    """Linear spring-dashpot disks with a Cundall-Strack tangential spring (2D).

    mu          -- Coulomb friction coefficient, finite >= 0 (0: frictionless harmonic disks)
    k_t         -- tangential stiffness in units of k_n = 1, > 0
    damping     -- b: viscous force -b v_i on the translations, >= 0
    damping_rot -- b_r: torque -b_r R_i^2 omega_i on the rotations, >= 0
    local_damping -- alpha in [0, 1): Cundall's local damping, each force and torque component
                  F -> F - alpha |F| sign(v) (0: none; use with or instead of b, b_r)
    dt          -- MD time step (units: k_n = 1, m_i = pi R_i^2), > 0
    ke_tol      -- a relaxation converges when max_i (m v_i^2 + I omega_i^2) / 2 < ke_tol
    min_md_steps   -- steps of a relaxation before ke_tol is tested (it starts at rest)
    max_md_steps   -- step cap of one relaxation (then status MAX_ITER: a failure)
    skin        -- Verlet skin as a fraction of the smallest radius
    mobilised_tol -- a contact is mobilised when |f_t| >= mu f_n (1 - mobilised_tol)
    """

    mu: float = 1.0
    k_t: float = 1.0
    damping: float = 0.05
    damping_rot: float = 0.05
    local_damping: float = 0.0
    dt: float = 0.1
    ke_tol: float = 1e-20
    min_md_steps: int = 200
    max_md_steps: int = 10_000_000
    skin: float = 0.1
    mobilised_tol: float = 1e-6

    key: ClassVar[str] = "coulomb"
    TITLE: ClassVar[str] = "Coulomb"
    BASELINE: ClassVar[bool] = True          # a contact law: dashed beside the rough curves
    RELAXATIONS: ClassVar[tuple] = ("fire",)    # the protocol's choice; it relaxes by damped MD
    CAPABILITIES: ClassVar[frozenset] = frozenset({"export", "trajectory"})
    REQUIRED: ClassVar[tuple] = ("mu",)         # a sweep grid may leave the others at defaults
    HELP: ClassVar[dict] = {
        "mu": "friction coefficient", "k_t": "k_t / k_n",
        "damping": "viscous damping b of the translations",
        "damping_rot": "damping b_r of the rotations (torque -b_r R_i^2 omega_i)",
        "local_damping": "Cundall's local damping alpha in [0, 1)", "dt": "MD time step",
        "ke_tol": "a relaxation converges when max_i of the kinetic energy is below this",
        "min_md_steps": "steps of a relaxation before ke_tol is tested",
        "max_md_steps": "step cap of one relaxation", "skin": "Verlet skin / smallest radius",
        "mobilised_tol": "|f_t| >= mu f_n (1 - mobilised_tol) counts as mobilised"}
    FIELDS: ClassVar[dict] = {"mu": float, "k_t": float, "damping": float, "damping_rot": float,
                              "local_damping": float, "dt": float, "ke_tol": float,
                              "min_md_steps": int, "max_md_steps": int, "skin": float,
                              "mobilised_tol": float}
    CHECKS: ClassVar[dict] = {
        "mu": checks.number(lo=0.0), "k_t": checks.number(lo=0.0, lo_open=True),
        "damping": checks.number(lo=0.0), "damping_rot": checks.number(lo=0.0),
        "local_damping": checks.number(lo=0.0, hi=1.0, hi_open=True),
        "dt": checks.number(lo=0.0, lo_open=True), "ke_tol": checks.number(lo=0.0, lo_open=True),
        "min_md_steps": checks.integer(lo=0), "max_md_steps": checks.integer(lo=1),
        "skin": checks.number(lo=0.0, lo_open=True),
        "mobilised_tol": checks.number(lo=0.0, hi=1.0, hi_open=True)}

    def __post_init__(self):
        checks.validate(self)

    def check_size(self, radius_small: float) -> None:
        """Refuse (ValueError naming the parameter) options beyond the integrator's stable
        range for the lightest disk, m = pi R^2 at R = radius_small (``md_loop``):

          damping     b dt / (2 m) < 1     (else the damped half-kick 1 - g dt/2 reverses v)
          damping_rot b_r dt / m < 1       (g = 2 b_r / m on the rotations)
          dt          dt < sqrt(m / max(1, k_t))  (velocity Verlet on one contact's spring,
                      translations and rotations: omega dt < 2)
        """
        m = math.pi * radius_small ** 2
        limit = math.sqrt(m / max(1.0, self.k_t))
        if not self.dt < limit:
            checks.fail("dt", f"below sqrt(m / max(1, k_t)) = {limit:.6g} for k_t = "
                        f"{self.k_t:g} and radius_small = {radius_small:g} (the MD step's "
                        "stability limit)", self.dt)
        if not self.damping * self.dt / (2 * m) < 1:
            checks.fail("damping", f"below 2 m / dt = {2 * m / self.dt:.6g} for dt = "
                        f"{self.dt:g} and radius_small = {radius_small:g} (the damped MD "
                        "step's stability limit)", self.damping)
        if not self.damping_rot * self.dt / m < 1:
            checks.fail("damping_rot", f"below m / dt = {m / self.dt:.6g} for dt = {self.dt:g} "
                        f"and radius_small = {radius_small:g} (the damped MD step's stability "
                        "limit)", self.damping_rot)

    @property
    def max_f(self) -> float:
        """0: a Coulomb disk does not reach beyond R_i (pair range R_i + R_j)."""
        return 0.0

    @property
    def smooth(self) -> bool:
        return self.mu == 0.0

    @property
    def max_slope(self) -> float:
        """mu: the largest |f_t / f_n| of a contact."""
        return self.mu

    @property
    def label(self) -> str:
        return rf"Coulomb $\mu = {self.mu:g}$, $k_t = {self.k_t:g}$"

    @property
    def name(self) -> str:
        return (f"coulomb_mu{checks.token(self.mu)}_kt{checks.token(self.k_t)}"
                f"_b{checks.token(self.damping)}")

    def to_attrs(self) -> dict:
        """The model's parameters with ``model = "coulomb"`` (summaries, file attributes)."""
        return dict(model=self.key, **asdict(self))

    @classmethod
    def from_attrs(cls, attrs) -> "CoulombModel":
        """The model of file attributes (a mapping with at least this class's fields)."""
        return cls(**{f.name: _plain(attrs[f.name]) for f in fields(cls)})




def _plain(v):
    return v.item() if isinstance(v, np.generic) else v


def _frozen(a, dtype) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class CoulombConfiguration(Configuration):
    """A Configuration with the tangential state of its contacts.

    pairs -- (M, 2) int64 particle indices i < j of the contacts with xi != 0, sorted
    xi    -- (M,) their tangential spring displacements (absent pairs: xi = 0)
    """

    pairs: np.ndarray = None
    xi: np.ndarray = None

    def __post_init__(self):
        super().__post_init__()
        pairs = _frozen(np.zeros((0, 2)) if self.pairs is None else self.pairs, np.int64)
        xi = _frozen(np.zeros(0) if self.xi is None else self.xi, np.float64)
        if pairs.ndim != 2 or pairs.shape[1] != 2 or xi.shape != (pairs.shape[0],):
            raise ValueError(f"pairs must have shape (M, 2) and xi (M,) (got {pairs.shape}, "
                             f"{xi.shape})")
        if len(xi) and (pairs.min() < 0 or pairs.max() >= self.N
                        or np.any(pairs[:, 0] >= pairs[:, 1]) or not np.all(np.isfinite(xi))):
            raise ValueError("pairs must be index pairs i < j < N with finite xi")
        object.__setattr__(self, "pairs", pairs)
        object.__setattr__(self, "xi", xi)

    @property
    def state(self) -> dict:
        """{(i, j): xi} (for comparisons)."""
        return {(int(i), int(j)): float(x) for (i, j), x in zip(self.pairs, self.xi)}


# ---------------------------------------------------------------- compiled kernels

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
def save_state(pairs, xi, npairs, N, keys, saved):
    """Copy the pairs with xi != 0 into (``keys``, ``saved``), key = i N + j; return the count.

    The list is sorted by key, so the copy is too."""
    m = 0
    for k in range(npairs):
        if xi[k] != 0.0:
            keys[m] = pairs[k, 0] * N + pairs[k, 1]
            saved[m] = xi[k]
            m += 1
    return m


@nb.njit(cache=True)
def restore_state(pairs, npairs, N, xi, keys, saved, n_saved):
    """xi[k] = the saved value of pair k's key, or 0 (a merge of two sorted lists)."""
    m = 0
    for k in range(npairs):
        key = pairs[k, 0] * N + pairs[k, 1]
        while m < n_saved and keys[m] < key:
            m += 1
        xi[k] = saved[m] if (m < n_saved and keys[m] == key) else 0.0


@nb.njit(cache=True)
def build_sorted(pos, rad, L, skin, pairs, table, ref, rank):
    """Wrap ``pos``, list the pairs with r < R_i + R_j + skin (``neighbours``' cell lists),
    orient them by ``rank``, sort them by key i N + j and fill their table columns
    (image, R_i + R_j); copy ``pos`` into ``ref``.  Returns the count (> len(pairs): full)."""
    wrap(pos, L)
    ref[:, :] = pos
    count = _fill_pairs(pos, rad, L, 1.0, skin, pairs)
    if count > pairs.shape[0]:
        return count
    N = pos.shape[0]
    keys = np.empty(count, dtype=np.int64)
    for k in range(count):
        i, j = pairs[k, 0], pairs[k, 1]
        if rank[i] > rank[j]:
            i, j = j, i
        keys[k] = i * N + j
    order = np.argsort(keys)
    for k in range(count):
        key = keys[order[k]]
        pairs[k, 0] = key // N
        pairs[k, 1] = key % N
    pair_directions(pos, rad, L, pairs, count, table, rank, False)
    return count


@nb.njit(cache=True)
def rebuild(pos, rad, L, skin, pairs, table, ref, rank, xi, npairs, keys, saved):
    """Save the state, rebuild the list, restore the state: (count, number saved)."""
    n_saved = save_state(pairs, xi, npairs, pos.shape[0], keys, saved)
    count = build_sorted(pos, rad, L, skin, pairs, table, ref, rank)
    if count <= pairs.shape[0]:
        restore_state(pairs, count, pos.shape[0], xi, keys, saved, n_saved)
    return count, n_saved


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


# st: steps, pair count, list scale, phase, saved count, V_n, V_t, K, max K_i
ST_STEPS, ST_COUNT, ST_SCALE, ST_PHASE, ST_SAVED, ST_VN, ST_VT, ST_K, ST_KMAX = range(9)


@nb.njit(cache=True)
def md_loop(pos, u, vel, force, rad, half, keep, div, mass, L, skin, pairs, table, ref, rank,
            xi, keys, saved, st, c):
    """Damped velocity Verlet (module docstring) until a stopping rule; returns a status.

    ``c = [mu, k_t, dt, ke_tol, min_md_steps, max_md_steps, floor, alpha]`` (alpha: Cundall's
    local damping, ``_local``); per particle and
    coordinate (x, y, rotation): ``half`` = dt / 2m (dt / 2I), ``keep`` = 1 - g dt / 2,
    ``div`` = 1 / (1 + g dt / 2), ``mass`` = m (I).  ``st`` (``ST_*``) is read and written;
    phase 1 means "drifted, forces pending", so that a call interrupted by a full list
    (LIST_FULL) resumes exactly once the caller has enlarged the list and rebuilt it from
    the saved state.  In phase 0 ``force`` and st's energies must be those of the state.
    """
    mu, k_t, dt, ke_tol, min_md_steps, max_md_steps, floor = (c[0], c[1], c[2], c[3], c[4], c[5],
                                                             c[6])
    alpha = c[7]
    N = pos.shape[0]
    steps, npairs, scale, phase = int(st[ST_STEPS]), int(st[ST_COUNT]), st[ST_SCALE], st[ST_PHASE]
    V_n, V_t, K, k_max = st[ST_VN], st[ST_VT], st[ST_K], st[ST_KMAX]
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
                npairs, n_saved = rebuild(pos, rad, L, skin, pairs, table, ref, rank, xi, npairs,
                                          keys, saved)
                scale, limit2 = 1.0, 0.25 * skin * skin
                if npairs > pairs.shape[0]:
                    st[ST_SAVED] = n_saved
                    status = LIST_FULL
                    break
        V_n, V_t = add_contact_forces(pos, vel, rad, L, pairs, table, npairs, xi, k_t, mu, dt,
                                      force)
        K, k_max = _kick_energy(vel, force, half, div, mass, alpha)
        phase = 0.0
        steps += 1
    st[ST_STEPS], st[ST_COUNT], st[ST_SCALE], st[ST_PHASE] = steps, npairs, scale, phase
    st[ST_VN], st[ST_VT], st[ST_K], st[ST_KMAX] = V_n, V_t, K, k_max
    return status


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


# ---------------------------------------------------------------- the engine

@dataclass(frozen=True)
class RelaxResult:
    """Outcome of one damped-MD relaxation (the fields of ``minimiser.FireResult``).

    converged    -- True iff the largest kinetic energy of a disk fell below ke_tol
    status, message -- CONVERGED, BELOW_FLOOR (E < floor), MAX_ITER, NOT_FINITE
    iterations   -- MD steps taken
    energy       -- final normal energy V_n (the protocol's V)
    max_residual -- final max_i |F_i|^2 + (tau_i / R_i)^2
    tangential_energy, kinetic_energy, max_kinetic -- V_t, K and max_i K_i at the end
    """

    converged: bool
    status: int
    message: str
    iterations: int
    energy: float
    max_residual: float
    tangential_energy: float
    kinetic_energy: float
    max_kinetic: float


def _cell_order(config: Configuration) -> np.ndarray:
    """Particles sorted by cells (``system.cell_order``), neighbours close in memory."""
    from .system import cell_order
    return cell_order(config.positions, config.box_length, 2 * config.radii.max())


class CoulombWorkspace:
    """Mutable state of one frictional system under damped MD and compression.

    The interface of ``minimiser.Workspace`` that ``protocol.jam`` drives: ``set_box``,
    ``minimise``, ``config``, ``phi``, ``min_box_length``.  Particles are stored in cell
    order (``order``); ``config`` gives them back in input order with the tangential
    state (``CoulombConfiguration``).
    """

    name = ENGINE

    def __init__(self, config: Configuration, model: CoulombModel):
        self.model = model
        self.order = cell_order = _cell_order(config)
        self.radii = config.radii[cell_order]
        self.pos = np.array(config.positions[cell_order])
        self.u = np.array(config.angles[cell_order])
        self.L = config.box_length
        N = config.N
        self.skin = model.skin * float(self.radii.min())
        self.min_box_length = 2.0 * (2.0 * float(self.radii.max()) + self.skin)
        if not self.L > self.min_box_length:
            raise ValueError(f"box_length must exceed {self.min_box_length:.6g}, twice the "
                             f"largest interaction range (got {self.L:.6g})")
        m = math.pi * self.radii**2
        self.mass = np.column_stack([m, m, 0.5 * m * self.radii**2])
        g = np.column_stack([model.damping / m, model.damping / m, 2.0 * model.damping_rot / m])
        if np.any(g * model.dt >= 2.0):
            raise ValueError(f"damping * dt / (2 m) must be < 1 for every disk (got "
                             f"{g.max() * model.dt / 2:.3g}; lower damping, damping_rot or dt)")
        self.half = model.dt / (2.0 * self.mass)
        self.keep = 1.0 - 0.5 * g * model.dt
        self.div = 1.0 / (1.0 + 0.5 * g * model.dt)
        self.vel = np.zeros((N, 3))
        self.force = np.zeros((N, 3))
        self.rank = np.asarray(cell_order, np.int64)
        self._allocate(max(8 * N, 16))
        self.scale = 1.0
        self.count = 0
        self.ref = np.zeros((N, 2))
        self._build()
        self._set_state(config)

    def _allocate(self, size: int) -> None:
        self.pairs = np.zeros((size, 2), dtype=np.int32)
        self.table = pair_table(size)
        self.xi = np.zeros(size)
        self.keys = np.zeros(size, dtype=np.int64)
        self.saved = np.zeros(size)

    def _build(self, n_saved: int = 0) -> None:
        """Build the list from the saved state (``keys``, ``saved``), enlarging it if needed."""
        while True:
            self.count = build_sorted(self.pos, self.radii, self.L, self.skin, self.pairs,
                                      self.table, self.ref, self.rank)
            self.scale = 1.0
            if self.count <= len(self.pairs):
                break
            keys, saved = self.keys[:n_saved].copy(), self.saved[:n_saved].copy()
            self._allocate(2 * self.count)
            self.keys[:n_saved], self.saved[:n_saved] = keys, saved
        restore_state(self.pairs, self.count, len(self.radii), self.xi, self.keys, self.saved,
                      n_saved)

    def rebuild(self) -> None:
        """Rebuild the pair list now, carrying the tangential state."""
        n_saved = save_state(self.pairs, self.xi, self.count, len(self.radii), self.keys,
                             self.saved)
        self._build(n_saved)

    def _set_state(self, config: Configuration) -> None:
        pairs = getattr(config, "pairs", None)
        if pairs is None or len(pairs) == 0:
            return
        back = np.empty_like(self.order)
        back[self.order] = np.arange(len(self.order))
        i, j = back[pairs[:, 0]], back[pairs[:, 1]]        # input i < j: oriented by rank
        keys = i * len(self.radii) + j
        s = np.argsort(keys)
        n = len(keys)
        if n > len(self.keys):
            self._allocate(2 * n)
            self._build()
        self.keys[:n], self.saved[:n] = keys[s], config.xi[s]
        restore_state(self.pairs, self.count, len(self.radii), self.xi, self.keys, self.saved, n)
        if np.count_nonzero(self.xi[:self.count]) != n:
            raise ValueError("the tangential state holds pairs beyond the interaction range")

    @property
    def state(self) -> dict:
        """{(i, j): xi} over the pairs with xi != 0, input indices i < j."""
        c = self.config
        return c.state

    @property
    def config(self) -> CoulombConfiguration:
        back = np.empty_like(self.order)
        back[self.order] = np.arange(len(self.order))
        k = np.flatnonzero(self.xi[:self.count])
        a, b = self.order[self.pairs[k, 0]], self.order[self.pairs[k, 1]]
        pairs = np.column_stack([np.minimum(a, b), np.maximum(a, b)])
        s = np.lexsort((pairs[:, 1], pairs[:, 0]))
        return CoulombConfiguration(self.pos[back], self.u[back], self.radii[back], self.L,
                                    pairs[s], self.xi[k][s])

    @property
    def phi(self) -> float:
        return float(np.pi * np.sum(self.radii**2) / self.L**2)

    def set_box(self, L: float) -> None:
        """Rescale the box to side L, moving the centres affinely (angles, xi unchanged)."""
        lam = L / self.L
        self.pos *= lam
        self.scale *= lam
        self.L = L

    def _mu(self, surface) -> float:
        if surface is None or surface is self.model:
            return self.model.mu
        if getattr(surface, "smooth", False):          # e.g. protocol's smooth_disks()
            return 0.0
        raise ValueError(f"a CoulombWorkspace relaxes its own model or smooth disks "
                         f"(got {surface!r})")

    def minimise(self, surface=None, floor: float = 0.0, confirm: bool | None = None,
                 method: str = "fire", max_md_steps: int | None = None) -> RelaxResult:
        """Relax by damped MD from rest (``md_loop``), the friction of ``surface``: this
        workspace's model (None) or, for a smooth surface, mu = 0.

        ``floor``: stop once V_n + V_t + K < floor (E never rises, so V_n stays below).
        ``confirm`` is accepted for the protocol's interface (the pair list is always
        exact here); ``method`` must be "fire" (the protocol's default), meaning this
        model's only relaxation, damped MD.
        """
        if method != "fire":
            raise ValueError(f"minimiser must be 'fire' for the coulomb model, which relaxes by "
                             f"damped MD (got {method!r})")
        m = self.model
        self.vel.fill(0.0)
        return self._integrate(self._mu(surface), floor, m.ke_tol, m.min_md_steps,
                               m.max_md_steps if max_md_steps is None else max_md_steps)

    def run(self, steps: int) -> RelaxResult:
        """Integrate exactly ``steps`` MD steps from the current positions and velocities
        ``vel`` (N x 3: v_x, v_y, omega), with no stopping rule (status MAX_ITER)."""
        return self._integrate(self.model.mu, -math.inf, -1.0, steps, steps)

    def _integrate(self, mu, floor, ke_tol, min_md_steps, max_md_steps) -> RelaxResult:
        m = self.model
        c = np.array([mu, m.k_t, m.dt, ke_tol, min_md_steps, max_md_steps, floor,
                      m.local_damping])
        st = np.zeros(9)
        st[ST_COUNT], st[ST_SCALE] = self.count, self.scale
        limit = displacement_limit(self.radii, 1.0, self.skin, self.scale)
        if limit <= 0.0 or max_displacement2(self.pos, self.ref, self.scale) > limit * limit:
            self.rebuild()
            st[ST_COUNT], st[ST_SCALE] = self.count, 1.0
        st[ST_VN], st[ST_VT] = contact_forces(self.pos, self.vel, self.radii, self.L, self.pairs,
                                              self.table, self.count, self.xi, m.k_t, mu, 0.0,
                                              self.force)
        k_i = 0.5 * np.sum(self.mass * self.vel**2, axis=1)
        st[ST_K], st[ST_KMAX] = k_i.sum(), k_i.max()
        while True:
            status = md_loop(self.pos, self.u, self.vel, self.force, self.radii, self.half,
                             self.keep, self.div, self.mass, self.L, self.skin, self.pairs,
                             self.table, self.ref, self.rank, self.xi, self.keys, self.saved,
                             st, c)
            self.count, self.scale = int(st[ST_COUNT]), float(st[ST_SCALE])
            if status != LIST_FULL:
                break
            self._build(int(st[ST_SAVED]))
            st[ST_COUNT], st[ST_SCALE] = self.count, 1.0
        res = np.sum(self.force[:, :2] ** 2, axis=1) + (self.force[:, 2] / self.radii) ** 2
        return RelaxResult(status == CONVERGED, status, MESSAGES[status], int(st[ST_STEPS]),
                           float(st[ST_VN]), float(res.max()), float(st[ST_VT]), float(st[ST_K]),
                           float(st[ST_KMAX]))

    def evaluate(self):
        """(V_n, V_t) and ``force`` at the current state, xi only clipped (dt = 0, at rest)."""
        m = self.model
        return contact_forces(self.pos, np.zeros_like(self.vel), self.radii, self.L, self.pairs,
                              self.table, self.count, self.xi, m.k_t, m.mu, 0.0, self.force)


# ---------------------------------------------------------------- model-level functions

@dataclass(frozen=True, eq=False)
class CoulombEvaluation:
    """Normal and tangential spring energies, forces (N, 2) and torques tau_i (N,)."""

    energy: float
    tangential_energy: float
    forces: np.ndarray
    torques: np.ndarray


@dataclass(frozen=True, eq=False)
class CoulombContacts:
    """Every touching pair (delta > 0; i < j, arrays of length n_contacts).

    f_n = k_n delta and f_t = -k_t xi are the components of the force on j along n (from
    i to j) and t = (-n_y, n_x); ``mobilised``: |f_t| >= mu f_n (1 - mobilised_tol), mu > 0.
    """

    FIELDS = ("i", "j", "delta", "xi", "f_n", "f_t", "r", "mobilised")

    i: np.ndarray
    j: np.ndarray
    delta: np.ndarray
    xi: np.ndarray
    f_n: np.ndarray
    f_t: np.ndarray
    r: np.ndarray
    mobilised: np.ndarray

    def __len__(self) -> int:
        return len(self.i)


def _workspace_at(config: Configuration, model: CoulombModel) -> CoulombWorkspace:
    return CoulombWorkspace(config, model)


def evaluate(config: Configuration, model: CoulombModel) -> CoulombEvaluation:
    """Energies, forces F_i and torques tau_i of ``config`` and its tangential state."""
    ws = _workspace_at(config, model)
    V_n, V_t = ws.evaluate()
    back = np.empty_like(ws.order)
    back[ws.order] = np.arange(len(ws.order))
    f = ws.force[back]
    return CoulombEvaluation(float(V_n), float(V_t), f[:, :2].copy(), f[:, 2].copy())


def contacts(config: Configuration, model: CoulombModel) -> CoulombContacts:
    """All touching pairs of ``config`` with their forces and tangential state."""
    ws = _workspace_at(config, model)
    ws.evaluate()
    out = np.zeros((ws.count, 7))
    n = contact_table(ws.pos, ws.radii, ws.L, ws.pairs, ws.table, ws.count, ws.xi, model.k_t, out)
    out = out[:n]
    a, b = ws.order[out[:, 0].astype(np.int64)], ws.order[out[:, 1].astype(np.int64)]
    i, j = np.minimum(a, b), np.maximum(a, b)
    s = np.lexsort((j, i))
    f_n, f_t = out[s, 4], out[s, 5]
    mob = (np.abs(f_t) >= model.mu * f_n * (1.0 - model.mobilised_tol)) if model.mu > 0 \
        else np.zeros(n, bool)
    return CoulombContacts(i[s], j[s], out[s, 2], out[s, 3], f_n, f_t, out[s, 6], mob)


def analyse(config: Configuration, model: CoulombModel, rattler_threshold: int = 2) -> Analysis:
    """Rattlers (fewer than ``rattler_threshold`` contacts, removed iteratively; 3 is the
    usual rule at mu = 0), z_J = 2 N_c / N', n_m = N_m / N', phi_J, the virial pressure
    sum r f_n / 2 L^2 (f_t is normal to r), V_n / N and the force balance residual
    max_i |F_i|^2 + (tau_i / R_i)^2 (``analysis.Measurements``)."""
    ct = contacts(config, model)
    e = evaluate(config, model)
    rattler = find_rattlers(config.N, ct.i, ct.j, rattler_threshold)
    kept = ~(rattler[ct.i] | rattler[ct.j])
    n_prime = int(config.N - rattler.sum())
    n_c, n_mob = int(kept.sum()), int((ct.mobilised & kept).sum())
    residual = np.sum(e.forces**2, axis=1) + (e.torques / config.radii) ** 2
    m = Measurements(
        phi_J=config.phi,
        z_J=2.0 * n_c / n_prime if n_prime else 0.0,
        n_m=n_mob / n_prime if n_prime else 0.0,
        n_rattlers=int(rattler.sum()), n_contacts=n_c, n_mobilised=n_mob,
        pressure=float(np.sum(ct.r * ct.f_n) / (2.0 * config.box_length**2)),
        energy_per_particle=e.energy / config.N,
        max_residual=float(residual.max()))
    return Analysis(m, rattler, ct, kept)


def equilibrium_matrix(config: Configuration, model: CoulombModel,
                       analysis: Analysis) -> tuple[np.ndarray, np.ndarray]:
    """(A, f): the force and torque balance of the non-rattlers, A f = (F, tau / R).

    Columns per contact between non-rattlers: f_n (+n on j, -n on i) and f_t (+t on j,
    -t on i, -1 on tau_i / R_i and tau_j / R_j); a mobilised contact has f_t = s mu f_n
    (s its sign) and the single column f_n-column + s mu f_t-column; at mu = 0 only f_n.
    As ``analysis.equilibrium_matrix``: 3 N' - 2 - rank A counts the linear floppy modes.
    """
    ct, k = analysis.contacts, analysis.kept
    n, t, _, columns = contact_frames(config, analysis)
    normal = columns(n, 0.0)
    f_n, f_t = ct.f_n[k], ct.f_t[k]
    if model.mu == 0:
        return normal, f_n
    tangential = columns(t, -1.0)
    mob = ct.mobilised[k]
    s = np.sign(f_t[mob])
    A = np.hstack([normal[:, ~mob], tangential[:, ~mob],
                   normal[:, mob] + (s * model.mu) * tangential[:, mob]])
    return A, np.concatenate([f_n[~mob], f_t[~mob], f_n[mob]])


# ---------------------------------------------------------------- files

def write_state(f, config: Configuration, dataset) -> None:
    """Write the tangential state of ``config`` (if any) to the group /tangential, each
    array by ``dataset(group, name, data)`` (``storage``'s checksummed datasets)."""
    if not isinstance(config, CoulombConfiguration):
        return
    g = f.create_group("tangential")
    dataset(g, "pairs", config.pairs)
    dataset(g, "xi", config.xi)


def read_state(f, config: Configuration) -> Configuration:
    """``config`` with the tangential state of /tangential, if the file has one."""
    if "tangential" not in f:
        return config
    g = f["tangential"]
    return CoulombConfiguration(config.positions, config.angles, config.radii, config.box_length,
                                g["pairs"][()], g["xi"][()])


class DampedMD:
    """The minimiser of a Coulomb jam: ``CoulombWorkspace.minimise`` as a MinimiseResult."""

    name: ClassVar[str] = "md"

    def minimise(self, system: "CoulombWorkspace", surface, floor: float = 0.0,
                 confirm: bool | None = None) -> MinimiseResult:
        r = system.minimise(surface, floor)
        return MinimiseResult(Status(r.status), 0, 0, r.energy, r.max_residual, r.iterations)


def engine(model: CoulombModel, config: Configuration, params, fire=None, lbfgs=None):
    """(state, minimiser) for ``protocol.jam``: a CoulombWorkspace and DampedMD (FIRE's
    and L-BFGS's parameters do not apply)."""
    if params.minimiser not in model.RELAXATIONS:
        raise ValueError(f"minimiser must be 'fire' for the coulomb model, which relaxes "
                         f"by damped MD (got {params.minimiser!r})")
    return CoulombWorkspace(config, model), DampedMD()
