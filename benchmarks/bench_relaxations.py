"""The rough model jammed by FIRE (the paper's) and by damped MD (``minimiser = "md"``), same
seeds, same run: phi_J, z_J, n_m, rattlers, the relaxation's steps and the wall time per jam.

Damped MD is the Coulomb baseline's integrator and stopping rule (``md.MdParams``, defaults
b = b_r = 0.05, dt = 0.1, ke_tol = 1e-20), so that the rough and Coulomb phi_J can be compared
under one relaxation (the paper's open question at mu >= 1).  Each jam's row is printed (and
appended to --out as JSON lines) as soon as it ends, FIRE first, then MD, seed by seed.
Usage: python benchmarks/bench_relaxations.py [--N 128] [--n 10000] [--mu 1] [--eps 0.1]
                                              [--seeds 0-4] [--minimisers fire,md]
                                              [--out results.jsonl]
"""
import argparse
import json
import math
import time

import numpy as np

import roughjam as rj
from roughjam.protocol import JamParams, jam


def seeds(text):
    lo, _, hi = text.partition("-")
    return range(int(lo), int(hi or lo) + 1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--N", type=int, default=128)
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--mu", type=float, default=1.0)
    ap.add_argument("--eps", type=float, default=0.1)
    ap.add_argument("--seeds", type=seeds, default=seeds("0-4"))
    ap.add_argument("--minimisers", default="fire,md")
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    surface = rj.TriangleSurface(n=a.n, mu=a.mu, eps=a.eps)
    names = a.minimisers.split(",")
    for name in names:                                   # compile outside the timings
        jam(surface, JamParams(N=16, minimiser=name), 0)
    rows = []
    print(f"N = {a.N}, {surface.label}")
    print("minimiser seed status  phi_J    z_J    n_m   ratt  steps  relax_steps   wall_s  us/step")
    for seed in a.seeds:
        for name in names:
            t0 = time.perf_counter()
            p = jam(surface, JamParams(N=a.N, minimiser=name), seed)
            wall = time.perf_counter() - t0
            work = p.md_steps if name == "md" else p.fire_steps + p.lbfgs_evaluations
            row = dict(minimiser=name, seed=seed, status=p.status, reason=p.reason,
                       steps=p.steps, relax_steps=work, wall_time=wall)
            if p.analysis is not None:
                m = p.analysis.measurements
                row.update(phi_J=m.phi_J, z_J=m.z_J, n_m=m.n_m, n_rattlers=m.n_rattlers,
                           max_residual=m.max_residual)
            rows.append(row)
            if a.out:
                with open(a.out, "a") as f:
                    f.write(json.dumps(row) + "\n")
            g = row.get
            print(f"{name:9s} {seed:4d} {p.status:7s} {g('phi_J', math.nan):.4f} "
                  f"{g('z_J', math.nan):.3f} {g('n_m', math.nan):.3f} {g('n_rattlers', -1):5d} "
                  f"{p.steps:6d} {work:12d} {wall:8.1f} {1e6 * wall / max(work, 1):7.2f}"
                  + (f"  ({p.reason})" if p.reason else ""), flush=True)
    print("\nmean +- standard error over the jammed seeds")
    for name in names:
        ok = [r for r in rows if r["minimiser"] == name and r["status"] == "jammed"]
        line = f"{name:5s} jammed {len(ok)}/{sum(r['minimiser'] == name for r in rows)}"
        for key in ("phi_J", "z_J", "n_m", "relax_steps", "wall_time"):
            v = np.array([r[key] for r in ok], float)
            if len(v):
                se = v.std(ddof=1) / math.sqrt(len(v)) if len(v) > 1 else math.nan
                line += f"  {key} {v.mean():.4g} +- {se:.2g}"
        print(line)


if __name__ == "__main__":
    main()
