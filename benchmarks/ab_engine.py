"""Engine cost of this checkout against another one, measured alternately in one run.

The machine is shared and noisy, so a speed-up is a ratio against a baseline measured
beside it: each round runs the baseline checkout's own ``bench_engine.py`` and then this
one's, each in a fresh process with its own ``src`` first on the path; the table keeps
the best of the rounds for each.  Each checkout is timed by its own ``bench_engine.py``, so
compare checkouts whose ``bench_engine.TRIALS`` agree (set the baseline's by hand if not):
a best of more trials reads faster.
Usage:
    git worktree add /tmp/base <revision>
    python benchmarks/ab_engine.py /tmp/base [--sizes 128,1024] [--rounds 5]
"""
import argparse
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def run(checkout: Path, sizes) -> dict:
    """{(N, surface): (eval_us, iteration_us)} from one run of a checkout's bench_engine."""
    out = subprocess.run([sys.executable, str(checkout / "benchmarks" / "bench_engine.py"),
                          *map(str, sizes)], env=dict(os.environ, PYTHONPATH=str(checkout / "src")),
                         capture_output=True, text=True, check=True).stdout
    rows = {}
    for line in out.splitlines()[2:]:
        c = [x.strip() for x in line.split("|")]
        rows[(int(c[1]), c[2])] = (float(c[4]), float(c[5]))
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("baseline", type=Path, help="root of the baseline checkout")
    ap.add_argument("--sizes", default="128")
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    sizes = [int(s) for s in a.sizes.split(",")]
    trees = {"baseline": a.baseline.resolve(), "this": HERE.parent}
    best = {}
    for _ in range(a.rounds):
        for name, root in trees.items():
            for key, times in run(root, sizes).items():
                old = best.get((name, key), (float("inf"), float("inf")))
                best[(name, key)] = tuple(map(min, old, times))
    print(f"best of {a.rounds} alternating rounds; baseline {trees['baseline']}")
    print("| N | surface | evaluation (us) baseline -> this | FIRE iteration (us) baseline -> this | "
          "iteration ratio |\n|---|---|---|---|---|")
    for key in sorted({k for _, k in best}):
        (e0, i0), (e1, i1) = best[("baseline", key)], best[("this", key)]
        print(f"| {key[0]} | {key[1]} | {e0:.2f} -> {e1:.2f} | {i0:.2f} -> {i1:.2f} | {i1 / i0:.3f} |")


if __name__ == "__main__":
    main()
