"""The paper's jamming protocol: compress, bisect on the energy, stop in a window.

From a random configuration at phi_start (relaxed first as frictionless disks,
see ``JamParams``), the box is rescaled so that phi -> phi + dphi and V is
minimised (FIRE by default).  When a minimum has V/N > v_low while compressing,
dphi -> -dphi/2 (decompress); when V/N < v_low while decompressing, dphi -> -dphi/2
again.  The jam ends when v_low < V/N < v_high.  It fails, with its reason, if a
minimisation does not converge, |dphi| falls below dphi_min, or max_steps is hit.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from numbers import Integral
from typing import Any, Callable, ClassVar

import numpy as np

from . import checks, models
from .analysis import Analysis
from .fire import Fire, FireParams
from .protocol_loop import (DPHI_MIN, JAMMED, MAX_STEPS, NOT_CONVERGED, RUNNING, SMALL_BOX,
                            START, ProtocolState, compress)
from .lbfgs import Lbfgs, LbfgsParams
from .md import MdParams, md_stiffness
from .minimisers import MINIMISERS
from .model import Configuration
from .result import Status
from .surfaces import Surface, smooth_disks
from .system import System

ROUGHNESS_LIMIT = 0.1
LBFGS_MU_LIMIT = 1.0
MAX_N = 10_000_000
MAX_SEED = 2**63 - 1            # seeds are stored as 64-bit integers
BYTES_PER_PARTICLE = 2_000      # state, pair table (15 float64 rows for ~8 pairs) and copies


@dataclass(frozen=True)
class JamParams:
    """Protocol parameters (defaults: the paper's).

    Attributes:
        N: number of disks, >= 2: N // 2 small ones, the rest large.
        radius_small: R_S.
        radius_large: R_L.
        phi_start: packing fraction of the random start; the start is relaxed
            as frictionless disks (mu = 0) before the rough surface acts.
        dphi: first compression step.
        v_low: lower end of the target window for V/N.
        v_high: upper end of the target window for V/N.
        dphi_min: the jam fails when |dphi| falls below this.
        max_steps: the jam fails after this many compression/decompression steps.
        rattler_threshold: particles with fewer contacts are rattlers (2; 3 is usual at mu = 0).
        stop_below_window: stop a minimisation as soon as (V + K)/N < v_low, K FIRE's
            kinetic energy: its verdict (below the window) is then known,
            since FIRE never raises V + K.  The next step starts from that
            state.  False runs every minimisation to FIRE's tolerance, as the
            paper words it; the jammed packing is fully minimised either way.
        minimiser: "fire" (the paper's) or "lbfgs": L-BFGS, handing over to FIRE
            when it stalls (``lbfgs.Lbfgs``); the same tolerance and the
            same verdicts, other trajectories.  "md": damped molecular dynamics
            (``md.DampedMd``, the Coulomb baseline's integrator and stopping rule, on
            the kinetic energy; its parameters ``md.MdParams``), rough surfaces only.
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

    CHECKS: ClassVar[dict] = {
        "N": checks.integer(lo=2, hi=MAX_N), "radius_small": checks.number(lo=1e-3, hi=1e3),
        "radius_large": checks.number(lo=1e-3, hi=1e3),
        "phi_start": checks.number(lo=0.0, hi=1.0, lo_open=True, hi_open=True),
        "dphi": checks.number(lo=0.0, hi=0.5, lo_open=True), "v_low": checks.number(lo=0.0, lo_open=True),
        "v_high": checks.number(lo=0.0, lo_open=True),
        "dphi_min": checks.number(lo=0.0, lo_open=True), "max_steps": checks.integer(lo=1),
        "rattler_threshold": checks.integer(lo=0), "stop_below_window": checks.boolean,
        "minimiser": checks.choice(*MINIMISERS)}

    def __post_init__(self):
        checks.validate(self)
        if self.radius_large < self.radius_small:
            checks.fail("radius_large", f">= radius_small ({self.radius_small})", self.radius_large)
        if self.v_high <= self.v_low:
            checks.fail("v_high", f"> v_low ({self.v_low})", self.v_high)

    def radii(self) -> np.ndarray:
        """Radii: N//2 small then N - N//2 large."""
        n_small = self.N // 2
        return np.r_[np.full(n_small, self.radius_small), np.full(self.N - n_small, self.radius_large)]

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True, eq=False)
class Packing:
    """The outcome of one jam.

    Attributes:
        status: "jammed" or "failed"; ``reason`` says why a jam failed.
        analysis: the measurements (None for a failed jam).
        fire_steps: FIRE steps of all its minimisations.
        lbfgs_evaluations: L-BFGS force evaluations of all its minimisations.
        md_steps: damped-MD steps of all its relaxations (minimiser "md", Coulomb model).
        md: the damped MD's parameters (used only with minimiser "md").
        warnings: caveats (such as a roughness amplitude beyond the model's
            perturbative range).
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
    fire_steps: int = 0
    lbfgs_evaluations: int = 0
    md_steps: int = 0
    steps: int = 0
    flips: int = 0
    wall_time: float = 0.0
    warnings: tuple = field(default_factory=tuple)
    md: MdParams = MdParams()

    @property
    def jammed(self) -> bool:
        return self.status == "jammed"

    # ------------------------------------------------------------ display (Jupyter)

    def __repr__(self) -> str:
        """One line: status, model and its parameters, N, seed, phi and z_J, n_m if jammed."""
        attrs = {k: v for k, v in self.surface.to_attrs().items() if k != "model"}
        model = " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                         for k, v in list(attrs.items())[:3])
        head = (f"Packing({self.status}, {self.surface.key} {model}, N={self.config.N}, "
                f"seed={self.seed}")
        if self.analysis is None:
            why = f", reason={self.reason!r}" if self.reason else ""
            return f"{head}, phi={self.config.phi:.4f}{why})"
        m = self.analysis.measurements
        return (f"{head}, phi_J={m.phi_J:.4f}, z_J={m.z_J:.3f}, n_m={m.n_m:.3f}, "
                f"rattlers={m.n_rattlers})")

    def draw(self, **options):
        """``draw.draw_packing(self, **options)``'s Figure (a ``draw.PackingFigure``, which
        Jupyter shows inline)."""
        from .draw import draw_packing

        return draw_packing(self, **options).figure

    def _repr_png_(self) -> bytes:
        """The picture Jupyter shows under the repr: ``draw()`` as PNG bytes."""
        return self.draw()._repr_png_()

    def summary(self) -> dict:
        """Flat JSON-ready record of parameters, status and measurements."""
        out = dict(status=self.status, reason=self.reason, seed=self.seed, N=self.params.N,
                   **self.surface.to_attrs(), max_f=self.surface.max_f,
                   minimiser=self.params.minimiser, fire_steps=self.fire_steps,
                   lbfgs_evaluations=self.lbfgs_evaluations, md_steps=self.md_steps,
                   steps=self.steps, flips=self.flips,
                   wall_time=self.wall_time, warnings=list(self.warnings))
        if self.analysis is not None:
            out.update(self.analysis.measurements.to_dict())
        return out


def roughness_warnings(surface: Surface) -> tuple:
    """The caveat of a perturbative model (``PERTURBATIVE``) beyond its range."""
    if surface.PERTURBATIVE and surface.max_f > ROUGHNESS_LIMIT:
        return (f"roughness amplitude max f = {surface.max_f:.3g} exceeds {ROUGHNESS_LIMIT}: "
                "the expansion around disks (mu/n << 1) is not reliable here",)
    return ()


def minimiser_warnings(surface: Surface, params: JamParams) -> tuple:
    """A caveat for L-BFGS beyond mu = 1, where its phi_J differs from FIRE's."""
    if params.minimiser == "lbfgs" and surface.max_slope > LBFGS_MU_LIMIT:
        return (f"minimiser 'lbfgs' at mu = {surface.max_slope:g} > {LBFGS_MU_LIMIT:g}: phi_J "
                "comes out higher than with FIRE, the paper's minimiser (docs/minimisers.md); "
                "z_J and n_m agree",)
    return ()


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux's MemAvailable), or None."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def check_kinds(surface, params, fire=FireParams(), lbfgs=LbfgsParams(), md=MdParams()) -> None:
    """A one-line TypeError naming the first argument of ``jam`` of the wrong kind: a
    surface that is no registered model (``models.MODELS``), parameters that are not the
    dataclass they belong to."""
    checks.kind("surface", surface, tuple(models.PLUGS),
                f"a model of roughjam.models, one of the models {', '.join(models.MODELS)}")
    checks.kind("params", params, JamParams, "a JamParams")
    checks.kind("fire", fire, FireParams, "a FireParams")
    checks.kind("lbfgs", lbfgs, LbfgsParams, "an LbfgsParams")
    checks.kind("md", md, MdParams, "an MdParams")


def check_jam(surface: Surface, params: JamParams, seed: int, fire: FireParams = FireParams(),
              memory: bool = True, md: MdParams = MdParams()) -> int:
    """Refuse, before any work, a jam that cannot run: ValueError naming the parameter
    (TypeError for an argument of the wrong kind, ``check_kinds``, or a seed that is no
    integer).

    The seed must be an integer in [0, 2^63 - 1]; the random start's box must exceed twice
    the interaction range (2 R_max (1 + max f) + skin) for the minimum-image convention;
    the state must fit in the memory available (about ``BYTES_PER_PARTICLE`` per disk).
    With minimiser "md", ``md``'s time step and damping must be within the integrator's
    stability range for the smallest disk (``MdParams.check_size``).
    Returns the seed as an int.  ``memory`` False leaves out the memory check (a sweep
    makes it once, for its largest N).
    """
    check_kinds(surface, params, fire, md=md)
    if isinstance(seed, bool) or not isinstance(seed, Integral):
        checks.fail_kind("seed", f"an integer in [0, {MAX_SEED}]", seed)
    seed = checks.integer(lo=0, hi=MAX_SEED)("seed", seed)
    allowed = surface.RELAXATIONS
    if params.minimiser not in allowed:
        checks.fail("minimiser", f"{' or '.join(map(repr, allowed))} for this model",
                    params.minimiser)
    surface.check_size(params.radius_small)             # the model's own stability limits
    if params.minimiser == "md":
        md.check_size(params.radius_small, md_stiffness(surface, params.radius_small))
    rad = params.radii()
    L = math.sqrt(math.pi * float(np.sum(rad**2)) / params.phi_start)
    reach = 2.0 * (2.0 * params.radius_large * (1.0 + surface.max_f)
                   + fire.skin * params.radius_small)
    if not L > reach:
        raise ValueError(f"N must be large enough for the box to exceed twice the interaction "
                         f"range: N = {params.N} gives a box of side {L:.3g} at phi_start = "
                         f"{params.phi_start:g}, the range needs more than {reach:.3g} "
                         f"(max f = {surface.max_f:.3g}); use more disks or a smoother surface")
    need, free = BYTES_PER_PARTICLE * params.N, available_memory() if memory else None
    if free is not None and need > free:
        raise ValueError(f"N must fit in memory: N = {params.N} needs about {need / 1e9:.1f} GB, "
                         f"{free / 1e9:.1f} GB are available")
    return seed


def random_start(params: JamParams, seed: int) -> Configuration:
    """Uniform random centres and angles in [0, 2 pi) at phi_start."""
    rng = np.random.default_rng(seed)
    rad = params.radii()
    L = math.sqrt(math.pi * np.sum(rad**2) / params.phi_start)
    return Configuration(rng.random((params.N, 2)) * L, rng.uniform(0, 2 * np.pi, params.N), rad, L)


def stage(result) -> str:
    """Which minimiser a result's status is from: FIRE, unless L-BFGS stopped alone (or
    damped MD relaxed it)."""
    if result.md_steps:
        return "damped MD"
    return "lbfgs" if result.lbfgs_evaluations and not result.fire_steps else "fire"


def engine(surface, config: Configuration, params: JamParams, fire: FireParams,
           lbfgs: LbfgsParams, md: MdParams = MdParams()):
    """(state, minimiser) of a jam: the model's (``models``): a System with
    ``params.minimiser`` for rough surfaces, the Coulomb model's damped MD."""
    return models.engine(surface, config, params, fire, lbfgs, md)


def analyse_packing(config: Configuration, surface, rattler_threshold: int) -> Analysis:
    """The model's analysis (``analysis.analyse`` for rough surfaces)."""
    return models.analyse(surface, config, rattler_threshold)


Progress = Callable[[dict], None]
Observer = Callable[[str, Configuration, dict], Any]


def jam(surface: Surface, params: JamParams = JamParams(), seed: int = 0,
        fire: FireParams = FireParams(), progress: Progress | None = None,
        lbfgs: LbfgsParams = LbfgsParams(), observer: Observer | None = None,
        md: MdParams = MdParams()) -> Packing:
    """Run the protocol once; deterministic for a given seed.

    With FIRE or L-BFGS and no observer the steps run compiled
    (``protocol_loop.compress_loop``),
    with the packing of the Python loop (``_python_step``) bit for bit; damped MD
    (minimiser "md") takes the Python steps, each relaxation compiled (``md.md_loop``).

    Args:
        surface: the surface model.
        params: the protocol; every minimisation uses ``params.minimiser``.
        fire: FIRE's parameters (with "lbfgs" too: the tolerance, the skin and the FIRE
            that L-BFGS hands over to).
        lbfgs: L-BFGS's parameters (used only with ``params.minimiser`` "lbfgs").
        md: damped MD's parameters (``md.MdParams``; used only with minimiser "md").
        progress: called with a dict (phi, energy_per_particle, dphi, flips, steps,
            iterations) after every step, or after a batch of steps (tens of ms) when the
            steps run compiled; ``iterations`` counts the force evaluations since the last call.
        observer: called as ``observer(event, config, info)``, for trajectories: at
            "start" (the relaxed random start), after every step's minimisation ("step"),
            at each flip of dphi after that step ("flip") and at the end ("end", with the
            status in info); info holds phi, energy_per_particle, step and flips.
    """
    checks.kind("lbfgs", lbfgs, LbfgsParams, "an LbfgsParams")
    seed = check_jam(surface, params, seed, fire, md=md)
    t0 = time.perf_counter()
    system, minimiser = engine(surface, random_start(params, seed), params, fire, lbfgs, md)
    res = minimiser.minimise(system, smooth_disks())
    work = [res.fire_steps, res.lbfgs_evaluations, res.md_steps]
    floor = params.v_low * params.N if params.stop_below_window else 0.0
    ps = ProtocolState(system.phi, params.dphi, system.L, 0.0, 0.0, START, RUNNING,
                       float(res.status), res.energy, res.max_residual, 0.0, 0.0)

    def notify(event, state, **extra):
        if observer is not None:
            observer(event, system.config, dict(phi=system.phi, energy_per_particle=state.energy /
                                                params.N, step=int(state.steps),
                                                flips=int(state.flips), **extra))

    def end(status, reason=""):
        notify("end", ps, status=status)
        config = system.config
        analysis = (analyse_packing(config, surface, params.rattler_threshold)
                    if status == "jammed" else None)
        if analysis is not None and analysis.measurements.n_rattlers == params.N:
            status, reason, analysis = "failed", (
                f"every particle is a rattler (fewer than rattler_threshold = "
                f"{params.rattler_threshold} contacts): no contact network at phi={ps.phi:.6f}"), None
        return Packing(config, surface, params, seed, status, reason, analysis, fire, lbfgs,
                       work[0], work[1], work[2], int(ps.steps), int(ps.flips),
                       time.perf_counter() - t0,
                       roughness_warnings(surface) + minimiser_warnings(surface, params), md)

    if not res.converged:
        return end("failed", f"relaxing the random start: {stage(res)} {res.message}")
    notify("start", ps)
    compiled = observer is None and isinstance(minimiser, (Fire, Lbfgs))
    done = 0.0
    while ps.event == RUNNING:
        steps = ps.steps
        if compiled:
            ps, last = compress(minimiser, system, surface, params, ps, floor)
        else:
            ps, res = _python_step(system, minimiser, surface, params, ps, floor, work, notify)
        if progress is not None and ps.steps > steps:
            progress(dict(phi=ps.phi, energy_per_particle=ps.energy / params.N, dphi=ps.dphi,
                          flips=int(ps.flips), steps=int(ps.steps),
                          iterations=int(ps.iterations - done)))
            done = ps.iterations
    if compiled:
        work[0] += int(ps.iterations - ps.evaluations)
        work[1] += int(ps.evaluations)
    return end(*_outcome(ps, system, params, last if compiled
                         else "fire" if res is None else stage(res)))


def _outcome(ps: ProtocolState, system: System, params: JamParams, minimiser: str) -> tuple:
    """(status, reason) of a jam that stopped on ``ps.event``."""
    phi, event = ps.phi, int(ps.event)
    if event == JAMMED:
        return ("jammed",)
    if event == MAX_STEPS:
        return "failed", f"step budget max_steps={params.max_steps} exhausted at phi={phi:.6f}"
    if event == SMALL_BOX:
        L = math.sqrt(math.pi * float(np.sum(system.radii**2)) / phi)
        return "failed", (f"box_length {float(L)!r} at phi={phi:.6f} is below "
                          f"{float(system.min_box_length)!r}, too small for N={params.N}")
    if event == DPHI_MIN:
        return "failed", f"|dphi| fell below dphi_min={params.dphi_min:g} at phi={phi:.12f}"
    return "failed", (f"{minimiser} {Status(int(ps.status)).message} at phi={phi:.10f} "
                      f"(max residual {ps.max_residual:.3g})")


def _python_step(system, minimiser, surface, params, ps, floor, work, notify):
    """One step of the protocol in Python, for any minimiser: ``compress_loop``'s step,
    with the observer told of it.  ``work`` gains the step's FIRE steps, L-BFGS
    evaluations and MD steps.  Returns (ProtocolState, the last MinimiseResult or None)."""
    if ps.steps >= params.max_steps:
        return ps._replace(event=MAX_STEPS), None
    phi = ps.phi + ps.dphi
    L = math.sqrt(math.pi * float(np.sum(system.radii**2)) / phi)
    if L <= system.min_box_length:
        return ps._replace(phi=phi, event=SMALL_BOX), None
    system.set_box(L)
    results = [minimiser.minimise(system, surface, floor=floor)]
    res = results[0]
    if res.converged and params.v_low < res.energy / params.N < params.v_high:
        res = minimiser.minimise(system, surface, confirm=True)  # on a fresh list, as evaluate() sees it
        results.append(res)
    for r in results:
        work[:] = [w + d for w, d in zip(work, (r.fire_steps, r.lbfgs_evaluations, r.md_steps))]
    ps = ps._replace(phi=phi, L=L, steps=ps.steps + 1, status=float(res.status), energy=res.energy,
                     max_residual=res.max_residual,
                     iterations=ps.iterations + sum(r.iterations for r in results),
                     evaluations=ps.evaluations + sum(r.lbfgs_evaluations for r in results))
    if not (res.converged or res.status == Status.BELOW_FLOOR):
        return ps._replace(event=NOT_CONVERGED), res
    notify("step", ps)
    e = res.energy / params.N
    if params.v_low < e < params.v_high:
        return ps._replace(event=JAMMED), res
    if (ps.dphi > 0 and e >= params.v_low) or (ps.dphi < 0 and e <= params.v_low):
        ps = ps._replace(dphi=-ps.dphi / 2, flips=ps.flips + 1)
        notify("flip", ps)
        if abs(ps.dphi) < params.dphi_min:
            return ps._replace(event=DPHI_MIN), res
    return ps, res
