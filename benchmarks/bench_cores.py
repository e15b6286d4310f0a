"""Whether numba's threads run on separate cores: two loops on 1 and 2 threads.

A throughput-bound loop (16 independent multiply-add chains in registers, which fill
one core's floating-point units) gains about 2 on two threads if they run on two
cores and about 1 if they are one core's two hardware threads, as a cloud machine's
"2 vCPUs" may be; a latency-bound loop (one chain of divisions) gains about 2 either way.
Each thread runs the same share (about 0.1 s); each trial times 1 thread and then T.
Prints each trial's gain: on a virtual machine whose vCPUs the host places now on two
cores, now on one core's two hardware threads, the throughput-bound gain moves between
about 2 and 1 from one trial to the next (docs/performance.md, "Parallel engine").
Usage:
    python benchmarks/bench_cores.py [--threads 2] [--trials 10]
"""
import argparse
import time

import numba as nb
import numpy as np


@nb.njit(cache=True)
def throughput(rounds):
    """16 independent chains a_k -> a_k c + d in registers: 32 operations a round, which
    keep one core's floating-point units busy (the chains are shorter than the round)."""
    c, d = 0.9999999, 1e-7
    a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15 = 1.0 + 0e-9, 1.0 + 1e-9, 1.0 + 2e-9, 1.0 + 3e-9, 1.0 + 4e-9, 1.0 + 5e-9, 1.0 + 6e-9, 1.0 + 7e-9, 1.0 + 8e-9, 1.0 + 9e-9, 1.0 + 10e-9, 1.0 + 11e-9, 1.0 + 12e-9, 1.0 + 13e-9, 1.0 + 14e-9, 1.0 + 15e-9
    for _ in range(rounds):
        a0 = a0 * c + d
        a1 = a1 * c + d
        a2 = a2 * c + d
        a3 = a3 * c + d
        a4 = a4 * c + d
        a5 = a5 * c + d
        a6 = a6 * c + d
        a7 = a7 * c + d
        a8 = a8 * c + d
        a9 = a9 * c + d
        a10 = a10 * c + d
        a11 = a11 * c + d
        a12 = a12 * c + d
        a13 = a13 * c + d
        a14 = a14 * c + d
        a15 = a15 * c + d
    return a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7 + a8 + a9 + a10 + a11 + a12 + a13 + a14 + a15


@nb.njit(cache=True)
def latency(rounds):
    """One chain of divisions, each waiting for the last."""
    x = 1.0
    for i in range(rounds):
        x = x / (1.0 + 1e-9 * (i & 7))
    return x


@nb.njit(cache=True, parallel=True)
def team(kernel, rounds, T):
    out = np.zeros(T)
    for t in nb.prange(T):
        out[t] = kernel(rounds)
    return out


def gains(kernel, rounds, threads, trials) -> list:
    """Per trial, ``threads`` shares' work per second on ``threads`` threads over one share's
    on 1 thread, the two timed one right after the other."""
    team(kernel, 10, threads)
    out = []
    for _ in range(trials):
        t = []
        for T in (1, threads):
            nb.set_num_threads(T)
            t0 = time.perf_counter()
            team(kernel, rounds, T)
            t.append(time.perf_counter() - t0)
        out.append(threads * t[0] / t[1])
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--trials", type=int, default=10)
    a = ap.parse_args()
    if not 2 <= a.threads <= nb.config.NUMBA_NUM_THREADS:
        ap.error(f"--threads must be in [2, NUMBA_NUM_THREADS = {nb.config.NUMBA_NUM_THREADS}]")
    for name, kernel, rounds in (("throughput-bound", throughput, 20_000_000),
                                 ("latency-bound", latency, 50_000_000)):
        g = gains(kernel, rounds, a.threads, a.trials)
        print(f"{name} loop, {a.threads} threads against 1, {a.trials} trials: median "
              f"{np.median(g):.2f}, range {min(g):.2f}-{max(g):.2f}: "
              + " ".join(f"{x:.2f}" for x in g))


if __name__ == "__main__":
    main()
