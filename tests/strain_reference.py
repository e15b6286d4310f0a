"""An independent reference for the elastic moduli: finite strain and re-minimisation.

The engine's box is square, so a sheared box needs its own code.  This module writes the
pair model in numpy for a general box matrix Lambda (columns: the box vectors; periodic
images d -> d - Lambda round(Lambda^-1 d)), with the paper's triangle profile written out
piece by piece (not the engine's branch-free form), the energy's first derivatives only, and
re-minimises by solving grad V = 0 with Newton steps on a finite-difference Jacobian of
grad V (the first particle held fixed), which reaches |grad V| ~ 1e-16 where a line search
on V (scipy.optimize.minimize) stalls at |grad V| ~ 1e-10.  Moduli are central differences of the virial stress
sigma_ab = (1/A) sum_c h (grad_d h)_a d_b over strains exp(+-delta E):

    B = -dp/d ln A,  G_simple = d sigma_xy / dgamma,  G_pure = d(sigma_xx - sigma_yy)/dgamma / 4.

Only the non-rattlers are kept (the strains are too small to bring a rattler into contact).
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg


def tri(x, eps):
    """Tri_eps(x) and Tri'_eps(x), period 1, the paper's five pieces on [0, 1)."""
    x = np.mod(x, 1.0)
    pieces = [x < eps, x < 0.5 - eps, x < 0.5 + eps, x < 1 - eps, np.ones_like(x, bool)]
    value = np.select(pieces, [-x**2 / (2 * eps) + 0.25 - eps / 2, -x + 0.25,
                               (x - 0.5)**2 / (2 * eps) - 0.25 + eps / 2, x - 0.75,
                               -(x - 1)**2 / (2 * eps) + 0.25 - eps / 2])
    slope = np.select(pieces, [-x / eps, -np.ones_like(x), (x - 0.5) / eps, np.ones_like(x),
                               -(x - 1) / eps])
    return value, slope


class PairModel:
    """V of N disks (x, s = R u) in the periodic box ``box`` (2 x 2 matrix of box vectors)."""

    def __init__(self, radii, surface):
        self.radii = np.asarray(radii, float)
        self.n, self.mu, self.eps = surface.n, surface.mu, surface.eps
        self.i, self.j = np.triu_indices(len(self.radii), 1)

    def profile(self, omega):
        k = self.n / (2 * math.pi)
        t, dt = tri(k * omega, self.eps)
        return self.mu / k * t, self.mu * dt

    def contacts(self, x, s, box):
        """(i, j, d, h, grad_d h, f') of the overlapping pairs."""
        d = x[self.j] - x[self.i]
        d -= np.round(d @ np.linalg.inv(box).T) @ box.T
        r = np.linalg.norm(d, axis=1)
        R = self.radii[self.i] + self.radii[self.j]
        omega = (s[self.i] + s[self.j]) / R - np.arctan2(d[:, 1], d[:, 0])
        f, fp = self.profile(omega)
        h = r - R + R * f
        c = h < 0
        n = d[c] / r[c, None]
        t = np.stack([-n[:, 1], n[:, 0]], axis=1)
        gd = n - (R[c] * fp[c] / r[c])[:, None] * t
        return self.i[c], self.j[c], d[c], h[c], gd, fp[c]

    def gradient(self, x, s, box):
        """(dV/dx (N, 2), dV/ds (N,))."""
        i, j, _, h, gd, fp = self.contacts(x, s, box)
        gx, gs = np.zeros_like(x), np.zeros_like(s)
        np.add.at(gx, j, h[:, None] * gd)
        np.add.at(gx, i, -h[:, None] * gd)
        np.add.at(gs, i, h * fp)
        np.add.at(gs, j, h * fp)
        return gx, gs

    def stress(self, x, s, box):
        _, _, d, h, gd, _ = self.contacts(x, s, box)
        return np.einsum("c,ca,cb->ab", h, gd, d) / abs(np.linalg.det(box))


def relax(model, x, s, box, rough, step=1e-9, iterations=30):
    """Solve grad V = 0 from (x, s) by Newton steps (least-squares, so zero modes are
    harmless) on a central-difference Jacobian of grad V (absolute step ``step``, well
    inside a rounded corner of the profile); particle 0 fixed.  Returns (x, s, max |grad V|)."""
    N = len(x)

    def unpack(z):
        xx = x.copy()
        xx[1:] = z[:2 * (N - 1)].reshape(-1, 2)
        return xx, (z[2 * (N - 1):] if rough else s)

    def residual(z):
        gx, gs = model.gradient(*unpack(z), box)
        return np.concatenate([gx[1:].ravel(), gs]) if rough else gx[1:].ravel()

    z = np.concatenate([x[1:].ravel(), s]) if rough else x[1:].ravel()
    g = residual(z)
    for _ in range(iterations):
        J = np.empty((len(z), len(z)))
        for k in range(len(z)):
            e = np.zeros(len(z))
            e[k] = step
            J[:, k] = (residual(z + e) - residual(z - e)) / (2 * step)
        z_new = z - np.linalg.lstsq(J, g, rcond=1e-12)[0]
        g_new = residual(z_new)
        if np.abs(g_new).max() >= np.abs(g).max():
            break
        z, g = z_new, g_new
    xx, ss = unpack(z)
    return xx, ss, float(np.abs(g).max())


def finite_strain_moduli(config, surface, rattler, delta=1e-7):
    """(B, G_simple, G_pure, largest residual) by central differences over exp(+-delta E)."""
    keep = ~np.asarray(rattler)
    x0 = np.array(config.positions)[keep]
    s0 = (config.radii * config.angles)[keep]
    model = PairModel(config.radii[keep], surface)
    rough = not surface.smooth
    box0 = config.box_length * np.eye(2)
    strains = {"dilation": np.eye(2), "simple": np.array([[0.0, 1.0], [0.0, 0.0]]),
               "pure": np.diag([1.0, -1.0])}
    sig, worst = {}, 0.0
    for name, E in strains.items():
        for sign in (1, -1):
            F = scipy.linalg.expm(sign * delta * E)
            x, s, res = relax(model, x0 @ F.T, s0, F @ box0, rough)
            worst = max(worst, res)
            sig[name, sign] = model.stress(x, s, F @ box0)
    p = {k: -np.trace(v) / 2 for k, v in sig.items()}
    B = -(p["dilation", 1] - p["dilation", -1]) / (4 * delta)
    sxy = {k: 0.5 * (v[0, 1] + v[1, 0]) for k, v in sig.items()}
    G_simple = (sxy["simple", 1] - sxy["simple", -1]) / (2 * delta)
    dev = {k: v[0, 0] - v[1, 1] for k, v in sig.items()}
    G_pure = (dev["pure", 1] - dev["pure", -1]) / (8 * delta)
    return B, G_simple, G_pure, worst
