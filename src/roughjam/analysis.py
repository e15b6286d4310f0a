"""Measurements on a packing: rattlers, z_J, phi_J, n_m, pressure, force ratios.

With N' non-rattlers, N_c contacts between them and N_m of those fully
mobilised (omega on a linear piece of the profile):

    z_J = 2 N_c / N',    n_m = N_m / N'

The pressure is the virial one, P = -dV/dA = sum_c r_c f_n,c / (2 L^2) (an
affine dilation leaves every theta_ij unchanged).

``equilibrium_matrix`` maps the contact forces to the forces and torques they exert
on the non-rattlers, for counting states of self-stress and floppy modes.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import scipy.sparse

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


def measurement_error(m: dict, N: int | None = None) -> str | None:
    """Why the measurements ``m`` of a jammed packing cannot be right, or None.

    Every value must be finite, phi_J in (0, 4), z_J in [0, N - 1], n_m in [0, z_J / 2],
    n_rattlers in [0, N], and pressure, energy and residual >= 0.  Catches a table or
    file whose numbers were damaged after the jam.
    """
    upper = math.inf if N is None else N
    bounds = {"phi_J": (0.0, 4.0), "z_J": (0.0, max(upper - 1, 0)), "n_rattlers": (0, upper),
              "pressure": (0.0, math.inf), "energy_per_particle": (0.0, math.inf),
              "max_residual": (0.0, math.inf)}
    for key, (lo, hi) in bounds.items():
        if key not in m:
            continue
        v = float(m[key])
        if not (math.isfinite(v) and lo <= v <= hi) or (key == "phi_J" and v == 0.0):
            return f"{key} = {v!r} is out of range"
    if "n_m" in m:
        v, z = float(m["n_m"]), float(m.get("z_J", math.inf))
        if not (math.isfinite(v) and 0.0 <= v <= z / 2):
            return f"n_m = {v!r} is out of range [0, z_J / 2]"
    return None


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


def contact_frames(config: Configuration, analysis: Analysis):
    """(n, t, r, columns) of the contacts between non-rattlers, for equilibrium matrices.

    n is the unit vector from i to j, t = (-n_y, n_x), r = |d|; ``columns(vec, torque)``
    is the (3 N', contacts) matrix with +vec on j, -vec on i and ``torque`` on the
    tau / R rows of both, the rows ordered (F_x, F_y, tau / R) per non-rattler; with
    ``sparse`` True a ``scipy.sparse.csc_matrix`` of the same entries.
    """
    ct, k = analysis.contacts, analysis.kept
    row = np.cumsum(~analysis.rattler) - 1
    i, j = ct.i[k], ct.j[k]
    d = config.positions[j] - config.positions[i]
    d -= config.box_length * np.round(d / config.box_length)
    r = np.linalg.norm(d, axis=1)
    n = d / r[:, None]
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    rows, m = 3 * int(row[-1] + 1), np.arange(len(i))

    def columns(vec, torque, sparse=False):
        if sparse:
            tq = np.broadcast_to(torque, m.shape)
            entries = [(3 * row[j] + a, vec[:, a]) for a in range(2)]
            entries += [(3 * row[i] + a, -vec[:, a]) for a in range(2)]
            entries += [(3 * row[i] + 2, tq), (3 * row[j] + 2, tq)]
            r_, v_ = (np.concatenate(x) for x in zip(*entries))
            out = scipy.sparse.csc_matrix((v_, (r_, np.tile(m, 6))), shape=(rows, len(i)))
            out.eliminate_zeros()
            return out
        out = np.zeros((rows, len(i)))
        for a in range(2):
            out[3 * row[j] + a, m] = vec[:, a]
            out[3 * row[i] + a, m] = -vec[:, a]
        out[3 * row[i] + 2, m] = torque
        out[3 * row[j] + 2, m] = torque
        return out

    return n, t, r, columns


def equilibrium_matrix(config: Configuration, surface: Surface, analysis: Analysis,
                       sparse: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(A, f): the force-balance equations of the non-rattlers, A f = (F, tau / R).

    Rows: F_x, F_y and tau / R of each non-rattler, in index order.  Columns: the
    unknowns of the contacts between non-rattlers.  With n the unit vector from i to j,
    t = (-n_y, n_x), r = |d| and R = R_i + R_j, the force on j is f_n n + f_t t
    (minus that on i) and tau_i / R_i = tau_j / R_j = -h f'(omega) = -f_t r / R, so

        column of f_n:  +n on j, -n on i
        column of f_t:  +t on j, -t on i, -r / R on the torques of i and j.

    A contact has the two unknowns (f_n, f_t), the paper's counting; a fully mobilised
    one has f_t = (f_t / f_n) f_n fixed by the profile, hence the single column
    f_n-column + (f_t / f_n) f_t-column; on smooth disks (mu = 0) only f_n.  ``f`` holds
    the packing's contact forces in the same order, so A f is their total generalised
    force (~0 at force balance).  Each null vector of A is a state of self-stress; A has
    at most 3 N' - 2 independent rows (sum_i F_i = 0 identically), and 3 N' - 2 - rank A
    counts the linear floppy modes (for mu > 0).  The paper's count 2 N_c - N_m >= 3 N' - 1
    assumes rank A = 3 N' - 2.  With ``sparse`` True, A is a ``scipy.sparse.csc_matrix``
    (at most 6 entries a column), for N' in the thousands.
    """
    ct, k = analysis.contacts, analysis.kept
    i, j = ct.i[k], ct.j[k]
    n, t, r, columns = contact_frames(config, analysis)
    normal = columns(n, 0.0, sparse)
    f_n, f_t = ct.f_n[k], ct.f_t[k]
    if surface.smooth:
        return normal, f_n
    tangential = columns(t, -r / (config.radii[i] + config.radii[j]), sparse)
    mob = ct.mobilised[k]
    ratio = f_t[mob] / f_n[mob]
    if sparse:
        A = scipy.sparse.hstack([normal[:, ~mob], tangential[:, ~mob],
                                 normal[:, mob] + tangential[:, mob] @ scipy.sparse.diags(ratio)],
                                format="csc")
    else:
        A = np.hstack([normal[:, ~mob], tangential[:, ~mob],
                       normal[:, mob] + ratio * tangential[:, mob]])
    return A, np.concatenate([f_n[~mob], f_t[~mob], f_n[mob]])
