"""MD steps per Coulomb jam against the time step and the damping (prints one line per pair).

Usage: python benchmarks/coulomb_dt_damping.py [--N 32] [--mu 1] [--seeds 4] DT:B [DT:B ...]
e.g.   python benchmarks/coulomb_dt_damping.py 0.1:0.15 0.2:0.15
"""
import argparse
import time

from roughjam.coulomb import CoulombModel
from roughjam.protocol import JamParams, jam


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--N", type=int, default=32)
    ap.add_argument("--mu", type=float, default=1.0)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("pairs", nargs="+", help="DT:B, time step and damping (b = b_r)")
    a = ap.parse_args()
    for pair in a.pairs:
        dt, b = (float(x) for x in pair.split(":"))
        model = CoulombModel(mu=a.mu, damping=b, damping_rot=b, dt=dt)
        steps, wall, out = 0, 0.0, []
        for seed in range(a.seeds):
            t = time.perf_counter()
            p = jam(model, JamParams(N=a.N), seed=seed)
            wall += time.perf_counter() - t
            steps += p.md_steps
            m = p.analysis.measurements if p.jammed else None
            out.append(f"phi_J={m.phi_J:.4f} z_J={m.z_J:.2f}" if m else f"failed: {p.reason}")
        print(f"dt={dt:g} b={b:g}: {steps / a.seeds / 1e6:.2f}M MD steps per jam, "
              f"{wall / a.seeds:.1f} s per jam; " + "; ".join(out), flush=True)


if __name__ == "__main__":
    main()
