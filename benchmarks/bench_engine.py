"""Cost of one force evaluation and one FIRE iteration against N (prints a table).

State: random bidisperse disks relaxed as frictionless disks at phi = 0.84.
Usage: python benchmarks/bench_engine.py [N ...]
"""
import sys
import time

import numba as nb

import roughjam as rj
from roughjam import kernels
from roughjam.protocol import JamParams, random_start

SURFACES = {"frictionless": rj.smooth_disks(), "rough n=1e4 mu=1 eps=0.1":
            rj.Surface(n=10000, mu=1.0, eps=0.1)}


@nb.njit
def repeat(n, pos, u, rad, L, pairs, dirs, count, params, reach2, rough, force, tau_r):
    V = 0.0
    for _ in range(n):
        V += kernels.energy_forces(pos, u, rad, L, pairs, dirs, count, params, reach2, rough,
                                   force, tau_r)
    return V


def per_eval(ws, s):
    args = (ws.pos, ws.u, ws.radii, ws.L, ws.plist.pairs, ws.plist.dirs, ws.plist.count, s.params,
            ws.reach**2, not s.smooth, ws.force, ws.tau_r)
    repeat(1, *args)
    n = max(10, 3_000_000 // ws.radii.size)
    t = time.perf_counter()
    repeat(n, *args)
    return (time.perf_counter() - t) / n


def per_iteration(config, s):
    iters = max(200, 3_000_000 // config.N)
    ws = rj.Workspace(config, s, rj.FireParams(tol=1e-300, max_iter=iters))
    ws.minimise()                                   # compile and settle
    ws = rj.Workspace(config, s, rj.FireParams(tol=1e-300, max_iter=iters))
    t = time.perf_counter()
    res = ws.minimise()
    return (time.perf_counter() - t) / res.iterations


def main(sizes):
    print(f"{'N':>6} {'surface':<26} {'pairs':>7} {'eval us':>9} {'FIRE it us':>11} {'ns/particle/it':>15}")
    for N in sizes:
        c = random_start(JamParams(N=N, phi_start=0.84), 0)
        _, c = rj.minimise(c, rj.smooth_disks(), rj.FireParams(max_iter=20000))
        for name, s in SURFACES.items():
            ws = rj.Workspace(c, s)
            te, ti = per_eval(ws, s), per_iteration(c, s)
            print(f"{N:>6} {name:<26} {ws.plist.count:>7} {te * 1e6:>9.2f} {ti * 1e6:>11.2f} "
                  f"{ti / N * 1e9:>15.1f}", flush=True)


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [128, 1024, 8192])
