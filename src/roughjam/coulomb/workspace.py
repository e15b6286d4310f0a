"""The mutable state of one Coulomb system under damped MD and compression.

``CoulombWorkspace`` keeps the disks in cell order (``md.Disks``) and the pair list sorted
by key with the springs xi (``md.SpringList``, kept by ``pairlist``), enlarges the list
when it is full and gives the configuration back in input order with its tangential state.
A relaxation (``minimise``) starts at rest and ends when the largest kinetic energy of one
disk is below ``ke_tol`` after at least ``min_md_steps`` steps (CONVERGED); early when
E < floor (BELOW_FLOOR: the state it would reach has V_n < floor); or at ``max_md_steps``
(MAX_ITER, a failure).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..interrupts import deferred
from ..model import Configuration
from ..neighbours import displacement_limit, max_displacement2, pair_table
from ..result import BELOW_FLOOR, CONVERGED, LIST_FULL, MAX_ITER, NOT_FINITE
from .configuration import CoulombConfiguration
from .kernels import contact_forces
from .md import Disks, MdConstants, MdState, SpringList, md_loop
from .pairlist import build_sorted, restore_state, save_state
from .params import CoulombModel

MESSAGES = {CONVERGED: "converged (largest kinetic energy of a disk below ke_tol)",
            MAX_ITER: "MD step cap reached", LIST_FULL: "pair list full",
            NOT_FINITE: "non-finite energy or force",
            BELOW_FLOOR: "total energy below the floor"}
ENGINE = "damped MD"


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
    from ..system import cell_order
    return cell_order(config.positions, config.box_length, 2 * config.radii.max())


def _disks(config: Configuration, order: np.ndarray, model: CoulombModel) -> Disks:
    """The disks of ``config`` in ``order``, at rest, with the integrator's coefficients
    (``md.Disks``): m = pi R^2, I = m R^2 / 2, g = b / m (translations), 2 b_r / m
    (rotations).  Refuses g dt / 2 >= 1 (the damped half-kick would reverse v)."""
    rad = config.radii[order]
    m = math.pi * rad**2
    mass = np.column_stack([m, m, 0.5 * m * rad**2])
    g = np.column_stack([model.damping / m, model.damping / m, 2.0 * model.damping_rot / m])
    if np.any(g * model.dt >= 2.0):
        raise ValueError(f"damping * dt / (2 m) must be < 1 for every disk (got "
                         f"{g.max() * model.dt / 2:.3g}; lower damping, damping_rot or dt)")
    N = config.N
    return Disks(np.array(config.positions[order]), np.array(config.angles[order]),
                 np.zeros((N, 3)), np.zeros((N, 3)), rad, model.dt / (2.0 * mass),
                 1.0 - 0.5 * g * model.dt, 1.0 / (1.0 + 0.5 * g * model.dt), mass)


def _springs(size: int, ref: np.ndarray, rank: np.ndarray, skin: float) -> SpringList:
    """An empty pair list of ``size`` pairs (``md.SpringList``)."""
    return SpringList(np.zeros((size, 2), dtype=np.int32), pair_table(size), ref, rank, skin,
                      np.zeros(size), np.zeros(size, dtype=np.int64), np.zeros(size))


def _disk_array(name: str, doc: str) -> property:
    """The workspace's ``disks.<name>`` (assigning copies into it: ``ws.pos += d`` works)."""
    def get(self):
        return getattr(self.disks, name)

    def put(self, value):
        np.copyto(getattr(self.disks, name), value)
    return property(get, put, doc=doc)


class CoulombWorkspace:
    """Mutable state of one frictional system under damped MD and compression.

    The interface of ``minimiser.Workspace`` that ``protocol.jam`` drives: ``set_box``,
    ``minimise``, ``config``, ``phi``, ``min_box_length``.  Particles are stored in cell
    order (``order``); ``config`` gives them back in input order with the tangential
    state (``CoulombConfiguration``).  ``disks`` (``md.Disks``) and ``springs``
    (``md.SpringList``, replaced when the list is enlarged) are what ``md_loop`` takes;
    ``count`` pairs of the list are in use, ``scale`` is its rescaling since the build.
    """

    name = ENGINE
    pos = _disk_array("pos", "centres, N x 2 (cell order)")
    u = _disk_array("u", "angles, N (cell order)")
    vel = _disk_array("vel", "velocities, N x 3: v_x, v_y, omega (cell order)")
    force = _disk_array("force", "forces and torques, N x 3: F_x, F_y, tau (cell order)")

    def __init__(self, config: Configuration, model: CoulombModel):
        self.model = model
        self.order = _cell_order(config)
        self.disks = _disks(config, self.order, model)
        self.radii = self.disks.rad
        self.L = config.box_length
        N = config.N
        self.skin = model.skin * float(self.radii.min())
        self.min_box_length = 2.0 * (2.0 * float(self.radii.max()) + self.skin)
        if not self.L > self.min_box_length:
            raise ValueError(f"box_length must exceed {self.min_box_length:.6g}, twice the "
                             f"largest interaction range (got {self.L:.6g})")
        self.springs = _springs(max(8 * N, 16), np.zeros((N, 2)),
                                np.asarray(self.order, np.int64), self.skin)
        self.scale = 1.0
        self.count = 0
        self._build()
        self._set_state(config)

    def _enlarged(self, size: int) -> SpringList:
        """An empty pair list of ``size`` pairs with this one's ``ref``, ``rank`` and skin."""
        s = self.springs
        return _springs(size, s.ref, s.rank, s.skin)

    @property
    def pairs(self) -> np.ndarray:
        return self.springs.pairs

    @property
    def xi(self) -> np.ndarray:
        return self.springs.xi

    def _build(self, n_saved: int = 0) -> None:
        """Build the list from the saved state (``keys``, ``saved``), enlarging it if needed."""
        d = self.disks
        while True:
            s = self.springs
            self.count = build_sorted(d.pos, d.rad, self.L, s.skin, s.pairs, s.table, s.ref,
                                      s.rank)
            self.scale = 1.0
            if self.count <= len(s.pairs):
                break
            self.springs = self._enlarged(2 * self.count)
            self.springs.keys[:n_saved] = s.keys[:n_saved]
            self.springs.saved[:n_saved] = s.saved[:n_saved]
        s = self.springs
        restore_state(s.pairs, self.count, len(d.rad), s.xi, s.keys, s.saved, n_saved)

    def rebuild(self) -> None:
        """Rebuild the pair list now, carrying the tangential state."""
        s = self.springs
        n_saved = save_state(s.pairs, s.xi, self.count, len(self.radii), s.keys, s.saved)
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
        if n > len(self.springs.keys):
            self.springs = self._enlarged(2 * n)
            self._build()
        sp = self.springs
        sp.keys[:n], sp.saved[:n] = keys[s], config.xi[s]
        restore_state(sp.pairs, self.count, len(self.radii), sp.xi, sp.keys, sp.saved, n)
        if np.count_nonzero(sp.xi[:self.count]) != n:
            raise ValueError("the tangential state holds pairs beyond the interaction range")

    @property
    def state(self) -> dict:
        """{(i, j): xi} over the pairs with xi != 0, input indices i < j."""
        return self.config.state

    @property
    def config(self) -> CoulombConfiguration:
        back = np.empty_like(self.order)
        back[self.order] = np.arange(len(self.order))
        s = self.springs
        k = np.flatnonzero(s.xi[:self.count])
        a, b = self.order[s.pairs[k, 0]], self.order[s.pairs[k, 1]]
        pairs = np.column_stack([np.minimum(a, b), np.maximum(a, b)])
        order = np.lexsort((pairs[:, 1], pairs[:, 0]))
        return CoulombConfiguration(self.pos[back], self.u[back], self.radii[back], self.L,
                                    pairs[order], s.xi[k][order])

    @property
    def phi(self) -> float:
        return float(np.pi * np.sum(self.radii**2) / self.L**2)

    def set_box(self, L: float) -> None:
        """Rescale the box to side L, moving the centres affinely (angles, xi unchanged)."""
        lam = L / self.L
        self.disks.pos[...] *= lam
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

    def _constants(self, mu, floor, ke_tol, min_md_steps, max_md_steps) -> MdConstants:
        m = self.model
        return MdConstants(*map(float, (mu, m.k_t, m.dt, ke_tol, min_md_steps, max_md_steps,
                                        floor, m.local_damping)))

    def _start(self, mu) -> MdState:
        """The state ``md_loop`` starts in: the list rebuilt if a disk has moved beyond
        ``displacement_limit``, the forces and V_n, V_t of the current state (dt = 0: xi
        only clipped), K and max_i K_i of ``vel``."""
        limit = displacement_limit(self.radii, 1.0, self.skin, self.scale)
        moved2 = max_displacement2(self.pos, self.springs.ref, self.scale)
        if limit <= 0.0 or moved2 > limit * limit:
            self.rebuild()
        d, s = self.disks, self.springs
        V_n, V_t = contact_forces(d.pos, d.vel, d.rad, self.L, s.pairs, s.table, self.count,
                                  s.xi, self.model.k_t, mu, 0.0, d.force)
        k_i = 0.5 * np.sum(d.mass * d.vel**2, axis=1)
        return MdState(0.0, float(self.count), float(self.scale), 0.0, 0.0, V_n, V_t,
                       float(k_i.sum()), float(k_i.max()))

    def _integrate(self, mu, floor, ke_tol, min_md_steps, max_md_steps) -> RelaxResult:
        """``md_loop`` until it stops for a reason other than a full pair list (the list
        enlarged and the loop resumed); Ctrl-C and SIGTERM take effect when it returns
        (``interrupts.deferred``: numba boxes the returned MdState by calls into Python)."""
        c = self._constants(mu, floor, ke_tol, min_md_steps, max_md_steps)
        state = self._start(mu)
        while True:
            with deferred():
                status, state = md_loop(self.disks, self.L, self.springs, state, c)
            self.count, self.scale = int(state.count), float(state.scale)
            if status != LIST_FULL:
                break
            self._build(int(state.saved))
            state = state._replace(count=float(self.count), scale=1.0)
        f = self.force
        res = np.sum(f[:, :2] ** 2, axis=1) + (f[:, 2] / self.radii) ** 2
        return RelaxResult(status == CONVERGED, status, MESSAGES[status], int(state.steps),
                           float(state.V_n), float(res.max()), float(state.V_t),
                           float(state.K), float(state.K_max))

    def evaluate(self):
        """(V_n, V_t) and ``force`` at the current state, xi only clipped (dt = 0, at rest)."""
        d, s, m = self.disks, self.springs, self.model
        return contact_forces(d.pos, np.zeros_like(d.vel), d.rad, self.L, s.pairs, s.table,
                              self.count, s.xi, m.k_t, m.mu, 0.0, d.force)
