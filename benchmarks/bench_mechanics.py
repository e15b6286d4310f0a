"""Cost of the Hessian against N (linear), of the moduli of an N = 1024 packing, and of what
``roughjam pressure`` computes per state at N = 4096: the moduli and the lowest 20 modes with
the zero-mode counting (the rank of the sparse equilibrium matrix, ``mechanics.rank``).

States: random bidisperse disks (the protocol's random start, angles included) relaxed by
FIRE at phi = 0.86, above jamming, as frictionless disks; the Hessian against N uses these
contacts for both surfaces (frictionless, and rough n = 1e4, mu = 1, eps = 0.01), the moduli
a state relaxed further as rough disks.  Times are the best of several calls on a
shared machine; the ratio of the per-particle cost at the largest and smallest N tests
linearity.
Usage: python benchmarks/bench_mechanics.py [N ...]
"""
import sys

import numpy as np

import roughjam as rj
from roughjam.analysis import analyse, equilibrium_matrix
from roughjam.mechanics import hessian, moduli_of, modes, rank
from roughjam.model import Configuration
from roughjam.protocol import JamParams, random_start

SURFACES = {"frictionless": rj.smooth_disks(),
            "rough n=1e4 mu=1 eps=0.01": rj.TriangleSurface(n=10000, mu=1.0, eps=0.01)}


from bench_engine import best_of  # noqa: E402  (benchmarks/ is on the path)


def state(N, surface=None, phi=0.86, seed=0):
    """Relaxed as frictionless disks, then (``surface`` rough) as rough ones."""
    c = random_start(JamParams(N=N), seed)
    L = float(np.sqrt(np.pi * np.sum(c.radii**2) / phi))
    c = Configuration(c.positions * L / c.box_length, c.angles, c.radii, L)
    _, relaxed = rj.minimise(c, rj.smooth_disks())
    if surface is None or surface.smooth:
        return relaxed
    _, relaxed = rj.minimise(relaxed, surface)
    return relaxed


def main(Ns):
    for name, s in SURFACES.items():
        print(f"{name}: Hessian assembly (contacts, 6 x 6 blocks, CSR)")
        costs = []
        for N in Ns:
            c = state(N)
            hessian(c, s)
            t = best_of(lambda: hessian(c, s))
            nc = analyse(c, s).measurements.n_contacts
            costs.append(t / N)
            print(f"  N = {N:6d}  contacts = {nc:6d}  {1e3 * t:8.2f} ms  "
                  f"{1e6 * t / N:6.2f} us per particle")
        print(f"  per-particle cost, N = {Ns[-1]} / N = {Ns[0]}: {costs[-1] / costs[0]:.2f}")
    for name, s in SURFACES.items():
        c = state(1024, s)
        a = analyse(c, s)
        moduli_of(c, s, a)
        t = best_of(lambda: moduli_of(c, s, a), trials=3)
        m = moduli_of(c, s, a)
        tm = best_of(lambda: modes(c, s, a), trials=1)
        print(f"{name}, N = 1024, p = {a.measurements.pressure:.2e}: moduli {t:.3f} s "
              f"(B = {m.bulk:.4f}, G_simple = {m.shear_simple:.4f}, G_pure = {m.shear_pure:.4f}); "
              f"all modes (dense) {tm:.2f} s")
    for name, s in SURFACES.items():
        c = state(4096, s)
        a = analyse(c, s)
        A, _ = equilibrium_matrix(c, s, a, sparse=True)
        tr = best_of(lambda: rank(A), trials=3)
        tk = best_of(lambda: modes(c, s, a, k=20), trials=3)
        t = best_of(lambda: moduli_of(c, s, a), trials=3)
        m = modes(c, s, a, k=20)
        print(f"{name}, N = 4096: rank of the sparse equilibrium matrix {A.shape} {tr:.3f} s; "
              f"lowest 20 modes with the counting {tk:.2f} s (zero modes {m.n_zero}, "
              f"counting {m.counting}, self-stress {m.self_stress}); moduli {t:.2f} s")


if __name__ == "__main__":
    main([int(x) for x in sys.argv[1:]] or [256, 1024, 4096, 16384])
