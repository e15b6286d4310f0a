"""The serial and the parallel FIRE engine: cost per iteration against N, and whole jams.

"serial" is the serial engine (``FireParams(parallel_from=0)``); "parallel xT" the parallel
one (docs/performance.md) on T threads, set by ``numba.set_num_threads`` (NUMBA_NUM_THREADS,
by default the number of cores, must allow T).  A FIRE iteration is timed as in
``bench_engine.per_iteration`` (the same run repeated, best of ``--trials``), the engines in
turn; the jams (frictionless at ``--jam-n``, rough n = 1e4, mu = 1, eps = 0.01 at
``--rough-n``) run once per engine, and the parallel engine's packings on 1 and T threads must
be the same bit for bit (checked; the serial engine's differs by rounding).  The speed-up is
the time on 1 thread over the time on T threads, both with the parallel engine.
Usage:
    python benchmarks/bench_parallel.py [--sizes 512,1024,2048,4096,16384] [--threads 2]
    python benchmarks/bench_parallel.py --quick      # sizes 512, 2048; jams at N = 512, 256
"""
import argparse
import time

import numba
import numpy as np

import roughjam as rj
from roughjam.protocol import JamParams, jam, random_start

from bench_engine import best_of

SURFACES = {"frictionless": rj.smooth_disks(),
            "rough n=1e4 mu=1 eps=0.1": rj.TriangleSurface(n=10000, mu=1.0, eps=0.1)}
JAMS = {"frictionless": rj.smooth_disks(),
        "rough n=1e4 mu=1 eps=0.01": rj.TriangleSurface(n=10000, mu=1.0, eps=0.01)}


def engines(threads: int) -> dict:
    """{name: (FireParams keywords, threads)} of the engines compared."""
    return {"serial": (dict(parallel_from=0), 1), "parallel x1": (dict(parallel_from=2), 1),
            f"parallel x{threads}": (dict(parallel_from=2), threads)}


def per_iteration(config, surface, fire_kw, threads, trials) -> float:
    """Seconds per FIRE step on ``threads`` threads (a fixed run, repeated; best of ``trials``)."""
    iters = max(100, 2_000_000 // config.N)
    params = rj.FireParams(tol=1e-300, max_iter=iters, **fire_kw)
    fire = rj.Fire(params)
    numba.set_num_threads(threads)
    steps = fire.minimise(rj.System(config, surface, params.skin), surface).fire_steps
    systems = iter([rj.System(config, surface, params.skin) for _ in range(trials)])
    return best_of(lambda: fire.minimise(next(systems), surface), trials) / steps


def iteration_table(sizes, threads, trials) -> str:
    names = list(engines(threads))
    lines = ["| N | surface | " + " | ".join(f"{n} (us)" for n in names) +
             f" | serial / x{threads} | x1 / x{threads} |", "|---" * (len(names) + 4) + "|"]
    for N in sizes:
        c = random_start(JamParams(N=N, phi_start=0.84), 0)
        _, c = rj.minimise(c, rj.smooth_disks(), fire=rj.FireParams(max_iter=20000))
        for label, s in SURFACES.items():
            t = {n: per_iteration(c, s, kw, k, trials) * 1e6 for n, (kw, k) in engines(threads).items()}
            ts = list(t.values())
            lines.append(f"| {N} | {label} | " + " | ".join(f"{x:.1f}" for x in ts) +
                         f" | {ts[0] / ts[2]:.2f} | {ts[1] / ts[2]:.2f} |")
    return "\n".join(lines)


def one_jam(surface, N, seed, fire_kw, threads):
    numba.set_num_threads(threads)
    t = time.perf_counter()
    p = jam(surface, JamParams(N=N), seed, fire=rj.FireParams(**fire_kw))
    return p, time.perf_counter() - t


def jam_table(cases, threads, seed) -> str:
    names = list(engines(threads))
    lines = ["| jam | N | engine | status | wall (s) | FIRE steps | us per step | phi_J |",
             "|---|---|---|---|---|---|---|---|"]
    for label, (surface, N) in cases.items():
        out = {n: one_jam(surface, N, seed, kw, k) for n, (kw, k) in engines(threads).items()}
        for n, (p, wall) in out.items():
            phi = p.analysis.measurements.phi_J if p.analysis else float("nan")
            lines.append(f"| {label} | {N} | {n} | {p.status} | {wall:.1f} | {p.fire_steps} | "
                         f"{1e6 * wall / max(p.fire_steps, 1):.1f} | {phi:.5f} |")
        (p1, w1), (pT, wT) = out[names[1]], out[names[2]]
        same = (np.array_equal(p1.config.positions, pT.config.positions)
                and np.array_equal(p1.config.angles, pT.config.angles) and p1.steps == pT.steps)
        lines.append(f"| {label} | {N} | x1 / x{threads} | packings {'identical' if same else 'DIFFER'}"
                     f" | {w1 / wT:.2f} | | | |")
    return "\n".join(lines)


def report(sizes, threads=2, trials=5, jam_n=4096, rough_n=1024, seed=0) -> str:
    """The iteration table and the jam table, compiled outside the timings (markdown)."""
    for kw, k in engines(threads).values():
        one_jam(rj.TriangleSurface(n=10000, mu=1.0, eps=0.1), 64, 0, kw, k)
    return (f"numba {numba.__version__}, threading layer {numba.threading_layer()}, "
            f"NUMBA_NUM_THREADS = {numba.config.NUMBA_NUM_THREADS}\n\n"
            f"FIRE iteration at phi = 0.84 (best of {trials})\n\n"
            + iteration_table(sizes, threads, trials) + f"\n\nWhole jams, seed {seed}\n\n"
            + jam_table({"frictionless": (JAMS["frictionless"], jam_n),
                         "rough n=1e4 mu=1 eps=0.01": (JAMS["rough n=1e4 mu=1 eps=0.01"], rough_n)},
                        threads, seed))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="512,1024,2048,4096,16384")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--jam-n", type=int, default=4096, help="N of the frictionless jam")
    ap.add_argument("--rough-n", type=int, default=1024, help="N of the rough jam")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="sizes 512, 2048; jams at N = 512, 256")
    a = ap.parse_args()
    if a.quick:
        a.sizes, a.trials, a.jam_n, a.rough_n = "512,2048", 3, 512, 256
    if not 2 <= a.threads <= numba.config.NUMBA_NUM_THREADS:
        ap.error(f"--threads must be in [2, NUMBA_NUM_THREADS = {numba.config.NUMBA_NUM_THREADS}]")
    print(report([int(s) for s in a.sizes.split(",")], a.threads, a.trials, a.jam_n, a.rough_n,
                 a.seed))


if __name__ == "__main__":
    main()
