"""Whole jams of this checkout against another one, taking turns in one run.

Where ``ab_engine.py`` compares the cost of an iteration, this compares what a user waits
for: one N = 128 jam per case and seed (smooth, eps0.25, eps0.1 or eps0.01, as in
``bench_jam.CASES``), run by the baseline checkout and by this one, one after the other,
in turn-about order (seed by seed, the side that goes first alternates), so that the
machine's drift slows both sides alike.  Each side is one long-lived process with its own
``src`` first on the path, warmed up by a small jam of every case before anything is timed
(numba compiles or loads its cache there, not in the timings).  A jam's time is
``Packing.wall_time``, the best of ``--rounds``; the table gives both times, their ratio,
and whether the two checkouts reached the same packing (the same FIRE iterations and
phi_J), so that a ratio of identical packings is a ratio of speed alone.
Only the public API that both checkouts share is used (``rj.jam``, ``rj.JamParams``, the
surfaces).

Usage:
    git worktree add /tmp/base <revision>
    python benchmarks/ab_jam.py /tmp/base [--cases eps0.01,smooth] [--seeds 5] [--rounds 2]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve()


def surfaces(rj) -> dict:
    """The FIRE cases of ``bench_jam.CASES`` but mu4-eps0.25, from the checkout under test."""
    return {"smooth": rj.smooth_disks(),
            "eps0.25": rj.TriangleSurface(n=10000, mu=1.0, eps=0.25),
            "eps0.1": rj.TriangleSurface(n=10000, mu=1.0, eps=0.1),
            "eps0.01": rj.TriangleSurface(n=10000, mu=1.0, eps=0.01)}


def worker(cases) -> None:
    """Serve jams on stdin ("case seed N" a line), one JSON line each on stdout."""
    import roughjam as rj
    table = surfaces(rj)
    for name in cases:                                  # compile or load the kernels
        rj.jam(table[name], rj.JamParams(N=16), 0)
    print("ready", rj.__file__, flush=True)
    for line in sys.stdin:
        name, seed, N = line.split()
        p = rj.jam(table[name], rj.JamParams(N=int(N)), int(seed))
        m = p.analysis.measurements if p.analysis else None
        print(json.dumps(dict(status=p.status, wall=p.wall_time, iterations=p.fire_steps,
                              phi_J=m.phi_J if m else None)), flush=True)


class Side:
    """One checkout's worker process."""

    def __init__(self, root: Path, cases):
        self.root = root
        env = dict(os.environ, PYTHONPATH=str(root / "src"))
        self.proc = subprocess.Popen([sys.executable, str(HERE), "--worker", "--cases",
                                      ",".join(cases)], env=env, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)
        word, _, module = self.proc.stdout.readline().strip().partition(" ")
        if word != "ready":
            raise SystemExit(f"the worker of {root} did not start")
        if not Path(module).resolve().is_relative_to(root / "src"):
            self.close()
            raise SystemExit(f"{root} is not a checkout of roughjam: its worker imported {module}")

    def jam(self, name, seed, N) -> dict:
        self.proc.stdin.write(f"{name} {seed} {N}\n")
        self.proc.stdin.flush()
        reply = self.proc.stdout.readline()
        if not reply:
            raise SystemExit(f"the worker of {self.root} stopped at {name} seed {seed}")
        return json.loads(reply)

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def measure(sides: dict, cases, seeds, N, rounds) -> dict:
    """{(case, seed): {side: best result}} over ``rounds`` turn-about rounds."""
    best = {}
    for r in range(rounds):
        for name in cases:
            for seed in range(seeds):
                order = list(sides) if (r + seed) % 2 == 0 else list(sides)[::-1]
                for side in order:
                    res = sides[side].jam(name, seed, N)
                    kept = best.setdefault((name, seed), {}).get(side)
                    if kept is None or res["wall"] < kept["wall"]:
                        best[(name, seed)][side] = res
    return best


def table(best, cases, seeds) -> str:
    lines = ["| case | seed | baseline (s) | this (s) | baseline / this | FIRE iterations "
             "baseline, this | phi_J baseline, this | same packing |",
             "|---|---|---|---|---|---|---|---|"]
    for name in cases:
        ratios, walls = [], {"baseline": [], "this": []}
        for seed in range(seeds):
            b, t = best[(name, seed)]["baseline"], best[(name, seed)]["this"]
            ratio = b["wall"] / t["wall"]
            ratios.append(ratio)
            walls["baseline"].append(b["wall"])
            walls["this"].append(t["wall"])
            same = b["iterations"] == t["iterations"] and b["phi_J"] == t["phi_J"]
            phi = ", ".join("-" if x["phi_J"] is None else f"{x['phi_J']:.6f}" for x in (b, t))
            lines.append(f"| {name} | {seed} | {b['wall']:.2f} | {t['wall']:.2f} | {ratio:.3f} | "
                         f"{b['iterations']}, {t['iterations']} | {phi} | "
                         f"{'yes' if same else 'no'} |")
        lines.append(f"| {name} | median | {statistics.median(walls['baseline']):.2f} | "
                     f"{statistics.median(walls['this']):.2f} | {statistics.median(ratios):.3f} "
                     f"| | | |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("baseline", type=Path, nargs="?", help="root of the baseline checkout")
    ap.add_argument("--cases", default="eps0.01,smooth")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--N", type=int, default=128)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    cases = a.cases.split(",")
    if a.worker:
        return worker(cases)
    if a.baseline is None:
        ap.error("the baseline checkout is required")
    sides = {"baseline": Side(a.baseline.resolve(), cases), "this": Side(HERE.parents[1], cases)}
    try:
        best = measure(sides, cases, a.seeds, a.N, a.rounds)
    finally:
        for side in sides.values():
            side.close()
    print(f"best of {a.rounds} turn-about rounds; baseline {a.baseline.resolve()}, "
          f"this {HERE.parents[1]}")
    print(table(best, cases, a.seeds))


if __name__ == "__main__":
    main()
