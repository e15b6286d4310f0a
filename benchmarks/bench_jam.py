"""Wall time and FIRE iterations of one N = 128 jam (median over seeds; prints a table).

``profile`` splits a jam's iterations by stage (bands of phi in the compression up to the first
over-jammed state, then the bisection); it runs the protocol's steps in Python (an observer),
since the compiled steps report progress only by batches.  A case name with "+lbfgs" (e.g. "eps0.01+lbfgs") runs the jam
with ``JamParams(minimiser="lbfgs")``; its iterations are force evaluations.
Usage: python benchmarks/bench_jam.py [--seeds 5] [--cases smooth,eps0.1,eps0.01,eps0.01+lbfgs]
"""
import argparse
import statistics

import roughjam as rj
from roughjam.protocol import JamParams, jam

CASES = {"smooth": rj.smooth_disks(),
         "eps0.25": rj.TriangleSurface(n=10000, mu=1.0, eps=0.25),
         "eps0.1": rj.TriangleSurface(n=10000, mu=1.0, eps=0.1),
         "eps0.01": rj.TriangleSurface(n=10000, mu=1.0, eps=0.01),
         "mu4-eps0.25": rj.TriangleSurface(n=10000, mu=4.0, eps=0.25)}


def case(name):
    """(surface, JamParams keywords) of a case name such as "eps0.01" or "eps0.01+lbfgs"."""
    surface, _, minimiser = name.partition("+")
    return CASES[surface], dict(minimiser=minimiser or "fire")


def one(name, N, seed):
    surface, kw = case(name)
    p = jam(surface, JamParams(N=N, **kw), seed)
    m = p.analysis.measurements if p.analysis else None
    return dict(seed=seed, status=p.status, wall=p.wall_time, iterations=(p.fire_steps + p.lbfgs_evaluations),
                phi_J=m.phi_J if m else float("nan"), z_J=m.z_J if m else float("nan"),
                n_m=m.n_m if m else float("nan"))


def measure(cases, seeds, N=128):
    for minimiser in ("fire", "lbfgs"):                       # compile outside the timings
        for surface in ("smooth", "eps0.1"):
            jam(CASES[surface], JamParams(N=16, minimiser=minimiser), 0)
    return {name: [one(name, N, s) for s in range(seeds)] for name in cases}


def summary(rows) -> dict:
    return dict(wall=statistics.median(r["wall"] for r in rows),
                iterations=statistics.median(r["iterations"] for r in rows),
                jammed=sum(r["status"] == "jammed" for r in rows), runs=len(rows))


def table(results) -> str:
    lines = ["| case | seed | status | wall (s) | iterations | "
             "us per iteration | phi_J | z_J | n_m |", "|---|---|---|---|---|---|---|---|---|"]
    for name, rows in results.items():
        for r in rows:
            lines.append(f"| {name} | {r['seed']} | {r['status']} | {r['wall']:.2f} | "
                         f"{r['iterations']} | "
                         f"{1e6 * r['wall'] / max(r['iterations'], 1):.2f} | {r['phi_J']:.5f} | "
                         f"{r['z_J']:.3f} | {r['n_m']:.3f} |")
        s = summary(rows)
        lines.append(f"| {name} | median | {s['jammed']}/{s['runs']} jammed | {s['wall']:.2f} | "
                     f"{s['iterations']:.0f} | | | | |")
    return "\n".join(lines)


BANDS = (0.1, 0.5, 0.6, 0.7, 0.75, 0.8, 0.82, 0.84, 1.0)


def profile(name, seed=0, N=128) -> str:
    """Table: FIRE iterations per band of phi during the compression, then the bisection."""
    surface, kw = case(name)
    steps = []
    p = jam(surface, JamParams(N=N, **kw), seed, progress=steps.append,
            observer=lambda event, config, info: None)          # every step's progress
    first = next((k for k, s in enumerate(steps) if s["energy_per_particle"] > 1e-16), len(steps))
    lines = [f"{name}, seed {seed}: {(p.fire_steps + p.lbfgs_evaluations)} iterations, {p.steps} steps, "
             f"{p.wall_time:.2f} s, phi_J = {steps[-1]['phi']:.5f}", "",
             "| stage | steps | iterations | share | per step |", "|---|---|---|---|---|"]
    total = max((p.fire_steps + p.lbfgs_evaluations), 1)

    def row(label, chunk):
        its = sum(s["iterations"] for s in chunk)
        if chunk:
            lines.append(f"| {label} | {len(chunk)} | {its} | {its / total:.1%} | "
                         f"{its / len(chunk):.1f} |")

    compression = steps[:first + 1]
    for lo, hi in zip(BANDS[:-1], BANDS[1:]):
        row(f"compression, phi in [{lo}, {hi})", [s for s in compression if lo <= s["phi"] < hi])
    row("bisection", steps[first + 1:])
    return "\n".join(lines)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--N", type=int, default=128)
    ap.add_argument("--cases", default="smooth,eps0.1,eps0.01,eps0.01+lbfgs")
    a = ap.parse_args()
    print(table(measure(a.cases.split(","), a.seeds, a.N)))
