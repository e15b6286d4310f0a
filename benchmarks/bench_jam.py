"""Wall time and FIRE iterations of one N = 128 jam (median over seeds; prints a table).

Usage: python benchmarks/bench_jam.py [--seeds 5] [--cases smooth,eps0.1,eps0.01]
"""
import argparse
import statistics

import roughjam as rj
from roughjam.protocol import JamParams, jam

CASES = {"smooth": rj.smooth_disks(),
         "eps0.1": rj.Surface(n=10000, mu=1.0, eps=0.1),
         "eps0.01": rj.Surface(n=10000, mu=1.0, eps=0.01)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--N", type=int, default=128)
    ap.add_argument("--cases", default=",".join(CASES))
    a = ap.parse_args()
    jam(rj.smooth_disks(), JamParams(N=16), 0)               # compile outside the timings
    jam(CASES["eps0.1"], JamParams(N=16), 0)
    print(f"{'case':<9} {'seed':>4} {'status':<7} {'wall s':>7} {'FIRE its':>10} {'us/it':>6} "
          f"{'phi_J':>8} {'z_J':>6} {'n_m':>6}")
    for name in a.cases.split(","):
        times, iters = [], []
        for seed in range(a.seeds):
            p = jam(CASES[name], JamParams(N=a.N), seed)
            m = p.analysis.measurements if p.analysis else None
            times.append(p.wall_time)
            iters.append(p.fire_iterations)
            print(f"{name:<9} {seed:>4} {p.status:<7} {p.wall_time:>7.2f} {p.fire_iterations:>10} "
                  f"{1e6 * p.wall_time / max(p.fire_iterations, 1):>6.2f} "
                  f"{m.phi_J if m else float('nan'):>8.5f} {m.z_J if m else float('nan'):>6.3f} "
                  f"{m.n_m if m else float('nan'):>6.3f}", flush=True)
        print(f"{name:<9} median wall {statistics.median(times):.2f} s, "
              f"median FIRE iterations {statistics.median(iters):.0f}", flush=True)


if __name__ == "__main__":
    main()
