"""Cost of one damped-MD step of the Coulomb model and of one Coulomb jam (N = 128, mu = 1).

The MD step is timed on the jammed Coulomb packing compressed by 1e-3 in phi (every contact
loaded) and left to oscillate without damping (with damping the velocities of a long run
decay into subnormal numbers, whose arithmetic is many times slower, which no jam meets: a
relaxation stops at kinetic energies ~1e-20), against one FIRE iteration of the rough engine
(n = 1e4, mu = 1, eps = 0.1; ``Fire.minimise``, so ``fire.fire_loop``) on the same
configuration, in the same run (best of 5 each; the machine may be shared: compare ratios).
Usage: python benchmarks/bench_coulomb.py [--N 128] [--mu 1] [--seed 0] [--steps 200000]
                                         [--max-md-steps 10000000]
"""
import argparse
import math
import time

import roughjam as rj
from roughjam.coulomb import CoulombModel, CoulombWorkspace
from roughjam.protocol import JamParams, jam

from bench_engine import best_of  # noqa: E402  (benchmarks/ is on the path)

TRIALS = 5


def compressed(config, dphi=1e-3):
    """``config`` (with its tangential state) in a box shrunk so that phi grows by dphi."""
    ws = CoulombWorkspace(config, CoulombModel(mu=1.0))
    ws.set_box(ws.L * math.sqrt(ws.phi / (ws.phi + dphi)))
    return ws.config


def md_step(config, model, steps):
    """Seconds per MD step: ``steps`` steps (``run``, no stopping rule) from a fresh
    workspace each trial."""
    CoulombWorkspace(config, model).run(10)                      # compile
    spaces = iter([CoulombWorkspace(config, model) for _ in range(TRIALS)])
    return best_of(lambda: next(spaces).run(steps), TRIALS) / steps


def fire_iteration(config, surface, iterations):
    params = rj.FireParams(tol=1e-300, max_iter=iterations)
    fire = rj.Fire(params)
    plain = rj.Configuration(config.positions, config.angles, config.radii, config.box_length)
    done = fire.minimise(rj.System(plain, surface, params.skin), surface).fire_steps
    spaces = iter([rj.System(plain, surface, params.skin) for _ in range(TRIALS)])
    return best_of(lambda: fire.minimise(next(spaces), surface), TRIALS) / done


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--N", type=int, default=128)
    ap.add_argument("--mu", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--max-md-steps", type=int, default=CoulombModel(mu=0.0).max_md_steps,
                    help="step cap of one relaxation")
    a = ap.parse_args()
    model = CoulombModel(mu=a.mu, max_md_steps=a.max_md_steps)
    jam(model, JamParams(N=16), seed=0)                          # compile the protocol's path
    t = time.perf_counter()
    p = jam(model, JamParams(N=a.N), seed=a.seed)
    jam_s = time.perf_counter() - t
    print(f"Coulomb jam N={a.N} mu={a.mu:g} seed={a.seed}: {p.status} {p.reason} in {jam_s:.1f} s, "
          f"{p.md_steps} MD steps ({1e6 * jam_s / max(p.md_steps, 1):.2f} us per "
          f"step, protocol included), {p.steps} protocol steps")
    if p.jammed:
        m = p.analysis.measurements
        print(f"  phi_J = {m.phi_J:.5f}  z_J = {m.z_J:.4f}  n_m = {m.n_m:.4f}  rattlers = "
              f"{m.n_rattlers}  max residual = {m.max_residual:.2e}")
    c = compressed(p.config)
    md = md_step(c, CoulombModel(mu=a.mu, damping=0.0, damping_rot=0.0), a.steps)
    pairs = CoulombWorkspace(c, model).count
    fire = fire_iteration(c, rj.TriangleSurface(n=10000, mu=1.0, eps=0.1), a.steps // 2)
    print(f"MD step (N={a.N}, {pairs} listed pairs): {1e6 * md:.3f} us; rough FIRE iteration "
          f"(n=1e4 mu=1 eps=0.1): {1e6 * fire:.3f} us; ratio MD / FIRE = {md / fire:.3f}")


if __name__ == "__main__":
    main()
