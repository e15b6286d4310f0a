"""Measurements of a bumpy packing: contacts of disks and of bodies, rattlers of rigid
bodies, and the counting of constraints against degrees of freedom.

A contact is a touching pair of disks of two bodies; a pair of bodies may hold several.
Each contact is one frictionless constraint (its force lies along its normal), and a body
has 3 degrees of freedom (x, y, u).  A rigid body held by frictionless contacts needs
d_f + 1 = 4 of them: with 3, force balance makes their lines of action meet in one point,
about which the body turns freely to first order.  So a body with fewer than
``RATTLER_CONTACTS`` = 4 contacts of disks (with the other non-rattlers, removed
iteratively) is a rattler; a larger ``rattler_threshold`` of the protocol applies as given.
Harmonic disks (the model smooth: no asperity outside the cores) keep the disks' rule,
``rattler_threshold`` contacts, and their 2 degrees of freedom.

With N' non-rattlers and N_c contacts between them the counting argument reads
N_c >= 3 N' - 1 (3 N' - 2 degrees of freedom beyond the global translations, plus one for
the pressure, as the paper's 2 N_c - N_m >= 3 N' - 1): ``excess`` = N_c - (3 N' - 1) is 0
for an isostatic packing, < 0 hypostatic, > 0 hyperstatic (2 N' - 1 on disks).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis import Analysis, Measurements, find_rattlers
from ..model import Configuration
from .engine import contacts, evaluate
from .model import BumpyModel

RATTLER_CONTACTS = 4


@dataclass(frozen=True)
class BumpyMeasurements(Measurements):
    """``analysis.Measurements`` (z_J = 2 N_c / N' over contacts of disks, n_m = 0) and:

    n_body_contacts -- touching pairs of bodies among the non-rattlers
    z_bodies        -- 2 n_body_contacts / N'
    contacts_per_pair -- N_c / n_body_contacts
    max_contacts_per_pair -- the most contacts of one pair of bodies
    excess          -- N_c - (3 N' - 1) (on disks N_c - (2 N' - 1)): 0 isostatic,
                       < 0 hypostatic, > 0 hyperstatic
    phi_bodies      -- the packing fraction of the bodies' real area (the union of their
                       disks; phi_J is the cores')
    """

    n_body_contacts: int = 0
    z_bodies: float = 0.0
    contacts_per_pair: float = 0.0
    max_contacts_per_pair: int = 0
    excess: int = 0
    phi_bodies: float = 0.0

    @property
    def verdict(self) -> str:
        return "isostatic" if self.excess == 0 else ("hypostatic" if self.excess < 0
                                                     else "hyperstatic")


def rattler_threshold_of(model: BumpyModel, rattler_threshold: int) -> int:
    """The contacts of disks a non-rattler needs (module docstring)."""
    return rattler_threshold if model.smooth else max(rattler_threshold, RATTLER_CONTACTS)


def analyse(config: Configuration, model: BumpyModel, rattler_threshold: int = 2) -> Analysis:
    """Rattlers removed and the measurements (``BumpyMeasurements``) of ``config``."""
    ct = contacts(config, model)
    e = evaluate(config, model)
    rattler = find_rattlers(config.N, ct.i, ct.j, rattler_threshold_of(model, rattler_threshold))
    kept = ~(rattler[ct.i] | rattler[ct.j])
    n_prime = int(config.N - rattler.sum())
    n_c = int(kept.sum())
    if n_c:
        _, per_pair = np.unique(np.column_stack([ct.i[kept], ct.j[kept]]), axis=0,
                                return_counts=True)
    else:
        per_pair = np.zeros(0, np.int64)
    d = config.positions[ct.j] - config.positions[ct.i]
    d -= config.box_length * np.round(d / config.box_length)
    r = np.linalg.norm(d, axis=1)
    residual = np.sum(e.forces**2, axis=1) + (e.torques / config.radii) ** 2
    dof = 2 if model.smooth else 3
    m = BumpyMeasurements(
        phi_J=config.phi,
        z_J=2.0 * n_c / n_prime if n_prime else 0.0,
        n_m=0.0, n_rattlers=int(rattler.sum()), n_contacts=n_c, n_mobilised=0,
        pressure=float(np.sum(r * ct.f_n) / (2.0 * config.box_length**2)),
        energy_per_particle=e.energy / config.N,
        max_residual=float(residual.max()),
        n_body_contacts=len(per_pair),
        z_bodies=2.0 * len(per_pair) / n_prime if n_prime else 0.0,
        contacts_per_pair=n_c / len(per_pair) if len(per_pair) else 0.0,
        max_contacts_per_pair=int(per_pair.max()) if len(per_pair) else 0,
        excess=n_c - (dof * n_prime - 1) if n_prime else 0,
        phi_bodies=config.phi * model.area / np.pi)
    return Analysis(m, rattler, ct, kept)
