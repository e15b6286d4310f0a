"""What a Coulomb packing is: energies, forces, contacts, measurements, equilibrium matrix.

A contact is a listed pair with delta = R_i + R_j - r > 0; f_n = k_n delta (k_n = 1) and
f_t = -k_t xi are the components of the force on j along n and t, and the contact is
mobilised when |f_t| >= mu f_n (1 - mobilised_tol).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis import Analysis, Measurements, contact_frames, find_rattlers
from ..model import Configuration
from .kernels import contact_table
from .params import CoulombModel
from .workspace import CoulombWorkspace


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
    s = ws.springs
    n = contact_table(ws.pos, ws.radii, ws.L, s.pairs, s.table, ws.count, s.xi, model.k_t, out)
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
