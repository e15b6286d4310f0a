"""The workspace of bumpy disks under FIRE and compression, evaluation and contacts.

``BumpySystem`` offers what ``protocol.jam`` and its Python step use of a System (``phi``,
``L``, ``radii``, ``min_box_length``, ``set_box``, ``config``); ``BumpyFire`` is its
minimiser.  The bodies are stored in cell order (``system.cell_order``), their disks body
by body after them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..fire import FireParams
from ..interrupts import deferred
from ..model import Configuration, coincident, coincident_error
from ..result import CONVERGED, LIST_FULL, NOT_FINITE, MinimiseResult, Status
from ..system import cell_order
from . import kernels as K
from .geometry import asperity_angles
from .model import BumpyModel


class BumpySystem:
    """N bumpy bodies: centres, angles and core radii in cell order, their disks, the
    velocity and force buffers (N, 3: x, y, s = R u) and a Verlet list over the disks.

    Args:
        config: the start (copied).
        model: the bumpy model (its asperities).
        skin: Verlet skin as a fraction of the smallest core radius.
    """

    def __init__(self, config: Configuration, model: BumpyModel, skin: float = 0.05):
        self.model = model
        self.order = cell_order(config.positions, config.box_length, 2 * config.radii.max())
        self.radii = np.array(config.radii[self.order])
        self.pos = np.array(config.positions[self.order])
        self.u = np.array(config.angles[self.order])
        self.L = float(config.box_length)
        self.inv_rad = 1.0 / self.radii
        N, n = len(self.radii), model.n_asperities
        self.m = m = n + 1
        b, c = model.asperity if n else (0.0, 0.0)
        phase = asperity_angles(n)
        self.base = np.zeros((N * m, 2))
        self.drad = np.repeat(self.radii, m)
        for k in range(1, m):
            self.base[k::m, 0] = c * self.radii * math.cos(phase[k - 1])
            self.base[k::m, 1] = c * self.radii * math.sin(phase[k - 1])
            self.drad[k::m] = b * self.radii
        self.doff = np.zeros((N * m, 2))
        self.dpos = np.zeros((N * m, 2))
        self.ref = np.zeros((N * m, 2))
        self.scratch = np.zeros((N * m, 2))
        self.pairs = np.zeros((max(8 * N * m, 16), 2), dtype=np.int32)
        self.skin = skin * float(self.radii.min())
        self.vel = np.zeros((N, 3))
        self.force = np.zeros((N, 3))
        self.count, self.scale = 0, 1.0
        reach = max(1.0, b + c)
        self.min_box_length = 2.0 * (2.0 * float(self.radii.max()) * reach + self.skin)
        if not self.L > self.min_box_length:
            raise ValueError(f"box_length must exceed {self.min_box_length:.6g}, twice the "
                             f"largest interaction range (got {self.L:.6g})")
        self.rebuild()

    @property
    def N(self) -> int:
        return len(self.radii)

    @property
    def n_disks(self) -> int:
        return len(self.drad)

    @property
    def config(self) -> Configuration:
        """The bodies as a Configuration (centres, angles, core radii), in input order."""
        back = np.empty_like(self.order)
        back[self.order] = np.arange(len(self.order))
        return Configuration(self.pos[back], self.u[back], self.radii[back], self.L)

    @property
    def phi(self) -> float:
        """Packing fraction of the cores, sum pi R_i^2 / L^2 (the reference disks)."""
        return float(np.pi * np.sum(self.radii**2) / self.L**2)

    def set_box(self, L: float) -> None:
        """Rescale the box to side L, the centres affinely (angles unchanged); the list is
        kept (its ``scale``) until the disks' moves use up the skin."""
        lam = L / self.L
        self.pos *= lam
        self.scale *= lam
        self.L = L

    def rebuild(self) -> None:
        """Build the disk pair list at the current state (enlarged if needed)."""
        K.place(self.pos, self.u, self.m, self.base, self.doff, self.dpos)
        while True:
            self.count = K.build(self.dpos, self.drad, self.L, self.skin, self.m, self.pairs,
                                 self.ref, self.scratch)
            self.scale = 1.0
            if self.count <= len(self.pairs):
                return
            self.pairs = np.zeros((2 * self.count, 2), dtype=np.int32)

    def energy(self, cores_only: bool = False) -> float:
        """V at the current state, with ``force`` set (the list rebuilt first: exact)."""
        self.rebuild()
        return float(K.energy_forces(self.inv_rad, self.L, self.dpos, self.doff, self.drad,
                                     self.m, self.pairs, self.count, cores_only, self.force))

    def contact_rows(self) -> np.ndarray:
        """``kernels.contact_table``'s rows at the current state (body indices in cell order)."""
        self.rebuild()
        out = np.zeros((self.count, 9))
        k = K.contact_table(self.pos, self.L, self.dpos, self.drad, self.m, self.pairs,
                            self.count, out)
        return out[:k]


class BumpyFire:
    """FIRE 2.0 on bumpy bodies (``kernels.fire_loop``), with ``FireParams``: the same
    parameters and stopping rule as the rough disks', the angle's inertia R_i^2 times
    ``inertia`` and dt_max divided by sqrt(``BumpyModel.stiffness``)."""

    name: ClassVar[str] = "fire"

    def __init__(self, params: FireParams = FireParams()):
        self.params = params

    def minimise(self, system: BumpySystem, surface=None, floor: float = 0.0,
                 confirm: bool | None = None) -> MinimiseResult:
        """Minimise V from rest: the bodies with all their disks (``surface`` the system's
        model or None), or their cores alone as frictionless disks (a smooth surface, such
        as the protocol's ``smooth_disks()`` for the random start).  ``confirm`` is accepted
        for the protocol's interface: the distances are recomputed at every step, the list
        complete, so a minimum needs no confirmation."""
        cores = surface is not None and surface is not system.model and surface.smooth
        if not cores and surface is not None and surface != system.model:
            raise ValueError(f"a BumpySystem relaxes its own model or smooth disks "
                             f"(got {surface!r})")
        p = self.params
        smooth = cores or system.model.smooth
        dt_max = p.dt_max if smooth else p.dt_max / math.sqrt(system.model.stiffness())
        c = np.array([p.tol, p.max_iter, dt_max, min(p.dt_min, dt_max), p.n_delay, p.f_inc,
                      p.f_dec, p.alpha_start, p.f_alpha, 1.0 / p.inertia, floor, system.skin,
                      float(cores)])
        st = np.array([min(p.dt_start, dt_max), p.alpha_start, 0.0, 0.0, system.count, 0.0,
                       0.0, system.scale])
        system.vel.fill(0.0)
        while True:
            st[K.ST_NPAIRS], st[K.ST_SCALE] = system.count, system.scale
            try:
                with deferred():
                    status = K.fire_loop(system.pos, system.u, system.inv_rad, system.L,
                                         system.m, system.base, system.doff, system.dpos,
                                         system.drad, system.pairs, system.ref, system.scratch,
                                         system.vel, system.force, st, c)
            except ZeroDivisionError:
                raise coincident_error(system.pos, system.L, system.order) from None
            system.count, system.scale = int(st[K.ST_NPAIRS]), float(st[K.ST_SCALE])
            if status == NOT_FINITE and coincident(system.pos, system.L):
                raise coincident_error(system.pos, system.L, system.order)
            if status != LIST_FULL:
                break
            system.pairs = np.zeros((2 * system.count, 2), dtype=np.int32)
            system.rebuild()
        return MinimiseResult(Status(status), int(st[K.ST_IT]), 0, float(st[K.ST_V]),
                              float(st[K.ST_RES]))


def engine(model: BumpyModel, config: Configuration, params, fire: FireParams = FireParams(),
           lbfgs=None):
    """(state, minimiser) for ``protocol.jam``: a BumpySystem and BumpyFire."""
    if params.minimiser not in model.RELAXATIONS:
        raise ValueError(f"minimiser must be 'fire' for the bumpy model (got "
                         f"{params.minimiser!r})")
    return BumpySystem(config, model, fire.skin), BumpyFire(fire)


# ---------------------------------------------------------------- model-level functions

@dataclass(frozen=True, eq=False)
class BumpyEvaluation:
    """V and its exact negative gradients: forces (N, 2) = -dV/dx_i, torques (N,) = -dV/du_i."""

    energy: float
    forces: np.ndarray
    torques: np.ndarray


def _back(system: BumpySystem) -> np.ndarray:
    back = np.empty_like(system.order)
    back[system.order] = np.arange(len(system.order))
    return back


def evaluate(config: Configuration, model: BumpyModel) -> BumpyEvaluation:
    """V, F_i and tau_i of ``config`` (bodies in input order)."""
    s = BumpySystem(config, model, skin=0.0)
    try:
        V = s.energy()
    except ZeroDivisionError:
        raise coincident_error(config.positions, config.box_length) from None
    f = s.force[_back(s)]
    return BumpyEvaluation(V, f[:, :2].copy(), f[:, 2] * config.radii)


@dataclass(frozen=True, eq=False)
class BumpyContacts:
    """Every touching pair of disks of two bodies (arrays of length n_contacts, i < j).

    i, j: the bodies; k_i, k_j: their disks (0 the core, 1..n the asperities); delta: the
    overlap; f_n, f_t: the force on j along the unit vector n from x_i to x_j and along
    t = (-n_y, n_x) (so |f_t / f_n| is the contact's friction-like ratio); x, y: the contact
    point (in the box frame, not wrapped); mobilised: none (a disk contact's force is along
    its normal).  A pair of bodies may hold several contacts.
    """

    FIELDS: ClassVar[tuple] = ("i", "j", "k_i", "k_j", "delta", "f_n", "f_t", "x", "y",
                               "mobilised")

    i: np.ndarray
    j: np.ndarray
    k_i: np.ndarray
    k_j: np.ndarray
    delta: np.ndarray
    f_n: np.ndarray
    f_t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    mobilised: np.ndarray

    def __len__(self) -> int:
        return len(self.i)

    def pairs(self) -> np.ndarray:
        """(P, 2) the distinct pairs of touching bodies."""
        if not len(self.i):
            return np.zeros((0, 2), np.int64)
        return np.unique(np.column_stack([self.i, self.j]), axis=0)


def contacts(config: Configuration, model: BumpyModel) -> BumpyContacts:
    """The touching disk pairs of ``config``, sorted by (i, j, k_i, k_j), input indices."""
    s = BumpySystem(config, model, skin=0.0)
    try:
        out = s.contact_rows()
    except ZeroDivisionError:
        raise coincident_error(config.positions, config.box_length) from None
    a, b = s.order[out[:, 0].astype(np.int64)], s.order[out[:, 1].astype(np.int64)]
    ka, kb = out[:, 2].astype(np.int64), out[:, 3].astype(np.int64)
    swap = a > b            # seen from the other body: the force on i is -F, n -> -n
    i, j = np.where(swap, b, a), np.where(swap, a, b)
    k_i, k_j = np.where(swap, kb, ka), np.where(swap, ka, kb)
    f_n = out[:, 5]                             # (-F).(-n) = F.n; (-F).(-t) = F.t
    o = np.lexsort((k_j, k_i, j, i))
    return BumpyContacts(i[o], j[o], k_i[o], k_j[o], out[o, 4], f_n[o], out[o, 6], out[o, 7],
                         out[o, 8], np.zeros(len(o), bool))
