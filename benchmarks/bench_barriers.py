"""Where the parallel engine's team waits: the time each member spends at each barrier of a jam.

Copies the package into a temporary folder, adds a cycle counter (LLVM's
``readcyclecounter``) around every wait at a barrier of ``team.barrier`` and around each
member's minimisation in ``fire._team_fire``, and runs the frictionless jam there on
``--threads`` threads, once to each of the protocol steps ``--cuts`` and once to the end
(the trajectory up to a cut is the whole jam's; the waits are each run's own, so the
difference of two cuts is a stage only up to the noise).  The package itself is not changed;
the copy's kernels compile into the temporary folder.  Prints, per run and member, the
seconds inside the minimisations and the seconds waited after the pair pass, the particle
pass and the moves, and at a minimisation's start (for member 0's serial start).
Usage:
    python benchmarks/bench_barriers.py [--N 4096] [--cuts 4000,6000] [--threads 2] [--seed 0]
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numba

import roughjam

PHASES = ["pairs", "particles", "moves", "start"]
BARRIER = "team.barrier(par.sync, T)"
BASE, STRIDE = 64, 10          # the counters' place in ``sync``: past the team's own entries

RDTSC = '''@intrinsic
def rdtsc(typingctx):
    """The processor's cycle counter (int64)."""
    def codegen(context, builder, sig, args):
        fnty = ir.FunctionType(ir.IntType(64), [])
        return builder.call(builder.module.declare_intrinsic("llvm.readcyclecounter",
                                                             fnty=fnty), [])
    return types.int64(), codegen


'''


def replace(text: str, old: str, new: str, count: int = 1) -> str:
    """``text`` with ``old`` replaced ``count`` times; stops if the source has changed."""
    if text.count(old) != count:
        sys.exit(f"bench_barriers: expected {count} of {old.splitlines()[0]!r} in the source")
    return text.replace(old, new)


def instrument(pkg: Path) -> None:
    """Add the counters to the copy of the package at ``pkg``."""
    team = (pkg / "team.py").read_text()
    team = replace(team, '@nb.njit(cache=True, inline="always")\ndef barrier(sync, T):',
                   RDTSC + '@nb.njit(cache=True, inline="always")\ndef barrier(sync, T, k, t):')
    team = replace(team, '''    else:
        spins = 0
        while load(sync, GENERATION) == generation:
            spins = wait(spins)
''', f'''    else:
        t0 = rdtsc()
        spins = 0
        while load(sync, GENERATION) == generation:
            spins = wait(spins)
        slot = {BASE} + t * {STRIDE} + 2 * k
        sync[slot] += rdtsc() - t0
        sync[slot + 1] += 1
''')
    (pkg / "team.py").write_text(team)
    fire = (pkg / "fire.py").read_text()
    for name, k in (("_evaluate", 0), ("_evaluate", 1), ("_moves", 2), ("_build", 3),
                    ("_started", 3)):
        start = fire.index(f"def {name}(")
        at = fire.index(BARRIER, start)
        fire = fire[:at] + f"team.barrier(par.sync, T, {k}, t)" + fire[at + len(BARRIER):]
    replace(fire, BARRIER, "", count=0)                   # every barrier is tagged
    fire = replace(fire, "par.sync[:] = 0", f"par.sync[:{BASE}] = 0", count=2)
    fire = replace(fire, "np.zeros(team.SYNC, np.int64)", "STATS")
    fire = replace(fire, "\nclass Fire:",
                   f"\nSTATS = np.zeros({BASE + STRIDE * 64}, np.int64)\n\n\nclass Fire:")
    fire = replace(fire, '''            result = _fire(t, T, pos, u, arc, rad, inv_rad, L, params, nbr, vel, force, state,
                           c, member)
''', f'''            t0 = team.rdtsc()
            result = _fire(t, T, pos, u, arc, rad, inv_rad, L, params, nbr, vel, force, state,
                           c, member)
            sync[{BASE} + t * {STRIDE} + 8] += team.rdtsc() - t0
''')
    (pkg / "fire.py").write_text(fire)


def child(N: int, cuts: list[int], threads: int, seed: int) -> None:
    """Run in the instrumented copy: the jam to each cut, and the table of the stages."""
    import time


    import roughjam as rj
    from roughjam import fire as F
    from roughjam import team
    from roughjam.protocol import JamParams, jam

    @numba.njit
    def cycles():
        return team.rdtsc()

    c0, w0 = cycles(), time.perf_counter()
    time.sleep(0.5)
    hz = (cycles() - c0) / (time.perf_counter() - w0)
    numba.set_num_threads(threads)
    fire = rj.FireParams(parallel_from=2)
    jam(rj.smooth_disks(), JamParams(N=N, max_steps=50), seed, fire=fire)       # compile
    print(f"{rj.__file__}: N = {N}, seed {seed}, {threads} threads, numba {numba.__version__} "
          f"({numba.threading_layer()}); cycle counter {hz / 1e9:.3f} GHz\n")
    print("| run (protocol steps) | FIRE steps | member | in minimisations (s) | "
          + " | ".join(f"waits after {p} (s)" if p != "start" else "waits at the start (s)"
                       for p in PHASES) + " | waiting (%) |")
    print("|---" * (5 + len(PHASES)) + "|")
    for cut in cuts:
        F.STATS[:] = 0
        p = jam(rj.smooth_disks(), JamParams(N=N, **({"max_steps": cut} if cut else {})), seed,
                fire=fire)
        S = F.STATS[BASE:BASE + threads * STRIDE].reshape(threads, STRIDE) / hz
        label = f"0-{cut}, phi {p.config.phi:.3f}" if cut else f"0-{p.steps} ({p.status})"
        for t in range(threads):
            waits = [S[t, 2 * k] for k in range(len(PHASES))]
            print(f"| {label} | {p.fire_steps} | {t} | {S[t, 8]:.2f} | "
                  + " | ".join(f"{w:.2f}" for w in waits)
                  + f" | {100 * sum(waits) / max(S[t, 8], 1e-12):.1f} |")
        sys.stdout.flush()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--N", type=int, default=4096)
    ap.add_argument("--cuts", default="4000,6000",
                    help="protocol steps at which stages end (the last stage runs to the end)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    cuts = [int(c) for c in a.cuts.split(",") if c] + [0]
    if a.child:
        child(a.N, cuts, a.threads, a.seed)
        return
    if not 2 <= a.threads <= numba.config.NUMBA_NUM_THREADS:
        ap.error(f"--threads must be in [2, NUMBA_NUM_THREADS = {numba.config.NUMBA_NUM_THREADS}]")
    with tempfile.TemporaryDirectory() as tmp:
        pkg = Path(tmp) / "roughjam"
        shutil.copytree(Path(roughjam.__file__).parent, pkg,
                        ignore=shutil.ignore_patterns("__pycache__"))
        instrument(pkg)
        env = dict(os.environ, PYTHONPATH=tmp, NUMBA_CACHE_DIR=str(Path(tmp) / "cache"))
        args = [sys.executable, __file__, "--child", f"--N={a.N}", f"--cuts={a.cuts}",
                f"--threads={a.threads}", f"--seed={a.seed}"]
        sys.exit(subprocess.run(args, env=env).returncode)


if __name__ == "__main__":
    main()
