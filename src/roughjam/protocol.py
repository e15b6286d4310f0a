"""The paper's jamming protocol: compress, bisect on the energy, stop in a window.

From a random configuration at phi_start (relaxed first as frictionless disks,
see ``JamParams``), the box is rescaled so that phi -> phi + dphi and V is
minimised with FIRE.  When a minimum has V/N > v_low while compressing, dphi
-> -dphi/2 (decompress); when V/N < v_low while decompressing, dphi -> -dphi/2
again.  The jam ends when v_low < V/N < v_high.  It fails, with its reason,
if FIRE does not converge, |dphi| falls below dphi_min, or max_steps is hit.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, fields
from typing import Callable

import numpy as np

from .analysis import Analysis, analyse
from .lbfgs import LbfgsParams
from .minimiser import BELOW_FLOOR, FireParams, Workspace
from .model import Configuration, Surface
from .profiles import smooth_disks

ROUGHNESS_LIMIT = 0.1
MINIMISERS = Workspace.METHODS


@dataclass(frozen=True)
class JamParams:
    """Protocol parameters (defaults: the paper's).

    N                 -- number of disks, >= 2; half small, half large (large ones first
                         rounding down)
    radius_small, radius_large -- R_S and R_L
    phi_start         -- packing fraction of the random start; the start is relaxed
                         as frictionless disks (mu = 0) before the rough surface acts
    dphi              -- first compression step
    v_low, v_high     -- the target window for V/N
    dphi_min          -- the jam fails when |dphi| falls below this
    max_steps         -- the jam fails after this many compression/decompression steps
    rattler_threshold -- particles with fewer contacts are rattlers (2; 3 is usual at mu = 0)
    stop_below_window -- stop a minimisation as soon as (V + K)/N < v_low, K FIRE's
                         kinetic energy: its verdict (below the window) is then known,
                         since FIRE never raises V + K.  The next step starts from that
                         state.  False runs every minimisation to FIRE's tolerance, as the
                         paper words it; the jammed packing is fully minimised either way
    minimiser         -- "fire" (the paper's) or "lbfgs": L-BFGS, handing over to FIRE
                         when it stalls (``minimiser.Workspace.minimise``); the same
                         tolerance and the same verdicts, other trajectories
    """

    N: int = 128
    radius_small: float = 0.5
    radius_large: float = 0.7
    phi_start: float = 0.1
    dphi: float = 1e-4
    v_low: float = 1e-16
    v_high: float = 2e-16
    dphi_min: float = 1e-15
    max_steps: int = 100_000
    rattler_threshold: int = 2
    stop_below_window: bool = True
    minimiser: str = "fire"

    def __post_init__(self):
        def bad(name, allowed):
            raise ValueError(f"{name} must be {allowed} (got {getattr(self, name)!r})")

        for f in fields(self):
            v = getattr(self, f.name)
            if f.type in ("bool", bool):
                if not isinstance(v, bool):
                    bad(f.name, "true or false")
                continue
            if f.type in ("str", str):
                if v not in MINIMISERS:
                    bad(f.name, " or ".join(repr(m) for m in MINIMISERS))
                continue
            want_int = f.type in ("int", int)
            if isinstance(v, bool) or not isinstance(v, int if want_int else (int, float)):
                bad(f.name, "an integer" if want_int else "a number")
            if not math.isfinite(v):
                bad(f.name, "finite")
        if self.N < 2:
            bad("N", "an integer >= 2")
        for name in ("radius_small", "radius_large", "dphi", "v_low", "dphi_min", "max_steps"):
            if getattr(self, name) <= 0:
                bad(name, "> 0")
        if self.radius_large < self.radius_small:
            bad("radius_large", f">= radius_small ({self.radius_small})")
        if not 0 < self.phi_start < 1:
            bad("phi_start", "in (0, 1)")
        if self.v_high <= self.v_low:
            bad("v_high", f"> v_low ({self.v_low})")
        if self.rattler_threshold < 0:
            bad("rattler_threshold", ">= 0")

    def radii(self) -> np.ndarray:
        """Radii: N//2 small then N - N//2 large."""
        n_small = self.N // 2
        return np.r_[np.full(n_small, self.radius_small), np.full(self.N - n_small, self.radius_large)]

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True, eq=False)
class Packing:
    """The outcome of one jam.

    status is "jammed" or "failed"; ``reason`` says why a jam failed.
    ``analysis`` is None for a failed jam.  ``warnings`` lists caveats (such as a
    roughness amplitude beyond the model's perturbative range).
    """

    config: Configuration
    surface: Surface
    params: JamParams
    seed: int
    status: str
    reason: str = ""
    analysis: Analysis | None = None
    fire: FireParams = FireParams()
    lbfgs: LbfgsParams = LbfgsParams()
    fire_iterations: int = 0
    steps: int = 0
    flips: int = 0
    wall_time: float = 0.0
    warnings: tuple = field(default_factory=tuple)

    @property
    def jammed(self) -> bool:
        return self.status == "jammed"

    def summary(self) -> dict:
        """Flat JSON-ready record of parameters, status and measurements."""
        out = dict(status=self.status, reason=self.reason, seed=self.seed, N=self.params.N,
                   n=self.surface.n, mu=self.surface.mu, eps=self.surface.eps,
                   minimiser=self.params.minimiser,
                   max_f=self.surface.max_f, fire_iterations=self.fire_iterations,
                   steps=self.steps, flips=self.flips, wall_time=self.wall_time,
                   warnings=list(self.warnings))
        if self.analysis is not None:
            out.update(self.analysis.measurements.to_dict())
        return out


def roughness_warnings(surface: Surface) -> tuple:
    if surface.max_f > ROUGHNESS_LIMIT:
        return (f"roughness amplitude max f = {surface.max_f:.3g} exceeds {ROUGHNESS_LIMIT}: "
                "the expansion around disks (mu/n << 1) is not reliable here",)
    return ()


LBFGS_MU_LIMIT = 1.0


def minimiser_warnings(surface: Surface, params: JamParams) -> tuple:
    """A caveat for L-BFGS beyond mu = 1, where its phi_J differs from FIRE's (README)."""
    if params.minimiser == "lbfgs" and surface.mu > LBFGS_MU_LIMIT:
        return (f"minimiser 'lbfgs' at mu = {surface.mu:g} > {LBFGS_MU_LIMIT:g}: phi_J comes out "
                "higher than with FIRE, the paper's minimiser (+0.007, 3.7 standard errors, at "
                "mu = 4, eps = 0.25, N = 128); z_J and n_m agree",)
    return ()


def random_start(params: JamParams, seed: int) -> Configuration:
    """Uniform random centres and angles in [0, 2 pi) at phi_start."""
    rng = np.random.default_rng(seed)
    rad = params.radii()
    L = math.sqrt(math.pi * np.sum(rad**2) / params.phi_start)
    return Configuration(rng.random((params.N, 2)) * L, rng.uniform(0, 2 * np.pi, params.N), rad, L)


Progress = Callable[[dict], None]


def jam(surface: Surface, params: JamParams = JamParams(), seed: int = 0,
        fire: FireParams = FireParams(), progress: Progress | None = None,
        lbfgs: LbfgsParams = LbfgsParams()) -> Packing:
    """Run the protocol once; deterministic for a given seed.

    Every minimisation uses ``params.minimiser``; ``lbfgs`` is used only by "lbfgs".
    """
    t0 = time.perf_counter()
    ws = Workspace(random_start(params, seed), surface, fire, lbfgs)
    method = params.minimiser
    res = ws.minimise(smooth_disks(), method=method)
    iterations, steps, flips = res.iterations, 0, 0
    rad2 = float(np.sum(ws.radii**2))
    phi, dphi = ws.phi, params.dphi
    floor = params.v_low * params.N if params.stop_below_window else 0.0

    def end(status, reason=""):
        analysis = analyse(ws.config, surface, params.rattler_threshold) if status == "jammed" else None
        return Packing(ws.config, surface, params, seed, status, reason, analysis, fire, lbfgs,
                       iterations, steps, flips, time.perf_counter() - t0,
                       roughness_warnings(surface) + minimiser_warnings(surface, params))

    if not res.converged:
        return end("failed", f"relaxing the random start: FIRE {res.message}")
    while True:
        if steps >= params.max_steps:
            return end("failed", f"step budget max_steps={params.max_steps} exhausted at phi={phi:.6f}")
        phi += dphi
        L = math.sqrt(math.pi * rad2 / phi)
        if L <= ws.min_box_length:
            return end("failed", f"box_length {L:.4g} at phi={phi:.4f} is below "
                                 f"{ws.min_box_length:.4g}, too small for N={params.N}")
        ws.set_box(L)
        res = ws.minimise(floor=floor, method=method)
        step_iterations = res.iterations
        if res.converged and params.v_low < res.energy / params.N < params.v_high:
            res = ws.minimise(confirm=True, method=method)   # on a fresh list, as evaluate() sees it
            step_iterations += res.iterations
        iterations += step_iterations
        steps += 1
        if not (res.converged or res.status == BELOW_FLOOR):
            return end("failed", f"FIRE {res.message} at phi={phi:.10f} "
                                 f"(max residual {res.max_residual:.3g})")
        e = res.energy / params.N
        if progress is not None:
            progress(dict(phi=phi, energy_per_particle=e, dphi=dphi, flips=flips, steps=steps,
                          iterations=step_iterations))
        if params.v_low < e < params.v_high:
            return end("jammed")
        if (dphi > 0 and e >= params.v_low) or (dphi < 0 and e <= params.v_low):
            dphi = -dphi / 2
            flips += 1
            if abs(dphi) < params.dphi_min:
                return end("failed", f"|dphi| fell below dphi_min={params.dphi_min:g} at phi={phi:.12f}")
