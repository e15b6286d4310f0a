"""The serial and the parallel FIRE engine: cost per iteration against N, and whole jams.

"serial" is the serial engine (``FireParams(parallel_from=0)``); "parallel xT" the parallel
one (docs/performance.md) on T threads, set by ``numba.set_num_threads`` (NUMBA_NUM_THREADS,
by default the number of cores, must allow T).  A FIRE iteration is timed as in
``bench_engine.per_iteration`` (the same run repeated, best of ``--trials``), the engines in
turn.  The jams are a frictionless one at ``--jam-n`` and a rough one (n = 1e4, mu = 1,
eps = 0.01) at ``--rough-n``: the serial engine's once, the parallel engine's on 1 and T
threads in turn, stage by stage (``InTurn``): the relaxation of the start, then each batch of
the compiled protocol (``protocol_loop.compress``, at least ``BATCH`` / N FIRE steps, to the
end of a protocol step) runs from copies of one state on 1 thread and on T, the order
alternating; both must give the same bits (checked; the serial engine's packing differs by
rounding), and the jam goes on from them.  A machine whose speed drifts over minutes then
slows both sides alike, which two whole jams one after the other do not.  The speed-up is
the time on 1 thread over the time on T threads, both with the parallel engine.
``--interleaved`` runs only the frictionless jam that way and prints its speed-up by stage
of phi, with the CPU time stolen by the hypervisor on each side where the kernel reports it
(/proc/stat).  ``--ceiling`` sets the engine's speed-up beside what T threads that share
nothing get on this machine at the same moment (``ceiling_table``).  The team has at most one
member per ``fire.MEMBER_PARTICLES`` = 1024 disks, so below N = 2048 (the rough jam at
N = 1024, ``--quick``) "parallel x2" is a team of one, as a user's jam would be.
Usage:
    python benchmarks/bench_parallel.py [--sizes 512,1024,2048,4096,16384] [--threads 2]
    python benchmarks/bench_parallel.py --quick      # sizes 512, 2048; jams at N = 512, 256
    python benchmarks/bench_parallel.py --interleaved [--jam-n 4096]
    python benchmarks/bench_parallel.py --ceiling [--jam-n 4096] [--trials 20]
    python benchmarks/bench_parallel.py --ceiling --rough [--rough-n 1024]
"""
import argparse
import copy
import math
import os
import threading
import time

import numba
import numpy as np

import roughjam as rj
from roughjam.fire import FireState, fire_loop
from roughjam.protocol import JamParams, jam, random_start
from roughjam.protocol_loop import JAMMED, RUNNING, START, ProtocolState, compress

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


def stolen() -> float:
    """Seconds of CPU time the hypervisor took from this machine's CPUs so far (the
    "steal" field of /proc/stat, summed over the CPUs); NaN where it is not reported."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return math.nan


class InTurn:
    """Runs each stage of a jam on copies of one ``rj.System`` on 1 and T threads in turn
    (the order alternating), checks that both give the same bits, and goes on from them."""

    def __init__(self, system: rj.System, threads: int):
        self.system, self.threads = system, threads
        self.seconds = {1: 0.0, threads: 0.0}
        self.stolen = {1: 0.0, threads: 0.0}
        self.stages = []          # (phi at the start, seconds on 1 thread, on T)

    def __call__(self, run):
        """``run(system)`` on both thread counts; returns its result."""
        out, T = {}, self.threads
        for k in ((1, T) if len(self.stages) % 2 == 0 else (T, 1)):
            s = copy.deepcopy(self.system)
            numba.set_num_threads(k)
            t, st = time.perf_counter(), stolen()
            result = run(s)
            out[k] = (time.perf_counter() - t, result, s)
            self.stolen[k] += stolen() - st
        (t1, r1, s1), (tT, rT, sT) = out[1], out[T]
        if r1 != rT or not all(np.array_equal(getattr(s1, a), getattr(sT, a))
                               for a in ("pos", "u", "vel", "force")):
            raise RuntimeError(f"1 and {T} threads part at phi = {self.system.phi:.6f}")
        self.seconds[1] += t1
        self.seconds[T] += tT
        self.stages.append((self.system.phi, t1, tT))
        self.system = sT
        return rT


def ending(ps: ProtocolState) -> str:
    return "jammed" if ps.event == JAMMED else f"stopped (event {int(ps.event)})"


def interleaved_jam(surface, N, seed, threads) -> tuple[ProtocolState, int, InTurn]:
    """``protocol.jam`` with the parallel engine, its start's relaxation and each batch of
    its compiled steps (``protocol_loop.compress``) run ``InTurn`` (module docstring).

    Returns the ProtocolState at the end, the FIRE steps (the relaxation's included, as in
    ``Packing.fire_steps``) and the ``InTurn`` with the times."""
    params = JamParams(N=N)
    fire = rj.Fire(rj.FireParams(parallel_from=2))
    turn = InTurn(rj.System(random_start(params, seed), surface, fire.params.skin), threads)
    start = turn(lambda s: fire.minimise(s, rj.smooth_disks()))
    ps = ProtocolState(turn.system.phi, params.dphi, turn.system.L, 0.0, 0.0, START, RUNNING,
                       0.0, 0.0, 0.0, 0.0, 0.0)
    floor = params.v_low * params.N
    while ps.event == RUNNING:
        ps = turn(lambda s: compress(fire, s, surface, params, ps, floor))[0]
    return ps, start.fire_steps + int(ps.iterations), turn


def jam_table(cases, threads, seed) -> str:
    """The serial engine's jam, and the parallel engine's on 1 and T threads in turn."""
    lines = ["| jam | N | engine | status | wall (s) | FIRE steps | us per step | phi_J |",
             "|---|---|---|---|---|---|---|---|"]
    for label, (surface, N) in cases.items():
        def row(engine, status, wall, steps, phi):
            lines.append(f"| {label} | {N} | {engine} | {status} | {wall:.1f} | {steps} | "
                         f"{1e6 * wall / max(steps, 1):.1f} | {phi:.5f} |")
        p, wall = one_jam(surface, N, seed, dict(parallel_from=0), 1)
        row("serial", p.status, wall, p.fire_steps,
            p.analysis.measurements.phi_J if p.analysis else float("nan"))
        ps, steps, turn = interleaved_jam(surface, N, seed, threads)
        for k in (1, threads):
            row(f"parallel x{k}", ending(ps), turn.seconds[k], steps, ps.phi)
        lines.append(f"| {label} | {N} | x1 / x{threads} | the same bits in all "
                     f"{len(turn.stages)} stages | {turn.seconds[1] / turn.seconds[threads]:.2f}"
                     f" | | | |")
    return "\n".join(lines)


def interleaved_table(N, seed, threads, edges=(0.5, 0.7, 0.8)) -> str:
    """``interleaved_jam`` of the frictionless jam, by stage of phi (markdown)."""
    ps, steps, turn = interleaved_jam(JAMS["frictionless"], N, seed, threads)
    lines = [f"frictionless N = {N}, seed {seed}: {ending(ps)} at phi = {ps.phi:.6f} after {steps} FIRE "
             f"steps, in {len(turn.stages)} stages with the same bits on 1 and {threads} threads; "
             f"CPU time stolen by the hypervisor (/proc/stat): {turn.stolen[1]:.1f} s on 1 "
             f"thread, {turn.stolen[threads]:.1f} s on {threads}\n",
             f"| phi | stages | 1 thread (s) | {threads} threads (s) | speed-up |",
             "|---|---|---|---|---|"]
    bounds = (0.0,) + tuple(edges) + (1.0,)
    for lo, hi in zip(bounds, bounds[1:]):
        sel = [st for st in turn.stages if lo <= st[0] < hi]
        if sel:
            a, b = sum(x[1] for x in sel), sum(x[2] for x in sel)
            lines.append(f"| [{lo:g}, {hi:g}) | {len(sel)} | {a:.1f} | {b:.1f} | {a / b:.2f} |")
    t1, tT = turn.seconds[1], turn.seconds[threads]
    lines.append(f"| whole jam | {len(turn.stages)} | {t1:.1f} | {tT:.1f} | **{t1 / tT:.2f}** |")
    return "\n".join(lines)


@numba.njit(nogil=True)
def _free_fire(pos, u, arc, rad, inv_rad, L, params, nbr, vel, force, state, c):
    """The serial engine's ``fire_loop``, without the GIL (for Python threads)."""
    return fire_loop(pos, u, arc, rad, inv_rad, L, params, nbr, vel, force, state, c, None)


def _free_run(system: rj.System, surface, params: rj.FireParams) -> int:
    """``params.max_iter`` steps of the serial engine on ``system`` (tol 1e-300) through
    ``_free_fire``, as ``Fire.minimise`` runs them; returns the steps."""
    fire = rj.Fire(params)
    system.prepare(surface)
    c = fire.constants(surface, system, 0.0)
    state = FireState(min(params.dt_start, c.dt_max), params.alpha_start, 0.0, 0.0,
                      float(system.plist.count), 0.0, 0.0, system.plist.scale)
    u, arc = (None, None) if surface.smooth else (system.u, system.arc)
    status, state = _free_fire(system.pos, u, arc, system.radii, system.inv_rad, system.L,
                               surface.params, system.neighbours(), system.vel, system.force,
                               state, c)
    return int(state.iterations)


def ceiling_table(N, threads, trials, name="frictionless", phi=0.84, rows=True) -> str:
    """The parallel engine's speed-up beside the machine's, trial by trial (markdown).

    Each trial times, in an order that turns by one from trial to trial: 2e6 / N (at least
    500) FIRE steps of the parallel engine on the surface ``JAMS[name]`` from an N-disk
    state at ``phi`` (relaxed as frictionless disks) on 1 thread and on T; and the same
    steps of the serial engine on T states of N / T disks, one after the other on one thread
    and at once on T Python threads (``_free_fire`` releases the GIL), which share nothing
    but the machine.  The last ratio is about the most T threads could give this work at that
    moment; the engine's over it is its efficiency.  Prints both per trial (or, with ``rows``
    False, their quartiles), their medians and the ratios of all trials' times."""
    def state(n, seed):
        c = random_start(JamParams(N=n, phi_start=phi), seed)
        return rj.minimise(c, rj.smooth_disks(), fire=rj.FireParams(max_iter=20000))[1]
    surface, steps = JAMS[name], max(500, 2_000_000 // N)
    big, parts = state(N, 0), [state(N // threads, 1 + k) for k in range(threads)]
    free = rj.FireParams(tol=1e-300, max_iter=steps)
    team = rj.Fire(rj.FireParams(tol=1e-300, max_iter=steps, parallel_from=2))

    def engine(T):
        numba.set_num_threads(T)
        system = rj.System(big, surface, free.skin)
        t = time.perf_counter()
        assert team.minimise(system, surface, confirm=False).fire_steps == steps
        return time.perf_counter() - t

    def apart(at_once):
        systems, done = [rj.System(c, surface, free.skin) for c in parts], []
        t = time.perf_counter()
        if at_once:
            runs = [threading.Thread(target=lambda s=s: done.append(_free_run(s, surface, free)))
                    for s in systems]
            for r in runs:
                r.start()
            for r in runs:
                r.join()
        else:
            done = [_free_run(s, surface, free) for s in systems]
        t = time.perf_counter() - t
        assert done == [steps] * len(systems)
        return t

    runs = [lambda: engine(1), lambda: engine(threads), lambda: apart(False),
            lambda: apart(True)]
    for run in runs:                                                     # compile
        run()
    samples = []
    for k in range(trials):
        times = {}
        for i in range(len(runs)):
            j = (i + k) % len(runs)
            times[j] = runs[j]()
        samples.append([times[j] for j in range(len(runs))])
    t = np.array(samples)
    gain, ceiling = t[:, 0] / t[:, 1], t[:, 2] / t[:, 3]
    total = t.sum(axis=0)
    lines = [f"{name}, phi = {phi:g}, {steps} FIRE steps a run; the engine on N = {N}, "
             f"{threads} serial runs of N = {N // threads} apart\n",
             f"| trial | engine, 1 / {threads} threads | apart, one after the other / at once "
             f"| engine / apart |", "|---|---|---|---|"]
    if rows:
        lines += [f"| {k} | {g:.2f} | {c:.2f} | {g / c:.2f} |"
                  for k, (g, c) in enumerate(zip(gain, ceiling))]
    else:
        q = [np.percentile(x, (25, 75)) for x in (gain, ceiling, gain / ceiling)]
        lines.append("| 25-75 % | " + " | ".join(f"{a:.2f}-{b:.2f}" for a, b in q) + " |")
    lines.append(f"| median | {np.median(gain):.2f} | {np.median(ceiling):.2f} | "
                 f"**{np.median(gain / ceiling):.2f}** |")
    g, c = total[0] / total[1], total[2] / total[3]
    lines.append(f"| all trials' time | {g:.2f} | {c:.2f} | **{g / c:.2f}** |")
    return "\n".join(lines)


def report(sizes, threads=2, trials=5, jam_n=4096, rough_n=1024, seed=0) -> str:
    """The iteration table, the jam table and the ceiling table, compiled outside the
    timings (markdown)."""
    for kw, k in engines(threads).values():
        one_jam(rj.TriangleSurface(n=10000, mu=1.0, eps=0.1), 64, 0, kw, k)
    return (f"numba {numba.__version__}, threading layer {numba.threading_layer()}, "
            f"NUMBA_NUM_THREADS = {numba.config.NUMBA_NUM_THREADS}\n\n"
            f"FIRE iteration at phi = 0.84 (best of {trials})\n\n"
            + iteration_table(sizes, threads, trials) + f"\n\nWhole jams, seed {seed}\n\n"
            + jam_table({"frictionless": (JAMS["frictionless"], jam_n),
                         "rough n=1e4 mu=1 eps=0.01": (JAMS["rough n=1e4 mu=1 eps=0.01"], rough_n)},
                        threads, seed)
            + "\n\nAgainst threads that share nothing (`--ceiling`, 100 trials; medians, "
              "and the ratios of all trials' times)\n\n"
            + ceiling_table(jam_n, threads, 100, rows=False))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="512,1024,2048,4096,16384")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--jam-n", type=int, default=4096, help="N of the frictionless jam")
    ap.add_argument("--rough-n", type=int, default=1024, help="N of the rough jam")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="sizes 512, 2048; jams at N = 512, 256")
    ap.add_argument("--interleaved", action="store_true",
                    help="only the frictionless jam at --jam-n, 1 and T threads batch by batch")
    ap.add_argument("--ceiling", action="store_true",
                    help="only the engine's speed-up at --jam-n beside the machine's, "
                         "--trials times")
    ap.add_argument("--rough", action="store_true",
                    help="with --ceiling: the rough jam's surface, at --rough-n")
    a = ap.parse_args()
    if a.quick:
        a.sizes, a.trials, a.jam_n, a.rough_n = "512,2048", 3, 512, 256
    if not 2 <= a.threads <= numba.config.NUMBA_NUM_THREADS:
        ap.error(f"--threads must be in [2, NUMBA_NUM_THREADS = {numba.config.NUMBA_NUM_THREADS}]")
    if a.interleaved:
        one_jam(JAMS["frictionless"], 64, 0, dict(parallel_from=2), a.threads)   # compile
        print(interleaved_table(a.jam_n, a.seed, a.threads))
        return
    if a.ceiling:
        name = "rough n=1e4 mu=1 eps=0.01" if a.rough else "frictionless"
        print(ceiling_table(a.rough_n if a.rough else a.jam_n, a.threads, a.trials, name,
                            0.88 if a.rough else 0.84))   # rough disks unjam at 0.84
        return
    print(report([int(s) for s in a.sizes.split(",")], a.threads, a.trials, a.jam_n, a.rough_n,
                 a.seed))


if __name__ == "__main__":
    main()
