"""Cost of one force evaluation and one FIRE iteration against N (prints a table).

State: random bidisperse disks relaxed as frictionless disks at phi = 0.84.  The serial
engine at every N (``FireParams(parallel_from=0)``; ``bench_parallel.py`` times the parallel one).
Usage: python benchmarks/bench_engine.py [N ...]
"""
import sys
import time

import numba as nb

import roughjam as rj
from roughjam import kernels
from roughjam.protocol import JamParams, random_start

SURFACES = {"frictionless": rj.smooth_disks(),
            "rough n=1e4 mu=1 eps=0.1": rj.TriangleSurface(n=10000, mu=1.0, eps=0.1)}


@nb.njit
def repeat(n, pos, arc, L, pairs, table, count, params, force):
    V = 0.0
    for _ in range(n):
        V += kernels.energy_forces(pos, arc, L, pairs, table, count, params, force)
    return V


TRIALS = 9


def best_of(f, trials=TRIALS):
    """Smallest wall time of ``trials`` calls (the machine is shared and noisy)."""
    times = []
    for _ in range(trials):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def per_eval(ws, s):
    args = (ws.pos, None if s.smooth else ws.arc, ws.L, ws.plist.pairs, ws.plist.table,
            ws.plist.count, s.params, ws.force)
    repeat(1, *args)
    n = max(10, 1_000_000 // ws.radii.size)
    return best_of(lambda: repeat(n, *args)) / n


def per_iteration(config, s):
    """Seconds per FIRE step (the same deterministic run, repeated; best of ``TRIALS``)."""
    iters = max(100, 1_000_000 // config.N)
    params = rj.FireParams(tol=1e-300, max_iter=iters, parallel_from=0)   # the serial engine
    fire = rj.Fire(params)
    steps = fire.minimise(rj.System(config, s, params.skin), s).fire_steps  # compile; may end at V = 0
    systems = iter([rj.System(config, s, params.skin) for _ in range(TRIALS)])
    return best_of(lambda: fire.minimise(next(systems), s)) / steps


def measure(sizes):
    """Rows of N, surface, pairs, eval_us, iteration_us, ns_per_particle_iteration."""
    rows = []
    for N in sizes:
        c = random_start(JamParams(N=N, phi_start=0.84), 0)
        _, c = rj.minimise(c, rj.smooth_disks(), fire=rj.FireParams(max_iter=20000))
        for name, s in SURFACES.items():
            ws = rj.System(c, s, rj.FireParams().skin)
            te, ti = per_eval(ws, s), per_iteration(c, s)
            rows.append(dict(N=N, surface=name, pairs=ws.plist.count, eval_us=te * 1e6,
                             iteration_us=ti * 1e6, ns_per_particle_iteration=ti / N * 1e9))
    return rows


def table(rows) -> str:
    lines = ["| N | surface | pairs | force evaluation (us) | FIRE iteration (us) | "
             "ns per particle per iteration |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['N']} | {r['surface']} | {r['pairs']} | {r['eval_us']:.2f} | "
              f"{r['iteration_us']:.2f} | {r['ns_per_particle_iteration']:.1f} |" for r in rows]
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(measure([int(a) for a in sys.argv[1:]] or [128, 1024, 8192])))
