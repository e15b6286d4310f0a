"""roughjam against jax-md on the same frictionless jamming protocol, side by side.

Usage: python benchmarks/bench_jaxmd.py [--seeds 5] [--N 128]
(needs the ``compare`` extra: ``pip install -e '.[compare]'``, i.e. jax and jax-md).

The protocol is the paper's, identical for both: N disks, the first N//2 with R = 0.5 and the
rest R = 0.7, v(h) = h^2/2 for h = r - R_i - R_j < 0; the same random start
(``roughjam.protocol.random_start``) at phi = 0.1, relaxed; then steps phi -> phi + dphi
(dphi = 1e-4, box and centres rescaled affinely), each followed by FIRE until
max_i |F_i|^2 < 1e-25 (at most 10^6 iterations); dphi -> -dphi/2 when V/N > 1e-16 while
compressing or V/N < 1e-16 while decompressing; stop when 1e-16 < V/N < 2e-16.  roughjam runs
``jam(smooth_disks(), JamParams(N, stop_below_window=False), seed)``, every minimisation to the
tolerance as the paper words it and as the jax-md side does; the ratio compares these two.  A
second roughjam column runs its default protocol (``JamParams(N)``: an unjammed minimisation
stops once V/N < 1e-16), for information: that is not the same algorithm as the jax-md side.
A third runs that protocol with ``minimiser="lbfgs"`` (L-BFGS, handing over to FIRE where it
stalls), roughjam's fastest frictionless jam; jax-md has no L-BFGS.  The jax-md side repeats the protocol loop of
``roughjam.protocol.jam`` in Python, float for float (same phi and box sequence), and each
minimisation is one jitted call: ``minimize.fire_descent`` with its default constants, float64
(jax_enable_x64), stepped inside ``lax.while_loop`` that tests the criterion on every
iteration, so the iteration count is exact and no Python runs between FIRE steps.  Runs
alternate roughjam / jax-md per seed, ``--repeats`` times (3 by default), and the shortest
wall time of each side counts (this machine is shared: one jam's time moves by up to 70 %
between runs); compilation is excluded from both timings (warm-ups first).

Choices on the jax-md side, made to keep it fast and fair.  The pair energy is written out
(jax-md's ``energy.soft_sphere`` is eps/alpha (1 - r/sigma)^alpha, another scale, and its
wrapper casts float parameters to float32) and mapped with ``smap.pair_neighbor_list`` with
sigma_ij = R_i + R_j.  Real coordinates in ``space.periodic(L)``, where the side L is an
argument of the jitted minimiser (the space and the neighbour-list functions are built inside
it from the traced L), so a new box costs no recompilation and no box transform of
``space.periodic_general``, and positions are rescaled affinely as roughjam does.  A half
(``OrderedSparse``) neighbour list of fixed capacity 3N without a cell list (a cell list
allocated for one box does not follow a box that changes every step, and at N = 128 it built
no faster): its O(N^2) build costs about 0.5 ms here, more than 20 FIRE steps, so instead of
rebuilding it after every box change as roughjam does (its cell-list build is cheap) the list
is kept across minimisations: its range is max(R_i + R_j) + margin + skin (1.4 + 0.1 + 0.1),
a compression rescales positions and list reference positions alike so that jax-md's own
rebuild test (a particle moved by skin/2) sees only the non-affine motion, and a rebuild is
forced only when the box has shrunk by more than (1.4 + skin)/(1.4 + margin + skin) since the
last build.  When the list is rebuilt inside the FIRE loop the stored force is recomputed with
the new list, so the convergence test always sees the exact force.  Per FIRE step this list
was about 6-10x faster than jax-md's all-pairs ``smap.pair`` at N = 128.  With the whole
protocol in jit (below), seed 0 on an idle machine: capacity 3N 5.6 s, 4N 6.0 s (the padded
entries are evaluated too); skin 0.05, 0.1, 0.2 with margin 0.1: 6.1, 6.0, 5.9 s; margin 0.2:
6.2 s.  A list that overflows is grown by half and the minimisation (or the jam) run again,
which the output counts.

Two jax-md drivers run the same algorithm.  "jax-md" (``JaxMDJammer.jam``) repeats the
protocol loop in Python with one jitted call per minimisation; "jax-md jit"
(``JaxMDJammer.jam_jit``) puts the protocol's loop inside jit too (``lax.while_loop`` over
the steps around the ``lax.while_loop`` over FIRE steps, the bisection in ``jnp.where``), so
that a jam is one call after the start's relaxation, as a jax-md user aiming at speed would
write it.  The jitted loop removes the per-minimisation dispatch and host transfer (a jam has
about 7400 minimisations, most of a few FIRE steps below phi ~ 0.7): it made the jam 1.8 times
faster (7.9 s against 14.3 s for seed 0 in one run on this machine).  Both drivers take the
same phi and box sequence to rounding (XLA may reorder the box arithmetic), hence slightly
different iteration counts and the same phi_J to 5-6 digits.  The ratio quoted is against the
faster of the two for each seed.

jax-md's FIRE (jax_md/minimize.py, ``fire_descent``) is Bitzek et al.'s 2006 FIRE with
velocity Verlet, not FIRE 2.0 as in roughjam (semi-implicit Euler, mixing before the move, half
step back on uphill motion, dt_min): the power test and mixing come after the full step, and on
F.P < 0 it only zeroes the momenta, with no half step back and no floor on dt.  The force norm
in the mixing is floored, F_norm = sqrt(|F|^2 + 1e-6), so once |F| << 1e-3 (the tail of
every minimisation, which must reach max_i |F_i| < 3e-13, and the whole near-jamming regime,
where |F| ~ 1e-7) P -> P + alpha (F |P|/F_norm - P) reduces to the
damping P -> (1 - alpha) P: damped MD that restarts only on uphill steps.  Its constants go
through ``util.static_cast`` = ``numpy.min_scalar_type``, which off TPU makes them float16
(dt_start = alpha_start = 0.0999756, dt_max = 0.3999023, f_inc = 1.0996094, f_alpha = 0.9897461,
n_min uint8), and dt and alpha are then carried and updated in float16 (velocity Verlet casts dt
to float32); positions, momenta and forces stay float64.  F.P = 0 exactly counts as a downhill
step for n_pos but changes neither dt nor alpha (textbook FIRE resets on P <= 0).
"""
import argparse
import importlib.metadata
import math
import os
import statistics
import time
import warnings

import numpy as np

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
from jax import lax  # noqa: E402
from jax_md import minimize, partition, quantity, smap, space  # noqa: E402

import roughjam as rj  # noqa: E402
from roughjam import FireParams  # noqa: E402
from roughjam.protocol import JamParams, jam, random_start  # noqa: E402

# jax's scatter warns about an int64 -> int32 cast inside jax-md's neighbour list under x64.
warnings.filterwarnings("ignore", message="scatter inputs have incompatible types", category=FutureWarning)

FIRE = FireParams()        # tol = 1e-25, max_iter = 10^6: the same criterion and cap for both
SKIN = 0.1                 # jax-md's dr_threshold: rebuild after a (non-affine) move of SKIN/2
MARGIN = 0.1               # extra list range that absorbs the affine compression between rebuilds


def version(dist):
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "?"


class JaxMDJammer:
    """The protocol of ``roughjam.protocol.jam`` with each minimisation one jitted jax-md call.

    The neighbour list (range r_cut + MARGIN + SKIN) is kept from one minimisation to the next;
    a compression step rescales positions and list reference positions alike, so jax-md's own
    displacement test sees only the non-affine motion, and the list is rebuilt before a
    minimisation when the box has shrunk by more than the factor
    s_min = (r_cut + SKIN) / (r_cut + MARGIN + SKIN) since the last build: a pair outside the
    list at build time is then still farther apart than r_cut.
    """

    def __init__(self, params: JamParams, skin: float = SKIN, margin: float = MARGIN,
                 capacity_per_particle: int = 3):
        self.params = params
        self.radii = params.radii()
        self.N = params.N
        self.skin = skin
        self.r_cut = 2.0 * float(self.radii.max())           # max sigma_ij: the energy's range
        self.list_cutoff = self.r_cut + margin
        self.s_min = (self.r_cut + skin) / (self.list_cutoff + skin)
        self.capacity = capacity_per_particle * self.N
        self.reallocations = 0
        self.forced_rebuilds = 0
        radii = jnp.asarray(self.radii, dtype=jnp.float64)
        list_cutoff, tol = self.list_cutoff, FIRE.tol

        def harmonic(dr, sigma, **unused):
            return jnp.where(dr < sigma, 0.5 * (sigma - dr) ** 2, 0.0)

        def functions(L):
            disp, shift = space.periodic(L)
            nf = partition.neighbor_list(disp, L, list_cutoff, skin, disable_cell_list=True,
                                         format=partition.OrderedSparse)
            pair = smap.pair_neighbor_list(harmonic, space.canonicalize_displacement_or_metric(disp),
                                           sigma=lambda a, b: a + b)

            def energy(R, neighbor, **unused):
                return pair(R, neighbor, sigma=radii)
            return nf, energy, shift

        def relax(R, scale, L, nbrs, rebuild, max_iter):
            """Rescale by ``scale`` into the box L, then FIRE; returns packed results and the list."""
            nf, energy, shift = functions(L)
            force = quantity.force(energy)
            init, apply = minimize.fire_descent(energy, shift)       # jax-md's defaults
            R = R * scale
            ref = nbrs.reference_position * scale
            # a reference half a box away forces jax-md's own update to rebuild
            ref = jnp.where(rebuild, R + 0.5 * L, ref)
            new = nf.update(R, nbrs.set(reference_position=ref))
            rebuilt = jnp.any(new.reference_position != ref)
            state = init(R, neighbor=new)

            def residual(s):
                return jnp.max(jnp.sum(s.force ** 2, axis=1))

            def cond(c):
                s, nb, it, _ = c
                r = residual(s)
                return (r >= tol) & (it < max_iter) & jnp.isfinite(r) & (nb.did_buffer_overflow == 0)

            def body(c):
                s, nb, it, any_rebuilt = c
                s = apply(s, neighbor=nb)
                new = nf.update(s.position, nb)
                rebuilt = jnp.any(new.reference_position != nb.reference_position)
                # a list rebuilt after the step: recompute the stored force with it, so that the
                # convergence test and the next half kick use the exact force
                s = lax.cond(rebuilt, lambda s: s.set(force=force(s.position, neighbor=new)),
                             lambda s: s, s)
                return s, new, it + 1, any_rebuilt | rebuilt

            state, new, it, rebuilt = lax.while_loop(
                cond, body, (state, new, jnp.zeros((), jnp.int64), rebuilt))
            out = jnp.stack([energy(state.position, new), residual(state), it.astype(jnp.float64),
                             (new.did_buffer_overflow != 0).astype(jnp.float64),
                             rebuilt.astype(jnp.float64)])
            return state.position, new, out

        self._relax = jax.jit(relax)

        p, rad2 = params, float(np.sum(self.radii ** 2))
        min_L = 2.0 * (self.list_cutoff + self.skin)

        def protocol(R, L, nbrs, max_iter):
            """The whole protocol from a relaxed start in one jitted loop (``jam_jit``):
            returns (R, L, list, [event, phi, steps, flips, iterations]); event 1 jammed,
            2 failed, 3 the list overflowed."""
            def cond(c):
                return c[-1] == 0

            def body(c):
                R, L, nbrs, L_build, phi, dphi, steps, flips, its, event = c
                phi_new = phi + dphi
                L_new = jnp.sqrt(jnp.pi * rad2 / phi_new)
                rebuild = L_new / L_build < self.s_min
                R1, new, out = relax(R, L_new / L, L_new, nbrs, rebuild, max_iter)
                V, res, it, overflow, rebuilt = out[0], out[1], out[2], out[3], out[4]
                e = V / p.N
                flip = ((dphi > 0) & (e >= p.v_low)) | ((dphi < 0) & (e <= p.v_low))
                dphi_new = jnp.where(flip, -dphi / 2, dphi)
                event = jnp.select(
                    [overflow > 0, steps >= p.max_steps, L_new <= min_L, ~(res < tol),
                     (p.v_low < e) & (e < p.v_high), jnp.abs(dphi_new) < p.dphi_min],
                    [3, 2, 2, 2, 1, 2], 0)
                return (R1, L_new, new, jnp.where(rebuilt > 0, L_new, L_build), phi_new, dphi_new,
                        steps + 1, flips + flip, its + it, event)

            phi0 = jnp.pi * rad2 / L ** 2
            c = lax.while_loop(cond, body, (R, L, nbrs, L, phi0, jnp.float64(p.dphi),
                                            jnp.int64(0), jnp.int64(0), jnp.float64(0.0),
                                            jnp.int64(0)))
            R, L, nbrs, _, phi, _, steps, flips, its, event = c
            return R, L, nbrs, jnp.stack([event.astype(jnp.float64), phi, steps.astype(jnp.float64),
                                          flips.astype(jnp.float64), its])

        self._protocol = jax.jit(protocol)
        # one host-side list function and one template (their static fields key the jit cache)
        cfg = random_start(params, 0)
        disp, _ = space.periodic(cfg.box_length)
        self._host_nf = partition.neighbor_list(disp, cfg.box_length, list_cutoff, skin,
                                                disable_cell_list=True, format=partition.OrderedSparse)
        self._template = self._make_template(self.capacity, cfg)
        self.nbrs, self.L_build = self._template, None

    def _make_template(self, capacity, cfg):
        nb = self._host_nf.allocate(jnp.asarray(cfg.positions))
        return nb.set(idx=jnp.full((2, capacity), self.N, dtype=nb.idx.dtype), max_occupancy=capacity)

    def compiled_variants(self):
        return self._relax._cache_size()

    def reset(self):
        self.nbrs, self.L_build = self._template, None

    def minimise(self, R, L_old, L, max_iter=FIRE.max_iter):
        """Rescale R from the box L_old to L, run FIRE; (R, V, max |F_i|^2, iterations).

        A list that overflows is grown (a new shape: one recompilation) and the run redone.
        """
        while True:
            rebuild = self.L_build is None or L / self.L_build < self.s_min
            self.forced_rebuilds += rebuild
            R1, nbrs, out = self._relax(R, L / L_old, L, self.nbrs, rebuild, max_iter)
            V, res, it, overflow, rebuilt = np.asarray(out).tolist()
            if not overflow:
                self.nbrs = nbrs
                if rebuilt:
                    self.L_build = L
                return R1, V, res, int(it)
            self.capacity = int(1.5 * self.capacity)
            self.reallocations += 1
            self._template = self._make_template(self.capacity, random_start(self.params, 0))
            self.nbrs, self.L_build = self._template, None

    def jam(self, seed):
        """Returns a dict: status, reason, phi_J, fire_iterations, steps, flips, wall_time."""
        p = self.params
        t0 = time.perf_counter()
        self.reset()
        cfg = random_start(p, seed)
        L = cfg.box_length
        R, V, res, it = self.minimise(jnp.asarray(cfg.positions), L, L)
        iterations, steps, flips = it, 0, 0
        rad2 = float(np.sum(self.radii ** 2))
        phi, dphi = float(np.pi * rad2 / L ** 2), p.dphi
        min_L = 2.0 * (self.list_cutoff + self.skin)

        def end(status, reason=""):
            return dict(status=status, reason=reason, phi_J=math.pi * rad2 / L ** 2 if status == "jammed"
                        else float("nan"), fire_iterations=iterations, steps=steps, flips=flips,
                        wall_time=time.perf_counter() - t0)

        if not res < FIRE.tol:
            return end("failed", f"relaxing the random start: residual {res:.3g} after {it} iterations")
        while True:
            if steps >= p.max_steps:
                return end("failed", f"step budget max_steps={p.max_steps} exhausted at phi={phi:.6f}")
            phi += dphi
            L_new = math.sqrt(math.pi * rad2 / phi)
            if L_new <= min_L:
                return end("failed", f"box_length {L_new:.4g} below {min_L:.4g}")
            R, V, res, it = self.minimise(R, L, L_new)
            L = L_new
            iterations += it
            steps += 1
            if not res < FIRE.tol:
                return end("failed", f"FIRE did not converge at phi={phi:.10f} (residual {res:.3g}, "
                                     f"{it} iterations)")
            e = V / p.N
            if p.v_low < e < p.v_high:
                return end("jammed")
            if (dphi > 0 and e >= p.v_low) or (dphi < 0 and e <= p.v_low):
                dphi = -dphi / 2
                flips += 1
                if abs(dphi) < p.dphi_min:
                    return end("failed", f"|dphi| fell below dphi_min={p.dphi_min:g} at phi={phi:.12f}")


    def jam_jit(self, seed):
        """``jam`` with the protocol's loop inside jit as well (``protocol``): one call per
        jam after the start's relaxation; a list that overflows is grown and the jam rerun."""
        t0 = time.perf_counter()
        p = self.params
        while True:
            self.reset()
            cfg = random_start(p, seed)
            L = cfg.box_length
            R, V, res, it = self.minimise(jnp.asarray(cfg.positions), L, L)
            if not res < FIRE.tol:
                return dict(status="failed", reason="relaxing the random start", phi_J=float("nan"),
                            fire_iterations=it, wall_time=time.perf_counter() - t0)
            R, L, nbrs, out = self._protocol(R, L, self.nbrs, FIRE.max_iter)
            event, phi, steps, flips, its = np.asarray(out).tolist()
            if event != 3:
                break
            self.capacity = int(1.5 * self.capacity)
            self.reallocations += 1
            self._template = self._make_template(self.capacity, cfg)
        return dict(status="jammed" if event == 1 else "failed", reason="" if event == 1 else
                    f"failed at phi={phi:.10f} after {steps:.0f} steps", phi_J=phi if event == 1
                    else float("nan"), fire_iterations=it + int(its), steps=int(steps),
                    flips=int(flips), wall_time=time.perf_counter() - t0)


def mean_se(xs):
    xs = [x for x in xs if math.isfinite(x)]
    if not xs:
        return float("nan"), float("nan")
    m = statistics.fmean(xs)
    return m, (statistics.stdev(xs) / math.sqrt(len(xs)) if len(xs) > 1 else float("nan"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="run seeds 0 .. K-1 (default 5)")
    ap.add_argument("--N", type=int, default=128)
    ap.add_argument("--repeats", type=int, default=3,
                    help="runs of each jam on each side; the shortest wall time counts (default 3)")
    a = ap.parse_args()
    params = JamParams(N=a.N)
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = os.cpu_count()
    print(f"cores: {os.cpu_count()} (usable by this process: {affinity}); "
          f"roughjam {rj.__version__}, jax {jax.__version__}, jaxlib {version('jaxlib')}, "
          f"jax-md {version('jax-md')}, numba {version('numba')}; jax backend "
          f"{jax.default_backend()} {jax.devices()}; x64 {jax.config.jax_enable_x64}")

    # warm-ups: compilation is excluded from every timing below
    t = time.perf_counter()
    jam(rj.smooth_disks(), JamParams(N=16), 0)
    jam(rj.smooth_disks(), JamParams(N=16, minimiser="lbfgs"), 0)
    t_rj = time.perf_counter() - t
    t = time.perf_counter()
    jm = JaxMDJammer(params)
    warm = random_start(params, 10 ** 6)
    jm.minimise(jnp.asarray(warm.positions), warm.box_length, warm.box_length, max_iter=100)
    t_jm = time.perf_counter() - t
    t = time.perf_counter()
    jm.jam_jit(10 ** 6)
    t_jit = time.perf_counter() - t
    n_compiled = jm.compiled_variants()
    jm.forced_rebuilds = 0
    print(f"warm-up (not timed below): roughjam jam N=16 seed 0 ({t_rj:.1f} s, numba kernels cached "
          f"or compiled); jax-md one FIRE run capped at 100 steps on seed 10^6's start at N={a.N} "
          f"({t_jm:.1f} s, jit compilation); jax-md whole protocol in jit, seed 10^6 ({t_jit:.1f} s)")
    print(f"jax-md: fire_descent defaults, float64, lax.while_loop per minimisation, OrderedSparse "
          f"neighbour list (capacity {jm.capacity}, range {jm.list_cutoff} + skin {jm.skin}, no cell list, "
          f"kept across box changes); each jam run {a.repeats} times on each side, the shortest time counts")
    print()
    hdr = (f"{'seed':>4} {'rj s':>8} {'jaxmd s':>9} {'ratio':>7} {'rj FIRE its':>12} "
           f"{'jaxmd FIRE its':>14} {'rj phi_J':>10} {'jaxmd phi_J':>11} {'rj us/it':>8} {'jm us/it':>8}"
           f" {'rj default s':>12} {'its':>8} {'phi_J':>9} {'jit s':>7} {'jit its':>8} {'jit phi_J':>9}"
           f" {'lbfgs s':>7} {'evals':>8} {'phi_J':>9}")
    print(hdr, flush=True)
    rows = []
    literal = JamParams(N=a.N, stop_below_window=False)
    lbfgs = JamParams(N=a.N, minimiser="lbfgs")
    for seed in range(a.seeds):
        runs = [(jam(rj.smooth_disks(), literal, seed), jam(rj.smooth_disks(), params, seed),
                 jm.jam(seed), jm.jam_jit(seed), jam(rj.smooth_disks(), lbfgs, seed))
                for _ in range(a.repeats)]
        p, d, q, w, b = runs[-1]
        r_phi = p.analysis.measurements.phi_J if p.jammed else float("nan")
        d_phi = d.analysis.measurements.phi_J if d.jammed else float("nan")
        b_phi = b.analysis.measurements.phi_J if b.jammed else float("nan")
        row = dict(seed=seed, rj_t=min(r[0].wall_time for r in runs),
                   jm_t=min(r[2]["wall_time"] for r in runs), rj_it=(p.fire_steps + p.lbfgs_evaluations),
                   jm_it=q["fire_iterations"], rj_phi=r_phi, jm_phi=q["phi_J"],
                   d_t=min(r[1].wall_time for r in runs), d_it=(d.fire_steps + d.lbfgs_evaluations), d_phi=d_phi,
                   w_t=min(r[3]["wall_time"] for r in runs), w_it=w["fire_iterations"], w_phi=w["phi_J"],
                   b_t=min(r[4].wall_time for r in runs), b_it=(b.fire_steps + b.lbfgs_evaluations),
                   b_phi=b_phi)
        rows.append(row)
        print(f"{seed:>4} {row['rj_t']:>8.2f} {row['jm_t']:>9.2f} {row['jm_t'] / row['rj_t']:>7.1f} "
              f"{row['rj_it']:>12} {row['jm_it']:>14} {r_phi:>10.6f} {q['phi_J']:>11.6f} "
              f"{1e6 * row['rj_t'] / max(row['rj_it'], 1):>8.2f} "
              f"{1e6 * row['jm_t'] / max(row['jm_it'], 1):>8.2f} {row['d_t']:>12.2f} "
              f"{(d.fire_steps + d.lbfgs_evaluations):>8} {d_phi:>9.6f} {row['w_t']:>7.2f} "
              f"{row['w_it']:>8} {row['w_phi']:>9.6f} {row['b_t']:>7.2f} {row['b_it']:>8} "
              f"{b_phi:>9.6f}", flush=True)
        for name, status, reason in (("roughjam", p.status, p.reason), ("jax-md", q["status"], q["reason"]),
                                     ("jax-md jit", w["status"], w["reason"]),
                                     ("roughjam default", d.status, d.reason),
                                     ("roughjam lbfgs", b.status, b.reason)):
            if status != "jammed":
                print(f"     {name} seed {seed} failed: {reason}", flush=True)

    def med(k):
        return statistics.median(r[k] for r in rows)

    print()
    print(f"median wall time: roughjam {med('rj_t'):.2f} s, jax-md {med('jm_t'):.2f} s; median ratio "
          f"jax-md/roughjam {statistics.median(r['jm_t'] / r['rj_t'] for r in rows):.1f}")
    print(f"median FIRE iterations: roughjam {med('rj_it'):.0f}, jax-md {med('jm_it'):.0f}")
    print(f"roughjam's default protocol (unjammed minimisations stop at V/N < v_low; not the jax-md "
          f"algorithm): median {med('d_t'):.2f} s, {med('d_it'):.0f} FIRE iterations; median ratio "
          f"jax-md/that {statistics.median(r['jm_t'] / r['d_t'] for r in rows):.1f}")
    best = [min(r["jm_t"], r["w_t"]) for r in rows]
    print(f"jax-md with the whole protocol in jit: median {med('w_t'):.2f} s, {med('w_it'):.0f} FIRE "
          f"iterations; the faster jax-md driver per seed against roughjam: median ratio "
          f"{statistics.median(b / r['rj_t'] for b, r in zip(best, rows)):.1f} (every minimisation to "
          f"the tolerance), {statistics.median(b / r['d_t'] for b, r in zip(best, rows)):.1f} "
          f"(roughjam's default protocol)")
    print(f"roughjam's default protocol with minimiser = \"lbfgs\" (force evaluations, L-BFGS's and "
          f"FIRE's): median {med('b_t'):.2f} s, {med('b_it'):.0f} evaluations; the faster jax-md "
          f"driver per seed against it: median ratio "
          f"{statistics.median(x / r['b_t'] for x, r in zip(best, rows)):.1f}")
    print(f"median time per FIRE iteration: roughjam "
          f"{statistics.median(1e6 * r['rj_t'] / r['rj_it'] for r in rows):.2f} us, jax-md "
          f"{statistics.median(1e6 * r['jm_t'] / r['jm_it'] for r in rows):.2f} us")
    for name, k in (("roughjam", "rj_phi"), ("jax-md", "jm_phi"), ("jax-md jit", "w_phi"),
                    ("roughjam default", "d_phi"), ("roughjam lbfgs", "b_phi")):
        m, se = mean_se([r[k] for r in rows])
        print(f"phi_J {name:<16}: {m:.6f} +- {se:.6f} (mean +- standard error, "
              f"{sum(math.isfinite(r[k]) for r in rows)} jammed of {len(rows)})")
    recompiled = jm.compiled_variants() - n_compiled
    print(f"jax-md recompilations during the timed runs: {recompiled}; neighbour-list reallocations: "
          f"{jm.reallocations}; forced list rebuilds (jam starts and box changes): {jm.forced_rebuilds}")


if __name__ == "__main__":
    main()
