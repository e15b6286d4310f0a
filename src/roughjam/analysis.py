"""Measurements on a packing: rattlers, z_J, phi_J, n_m, pressure, force ratios.

With N' non-rattlers, N_c contacts between them and N_m of those fully
mobilised (omega on a linear piece of the profile):

    z_J = 2 N_c / N',    n_m = N_m / N'

The pressure is the virial one, P = -dV/dA = sum_c r_c f_n,c / (2 L^2) (an
affine dilation leaves every theta_ij unchanged).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .model import Configuration, Contacts, Surface, contacts, evaluate


def find_rattlers(N: int, i: np.ndarray, j: np.ndarray, threshold: int) -> np.ndarray:
    """Boolean mask of rattlers: iteratively remove particles with < threshold contacts."""
    rattler = np.zeros(N, dtype=bool)
    while True:
        keep = ~(rattler[i] | rattler[j])
        z = np.bincount(i[keep], minlength=N) + np.bincount(j[keep], minlength=N)
        new = (z < threshold) & ~rattler
        if not new.any():
            return rattler
        rattler |= new


@dataclass(frozen=True)
class Measurements:
    """Observables of a packing (counts and per-particle numbers use non-rattlers)."""

    phi_J: float
    z_J: float
    n_m: float
    n_rattlers: int
    n_contacts: int
    n_mobilised: int
    pressure: float
    energy_per_particle: float
    max_residual: float

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True, eq=False)
class Analysis:
    """Measurements, the rattler mask and all contacts (with a mask of those kept)."""

    measurements: Measurements
    rattler: np.ndarray
    contacts: Contacts
    kept: np.ndarray

    def force_ratio(self, mu: float | None = None) -> np.ndarray:
        """|f_t / f_n| (or |f_t / (mu f_n)|) over the contacts between non-rattlers."""
        c = self.contacts
        r = np.abs(c.f_t[self.kept] / c.f_n[self.kept])
        return r / mu if mu else r


def analyse(config: Configuration, surface: Surface, rattler_threshold: int = 2) -> Analysis:
    """Remove rattlers and measure the packing; see the module docstring."""
    ct = contacts(config, surface)
    e = evaluate(config, surface)
    rattler = find_rattlers(config.N, ct.i, ct.j, rattler_threshold)
    kept = ~(rattler[ct.i] | rattler[ct.j])
    n_prime = int(config.N - rattler.sum())
    n_c = int(kept.sum())
    n_mob = int((ct.mobilised & kept).sum())
    d = config.positions[ct.j] - config.positions[ct.i]
    d -= config.box_length * np.round(d / config.box_length)
    r = np.linalg.norm(d, axis=1)
    residual = np.sum(e.forces**2, axis=1) + (e.torques / config.radii) ** 2
    m = Measurements(
        phi_J=config.phi,
        z_J=2.0 * n_c / n_prime if n_prime else 0.0,
        n_m=n_mob / n_prime if n_prime else 0.0,
        n_rattlers=int(rattler.sum()),
        n_contacts=n_c,
        n_mobilised=n_mob,
        pressure=float(np.sum(r * ct.f_n) / (2.0 * config.box_length**2)),
        energy_per_particle=e.energy / config.N,
        max_residual=float(residual.max()),
    )
    return Analysis(m, rattler, ct, kept)
