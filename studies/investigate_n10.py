"""Is z_J(mu) at n = 10 sensitive to the minimiser, the angle inertia, the tolerance or the
rattler rule?  Prints mean +- standard error of z_J, phi_J, n_m over seeds per variant.

Usage: python studies/investigate_n10.py [--seeds 4] [--mu 0.1,0.464,1.0]
"""
import argparse

import numpy as np

import roughjam as rj
from roughjam.analysis import analyse
from roughjam.protocol import JamParams, jam

VARIANTS = {"default": rj.FireParams(),
            "tol 1e-28": rj.FireParams(tol=1e-28),
            "inertia 4 R^2": rj.FireParams(inertia=4.0),
            "dt_max 0.1": rj.FireParams(dt_max=0.1)}


def mean_se(x):
    x = np.asarray(x, float)
    return f"{x.mean():.3f} +- {x.std(ddof=1) / np.sqrt(len(x)):.3f}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--mu", default="0.1,0.464,1.0")
    ap.add_argument("--N", type=int, default=128)
    a = ap.parse_args()
    print(f"n = 10, eps = 0.1, N = {a.N}, seeds 0..{a.seeds - 1}")
    print(f"{'mu':>6} {'variant':<22} {'z_J':>16} {'phi_J':>16} {'n_m':>16}")
    for mu in map(float, a.mu.split(",")):
        s = rj.TriangleSurface(n=10, mu=mu, eps=0.1)
        for name, fire in VARIANTS.items():
            packs = [jam(s, JamParams(N=a.N), k, fire) for k in range(a.seeds)]
            ms = [p.analysis.measurements for p in packs if p.jammed]
            print(f"{mu:>6g} {name:<22} {mean_se([m.z_J for m in ms]):>16} "
                  f"{mean_se([m.phi_J for m in ms]):>16} {mean_se([m.n_m for m in ms]):>16}",
                  flush=True)
            if name == "default":
                m3 = [analyse(p.config, s, 3).measurements for p in packs if p.jammed]
                print(f"{mu:>6g} {'default, rattler < 3':<22} {mean_se([m.z_J for m in m3]):>16} "
                      f"{'':>16} {mean_se([m.n_m for m in m3]):>16}", flush=True)


if __name__ == "__main__":
    main()
