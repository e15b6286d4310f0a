"""The state that minimisers work on: a configuration in cell order with its pair list.

``System`` holds the positions, angles and radii stored in cell order (neighbours
close in memory), the arc lengths s_i = R_i u_i that the kernels take, the force
and velocity buffers, and a Verlet ``PairList`` whose range covers the roughest
surface the system will see.  It knows no minimiser: ``fire.Fire`` and
``lbfgs.Lbfgs`` take a system and change it in place.
"""
from __future__ import annotations

from collections import namedtuple
from typing import Callable

import numpy as np

from .interrupts import deferred
from .model import Configuration, check_box, coincident, coincident_error
from .neighbours import PairList
from .result import LIST_FULL, NOT_FINITE
from .surfaces import Surface

Neighbours = namedtuple("Neighbours", "pairs table ref rank reach skin angles")
Neighbours.__doc__ = """The pair list as the compiled loops take it (``neighbours.build_pairs``).

pairs, table, ref, rank: the arrays of ``neighbours.PairList``; reach = 1 + max f;
skin in units of length; angles: whether the table holds the pair directions."""


def cell_order(pos: np.ndarray, L: float, size: float) -> np.ndarray:
    """A permutation sorting particles by square cells of side >= ``size``, row by row."""
    nc = max(1, int(L / size))
    cell = np.floor(np.mod(pos, L) / L * nc).astype(np.int64).clip(0, nc - 1)
    return np.lexsort((cell[:, 1], cell[:, 0]))


class System:
    """N disks under minimisation and compression, stored in cell order.

    Args:
        config: the starting configuration (copied).
        surface: the roughest surface the system will be minimised with; it sets the
            pair range (1 + max f).
        skin: Verlet skin as a fraction of the smallest radius.

    Attributes:
        order: the permutation from input order to cell order.
        pos: (N, 2) centres, in cell order (as are the arrays below).
        u: (N,) angles.
        radii: (N,) radii.
        arc: (N,) arc lengths R_i u_i.
        vel: (N, 3) velocities of (x_i, y_i, s_i).
        force: (N, 3) generalised forces (F_x, F_y, tau_i / R_i).
        L: box side.
        plist: the ``PairList``.
    """

    def __init__(self, config: Configuration, surface: Surface, skin: float):
        self.order = cell_order(config.positions, config.box_length, 2 * config.radii.max())
        self.radii = config.radii[self.order]
        self.pos = config.positions[self.order]
        self.u = config.angles[self.order]
        self.L = config.box_length
        self.skin = skin * float(self.radii.min())
        self.reach = check_box(config, surface, self.skin)
        self.plist = PairList(config.N, self.reach, self.skin, rank=self.order,
                              angles=not surface.smooth)
        self.vel = np.zeros((config.N, 3))
        self.force = np.zeros((config.N, 3))
        self.inv_rad = 1.0 / self.radii
        self.arc = self.radii * self.u
        # the smallest side for which the minimum-image convention holds
        self.min_box_length = 2.0 * (2.0 * float(self.radii.max()) * self.reach + self.skin)
        self.plist.build(self.pos, self.radii, self.L)

    @property
    def N(self) -> int:
        return len(self.radii)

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

        The pair list is kept (its ``scale`` records the rescaling); the minimisers
        rebuild it when the rescaling and the moves since the build have used up the skin.
        """
        lam = L / self.L
        self.pos *= lam
        self.plist.scale *= lam
        self.L = L

    def prepare(self, surface: Surface) -> None:
        """Check that ``surface`` fits the pair range; give the list angles if it is rough."""
        if 1.0 + surface.max_f > self.reach:
            raise ValueError(f"surface reaches beyond this system's pair range (max f = "
                             f"{surface.max_f:.3g}); make the System with the roughest surface")
        if not surface.smooth and not self.plist.angles:
            self.plist.angles = True
            self.rebuild()

    def rebuild(self) -> None:
        """Build the pair list afresh at the current positions (enlarged if needed)."""
        self.plist.build(self.pos, self.radii, self.L)

    def neighbours(self) -> Neighbours:
        p = self.plist
        return Neighbours(p.pairs, p.table, p.ref, p.rank, self.reach, self.skin, p.angles)

    def fresh(self) -> bool:
        """True if the pair list was built at exactly the current positions."""
        return self.plist.scale == 1.0 and np.array_equal(self.pos, self.plist.ref)

    def run(self, loop: Callable[[], tuple[int, int, float]]) -> int:
        """Call a compiled loop until it stops for a reason other than a full pair list.

        ``loop()`` runs on ``self.neighbours()`` and returns (status, pair count, scale);
        on LIST_FULL the list is rebuilt (enlarged) and the loop called again, resuming
        from the state it left.  Returns the final status.  Two particles at the same
        centre raise a ValueError naming them (``model.coincident_error``): the serial
        kernels raise ZeroDivisionError there, the parallel ones give a non-finite force.
        Ctrl-C and SIGTERM during ``loop()`` take effect when it returns
        (``interrupts.deferred``).
        """
        while True:
            try:
                with deferred():
                    status, count, scale = loop()
            except ZeroDivisionError:
                raise coincident_error(self.pos, self.L, self.order) from None
            self.plist.count, self.plist.scale = count, scale
            if status == NOT_FINITE and coincident(self.pos, self.L):
                raise coincident_error(self.pos, self.L, self.order)
            if status != LIST_FULL:
                return status
            self.rebuild()
