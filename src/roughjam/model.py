"""The user-facing model: configurations, energy, forces, torques and contacts.

The energy is the paper's V_N = sum_{i<j} v(h_ij) with v(h) = h^2 Theta(-h)/2
and h_ij = |x_i - x_j| - R_i - R_j + (R_i + R_j) f(omega_ij); the compiled
kernels are in ``roughjam.kernels``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real
from typing import ClassVar

import numpy as np

from . import kernels
from .neighbours import PairList
from .surfaces import Surface


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class Configuration:
    """N disks in a periodic square box.

    Attributes:
        positions: (N, 2) centres x_i.
        angles: (N,) orientations u_i (radians, never wrapped).
        radii: (N,) radii R_i > 0.
        box_length: side L > 0 of the periodic box.
    """

    positions: np.ndarray
    angles: np.ndarray
    radii: np.ndarray
    box_length: float

    def __post_init__(self):
        pos, ang, rad = (_frozen(a) for a in (self.positions, self.angles, self.radii))
        if pos.ndim != 2 or pos.shape[1] != 2:
            raise ValueError(f"positions must have shape (N, 2) (got {pos.shape})")
        N = pos.shape[0]
        if N < 2:
            raise ValueError(f"positions must hold at least 2 particles (got {N})")
        for name, a in (("angles", ang), ("radii", rad)):
            if a.shape != (N,):
                raise ValueError(f"{name} must have shape ({N},) like positions (got {a.shape})")
        for name, a in (("positions", pos), ("angles", ang), ("radii", rad)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be finite (found NaN or inf)")
        if np.any(rad <= 0):
            raise ValueError("radii must be > 0")
        L = self.box_length
        if not (isinstance(L, Real) and not isinstance(L, bool) and math.isfinite(L) and L > 0):
            raise ValueError(f"box_length must be a finite number > 0 (got {L!r})")
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "angles", ang)
        object.__setattr__(self, "radii", rad)
        object.__setattr__(self, "box_length", float(L))

    @property
    def N(self) -> int:
        return self.positions.shape[0]

    @property
    def phi(self) -> float:
        """Packing fraction of the reference disks, sum_i pi R_i^2 / L^2."""
        return float(np.pi * np.sum(self.radii**2) / self.box_length**2)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """V and its exact negative gradients: forces (N, 2) = -dV/dx_i, torques (N,) = -dV/du_i."""

    energy: float
    forces: np.ndarray
    torques: np.ndarray


@dataclass(frozen=True, eq=False)
class Contacts:
    """Every overlapping pair, h_ij < 0 (arrays of length n_contacts, i < j).

    f_n = -h > 0 and f_t = h (R_i + R_j) f'(omega) / r are the components of the
    force on j along the unit vector from i to j and its left normal;
    ``mobilised`` marks the fully mobilised contacts (``Surface.mobilised``: for the
    triangle profile omega on a linear piece, |f'| = mu > 0).  Every model's contacts
    hold i, j, f_n, f_t and mobilised, and name in ``FIELDS`` the arrays they hold (the
    datasets of a packing file's /contacts).
    """

    FIELDS: ClassVar[tuple] = ("i", "j", "h", "omega", "f_n", "f_t", "mobilised")

    i: np.ndarray
    j: np.ndarray
    h: np.ndarray
    omega: np.ndarray
    f_n: np.ndarray
    f_t: np.ndarray
    mobilised: np.ndarray

    def __len__(self) -> int:
        return len(self.i)


def coincident(positions: np.ndarray, L: float) -> bool:
    """True if two particles are at the same centre (modulo the box)."""
    wrapped = np.mod(np.asarray(positions), L)
    return len(np.unique(wrapped, axis=0)) < len(wrapped)


def coincident_error(positions: np.ndarray, L: float, order=None) -> ValueError:
    """A ValueError naming two particles at the same centre (modulo the box).

    The kernels divide by the distance of each pair, so such a configuration has no
    defined force.  ``order`` maps stored indices back to the caller's.
    """
    wrapped = np.mod(np.asarray(positions), L)
    _, first, inverse, counts = np.unique(wrapped, axis=0, return_index=True,
                                          return_inverse=True, return_counts=True)
    dup = np.flatnonzero(counts[inverse.ravel()] > 1)
    if len(dup) < 2:
        return ValueError("positions must be distinct: two particles are at the same centre")
    i, j = sorted(int(k if order is None else order[k]) for k in dup[:2])
    return ValueError(f"positions must be distinct: particles {i} and {j} are at the same "
                      f"centre {tuple(float(x) for x in wrapped[dup[0]])}")


def check_box(config: Configuration, surface: Surface, skin: float = 0.0) -> float:
    """Return 1 + max f; reject boxes too small for the minimum-image convention."""
    reach = 1.0 + surface.max_f
    rc = 2.0 * float(config.radii.max()) * reach + skin
    if not rc < 0.5 * config.box_length:
        raise ValueError(
            f"box_length must exceed {2 * rc:.6g}, twice the largest interaction range "
            f"(got {config.box_length:.6g})")
    return reach


def _pair_list(config: Configuration, surface: Surface):
    reach = check_box(config, surface)
    pos = np.array(config.positions)
    plist = PairList(config.N, reach, skin=0.0, angles=not surface.smooth)
    plist.build(pos, config.radii, config.box_length)
    return pos, plist, reach


def evaluate(config: Configuration, surface: Surface) -> Evaluation:
    """V_N, forces F_i = -dV/dx_i and torques tau_i = -dV/du_i of a configuration."""
    pos, plist, reach = _pair_list(config, surface)
    force = np.zeros((config.N, 3))
    arc = None if surface.smooth else config.radii * config.angles
    try:
        V = kernels.energy_forces(pos, arc, config.box_length, plist.pairs, plist.table,
                                  plist.count, surface.params, force)
    except ZeroDivisionError:
        raise coincident_error(config.positions, config.box_length) from None
    return Evaluation(float(V), force[:, :2].copy(), force[:, 2] * config.radii)


def contacts(config: Configuration, surface: Surface) -> Contacts:
    """All pairs with h_ij < 0, with their normal and tangential forces."""
    pos, plist, reach = _pair_list(config, surface)
    out = np.zeros((plist.count, 7))
    try:
        c = kernels.contact_data(pos, config.angles, config.radii, config.box_length,
                                 plist.pairs, plist.count, surface.params, reach**2,
                                 not surface.smooth, out)
    except ZeroDivisionError:
        raise coincident_error(config.positions, config.box_length) from None
    out = out[:c]
    mobilised = surface.mobilised(out[:, 6])
    return Contacts(out[:, 0].astype(np.int64), out[:, 1].astype(np.int64), out[:, 2],
                    out[:, 3], out[:, 4], out[:, 5], mobilised)
