"""The rounding floor of FIRE's residual at a rough state (docs/minimisers.md).

    python benchmarks/rounding_floor.py tests/data/fire-capped-n100-mu10-seed1.npz [n mu eps]

Prints the Hessian's extreme eigenvalues against FIRE's time step, the residual of the
same state moved by exact symmetries (a translation, a turn of every angle by 2 pi), the
float64 forces against extended precision (numpy.longdouble) at the same coordinates,
and the residuals of shifted Newton steps with the exact Hessian in both precisions.
"""
import sys

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

import roughjam as rj
from roughjam import mechanics

LD = np.longdouble


def load(path):
    d = np.load(path)
    return rj.Configuration(d["positions"], d["angles"], d["radii"], float(d["box_length"]))


def residual(c, s):
    e = rj.evaluate(c, s)
    F = np.c_[e.forces, e.torques / c.radii]
    return float(np.max(np.sum(F**2, axis=1))), F


def forces_ld(c, s, i, j):
    """The triangle profile's forces in extended precision, over the pairs (i, j)."""
    k, mu, eps = LD(s.n) / (2 * np.arccos(LD(-1))), LD(s.mu), LD(s.eps)
    x, u, R_, L = (c.positions.astype(LD), c.angles.astype(LD), c.radii.astype(LD),
                   LD(c.box_length))
    d = x[j] - x[i]
    d -= L * np.rint(d / L)
    r, R = np.sqrt((d**2).sum(1)), R_[i] + R_[j]
    X = k * ((R_[i] * u[i] + R_[j] * u[j]) / R - np.arctan2(d[:, 1], d[:, 0]))
    t = X - np.floor(X)
    half = np.floor(2 * t)
    sg, t = 1 - 2 * half, t - half / 2
    w = LD(0.25) - t
    a = np.abs(w)
    q = np.maximum(0, a - (LD(0.25) - eps))
    f, fp = mu / k * sg * np.sign(w) * (a - q * q / (2 * eps)), -mu * sg * (1 - q / eps)
    h = np.minimum(r - R + R * f, 0)
    n = d / r[:, None]
    g = n - (R * fp / r)[:, None] * np.c_[-n[:, 1], n[:, 0]]
    F = np.zeros((c.N, 3), LD)
    np.add.at(F[:, :2], j, -h[:, None] * g)
    np.add.at(F[:, :2], i, h[:, None] * g)
    np.add.at(F[:, 2], i, -h * fp)
    np.add.at(F[:, 2], j, -h * fp)
    return F


def newton(c, s, F):
    H = mechanics.hessian(c, s).tocsc()
    sigma = 1e-12 * float(abs(H).sum(axis=1).max())
    dq = scipy.sparse.linalg.spsolve(H + sigma * scipy.sparse.identity(H.shape[0], format="csc"),
                                     np.asarray(F, float).ravel()).reshape(-1, 3)
    return rj.Configuration(c.positions + dq[:, :2], c.angles + dq[:, 2] / c.radii, c.radii,
                            c.box_length)


def main():
    c = load(sys.argv[1])
    n, mu, eps = (int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])) if len(sys.argv) > 4 \
        else (100, 10.0, 0.1)
    s = rj.TriangleSurface(n=n, mu=mu, eps=eps)
    r0, F0 = residual(c, s)
    V = rj.evaluate(c, s).energy
    print(f"phi {c.phi:.6f}  V/N {V / c.N:.3e}  residual {r0:.3e}  max|u| {np.abs(c.angles).max():.2f}")
    w = scipy.linalg.eigvalsh(mechanics.hessian(c, s).toarray())
    positive = w[w > 1e-9 * w.max()]
    dt = rj.Fire().dt_limit(s, float(c.radii.min()))
    print(f"Hessian: lambda_max {w.max():.1f}, smallest positive {positive.min():.2e}, "
          f"condition {w.max() / positive.min():.2e}, lowest {w.min():.1e}; FIRE dt_max {dt:.4f}, "
          f"stable below 2/sqrt(lambda_max) = {2 / np.sqrt(w.max()):.4f}")
    for name, m in (("translated by L/3", rj.Configuration(c.positions + c.box_length / 3, c.angles,
                                                             c.radii, c.box_length)),
                    ("angles + 2 pi", rj.Configuration(c.positions, c.angles + 2 * np.pi, c.radii,
                                                       c.box_length))):
        r, F = residual(m, s)
        print(f"{name}: residual {r:.3e}, max |dF| {np.abs(F - F0).max():.2e} "
              f"(sqrt(tol) = {np.sqrt(rj.FireParams().tol):.2e})")
    _, pairs, count = mechanics._pairs(c, s)
    i, j = pairs[:count, 0], pairs[:count, 1]
    for precision in ("float64", "longdouble"):
        x, out = c, []
        for _ in range(6):
            r64, F = residual(x, s)
            FL = forces_ld(x, s, i, j)
            rld = float(np.max(np.sum(FL.astype(float)**2, axis=1)))
            out.append(f"{r64:.2e}/{rld:.2e}")
            x = newton(x, s, F if precision == "float64" else FL)
        print(f"Newton on {precision} forces, residual float64/longdouble:", " ".join(out))
    print(f"max |F_float64 - F_longdouble| at the start {float(np.abs(F0 - forces_ld(c, s, i, j)).max()):.2e}")


if __name__ == "__main__":
    main()
