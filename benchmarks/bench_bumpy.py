"""Cost of one FIRE iteration of bumpy disks per disk, against the rough engine's per
particle, measured in the same run on the same configuration.

A triangle-surface jam (n, mu, eps = 0.1) and a bumpy jam (n, mu) at N, seed 0, give each
engine its own packing; each is compressed by 1e-3 in phi so that every contact is loaded,
then relaxed for ``--iterations`` FIRE iterations (tol 1e-300: no early stop) by the rough
engine (``Fire.minimise`` on a System) and by the bumpy engine (``BumpyFire.minimise`` on a
BumpySystem, the bodies with all their disks), best of 5 each.  Prints seconds per iteration, per particle (rough) and per disk
(bumpy: N (n + 1) disks), and their ratio.  The machine may be shared: compare ratios.
Usage: python benchmarks/bench_bumpy.py [--N 128] [--n 10] [--mu 1] [--iterations 2000]
"""
import argparse
import math

import roughjam as rj
from roughjam.bumpy import BumpyFire, BumpyModel, BumpySystem

from bench_engine import best_of  # noqa: E402  (benchmarks/ is on the path)

TRIALS = 5


def per_iteration(make, minimiser, surface):
    done = minimiser.minimise(make(), surface).fire_steps           # compile, count
    spaces = iter([make() for _ in range(TRIALS)])
    return best_of(lambda: minimiser.minimise(next(spaces), surface), TRIALS) / done


def compressed(config, dphi=1e-3):
    L = config.box_length * math.sqrt(config.phi / (config.phi + dphi))
    return rj.Configuration(config.positions * L / config.box_length, config.angles,
                            config.radii, L)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--N", type=int, default=128)
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--mu", type=float, default=1.0)
    ap.add_argument("--iterations", type=int, default=2000)
    a = ap.parse_args()
    surface = rj.TriangleSurface(n=a.n, mu=a.mu, eps=0.1)
    model = BumpyModel(n=a.n, mu=a.mu)
    c = compressed(rj.jam(surface, rj.JamParams(N=a.N), seed=0).config)
    jammed = rj.jam(model, rj.JamParams(N=a.N), seed=0)
    b = compressed(jammed.config)
    params = rj.FireParams(tol=1e-300, max_iter=a.iterations)
    rough = per_iteration(lambda: rj.System(c, surface, params.skin), rj.Fire(params), surface)
    bumpy = per_iteration(lambda: BumpySystem(b, model, params.skin), BumpyFire(params), model)
    print(f"bumpy jam: {jammed.wall_time:.1f} s, {jammed.fire_steps} FIRE steps, "
          f"{jammed.analysis.measurements}")
    disks = a.N * (model.n_asperities + 1)
    print(f"N = {a.N}, n = {a.n}, mu = {a.mu:g}, {a.iterations} iterations, best of {TRIALS}")
    print(f"rough (triangle, eps 0.1): {rough * 1e6:.1f} us per iteration, "
          f"{rough / a.N * 1e9:.1f} ns per particle")
    print(f"bumpy ({disks} disks):    {bumpy * 1e6:.1f} us per iteration, "
          f"{bumpy / disks * 1e9:.1f} ns per disk, {bumpy / a.N * 1e9:.1f} ns per body")
    print(f"ratio per disk / per particle: {bumpy / disks / (rough / a.N):.2f}; "
          f"per body / per particle: {bumpy / rough:.2f}")


if __name__ == "__main__":
    main()
