"""The speed-ups against plain FIRE at N = 128: distributions of phi_J, z_J and n_m (prints a table).

"fast" is roughjam's default (FIRE from the full time step, unjammed minimisations stopped once
(V + K)/N < v_low); "lbfgs" is the same with ``minimiser="lbfgs"``; "plain" starts every
minimisation at dt = 0.1 and runs it to the tolerance.
Both keep the corner-curvature bound on dt: without it FIRE needs several million iterations
for one n = 10^4, eps = 0.01 jam and hits its cap (the test suite compares that bound with
plain FIRE at N = 16).  The same seeds for both.
Usage: python benchmarks/check_physics.py [--seeds 10] [--cases smooth,eps0.01]
                                         [--variants fast,lbfgs,plain]
Each variant is compared with the last one listed ("plain" by default), e.g.
``--seeds 60 --cases eps0.01,mu4-eps0.25 --variants lbfgs,fast`` for L-BFGS against FIRE.
"""
import argparse
import math
import statistics

from roughjam import FireParams
from roughjam.protocol import JamParams, jam

from bench_jam import CASES

VARIANTS = {"fast": (dict(), FireParams()),
            "lbfgs": (dict(minimiser="lbfgs"), FireParams()),
            "plain": (dict(stop_below_window=False), FireParams(dt_start=0.1))}
QUANTITIES = ("phi_J", "z_J", "n_m")


def measure(cases, seeds, N=128, variants=tuple(VARIANTS)):
    """{case: {variant: [packing summary, ...]}}"""
    out = {}
    for name in cases:
        out[name] = {}
        for variant in variants:
            kw, fire = VARIANTS[variant]
            out[name][variant] = [jam(CASES[name], JamParams(N=N, **kw), s, fire=fire).summary()
                                  for s in range(seeds)]
    return out


def mean_se(xs):
    return statistics.fmean(xs), statistics.stdev(xs) / math.sqrt(len(xs))


def table(results) -> str:
    lines = ["| case | variant | jammed | wall (s, total) | iterations (total) | "
             + " | ".join(QUANTITIES) + " |", "|---" * (5 + len(QUANTITIES)) + "|"]
    for name, variants in results.items():
        diffs = []
        for variant, rows in variants.items():
            ok = [r for r in rows if r["status"] == "jammed"]
            stats = [mean_se([r[q] for r in ok]) for q in QUANTITIES]
            lines.append(f"| {name} | {variant} | {len(ok)}/{len(rows)} | "
                         f"{sum(r['wall_time'] for r in rows):.1f} | "
                         f"{sum(r['fire_steps'] + r['lbfgs_evaluations'] for r in rows)} | "
                         + " | ".join(f"{m:.4f} +- {se:.4f}" for m, se in stats) + " |")
            diffs.append(stats)
        *others, b = diffs
        reference = list(variants)[-1]
        for variant, a in zip(variants, others):
            lines.append(f"| {name} | {variant} - {reference}, in combined standard errors | | | | "
                         + " | ".join(f"{(x[0] - y[0]) / math.hypot(x[1], y[1]):+.2f}"
                                      if math.hypot(x[1], y[1]) > 0 else "0"
                                      for x, y in zip(a, b)) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--N", type=int, default=128)
    ap.add_argument("--cases", default="smooth,eps0.01")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    a = ap.parse_args()
    print(table(measure(a.cases.split(","), a.seeds, a.N, a.variants.split(","))))
