"""Packings at controlled pressure: compress a jammed packing to target virial pressures.

From a jammed packing the box is shrunk (centres moved affinely, angles kept) and V is
minimised to the engine's tolerance; the packing fraction of each target p is found by the
secant method on p(phi) (the first step from the slope dp/dphi = B / phi, B the bulk modulus
of the packing), to a relative tolerance ``rtol`` in p.  At each target the record holds
phi, p, z, n_m, the moduli and the lowest vibrational eigenvalues, or, for a state that is
not a converged minimum at its target, ``converged`` false and no moduli and no modes.  A
negative modulus of a converged state is a real instability of a packing made at fixed box
shape (Dagois-Bohy et al., PRL 109, 095703 (2012)); ``unstable`` names those moduli.

FIRE's time step is set for the stiffest contact at the overlaps of the state being
minimised (``Compressor.relax_at``): at mu > 0 a contact on a rounded corner of the
profile has the rolling stiffness |h| f''/R, which grows with the pressure.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .analysis import Analysis, analyse
from .mechanics import Moduli, moduli_of, modes
from .fire import Fire, FireParams
from .model import Configuration, contacts
from .surfaces import Surface
from .system import System


@dataclass(frozen=True)
class PressureParams:
    """rtol -- relative tolerance of p (0, 0.5); max_steps -- secant steps per target (>= 1);
    n_modes -- lowest non-zero eigenvalues recorded (>= 0); growth -- largest factor by
    which p rises between two minimisations (> 1)."""

    rtol: float = 2e-3
    max_steps: int = 40
    n_modes: int = 10
    growth: float = 2.0

    def __post_init__(self):
        for k in ("rtol", "growth"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f"{k} must be a number (got {v!r})")
        for k in ("max_steps", "n_modes"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, int):
                raise ValueError(f"{k} must be an integer (got {v!r})")
        if not 0 < self.rtol < 0.5:
            raise ValueError(f"rtol must be in (0, 0.5) (got {self.rtol!r})")
        if self.max_steps < 1:
            raise ValueError(f"max_steps must be >= 1 (got {self.max_steps!r})")
        if not self.growth > 1:
            raise ValueError(f"growth must be > 1 (got {self.growth!r})")
        if self.n_modes < 0:
            raise ValueError(f"n_modes must be >= 0 (got {self.n_modes!r})")


MAX_TARGETS = 1000         # target pressures of one series
MAX_PRESSURE = 1.0         # k_n = 1: overlaps of the order of the radii, beyond the model
MODULI = {"B": "bulk", "G_simple": "shear_simple", "G_pure": "shear_pure", "G": "shear"}


@dataclass(frozen=True, eq=False)
class PressureState:
    """One packing at a target pressure: its configuration, analysis, moduli and the
    eigenvalues of its Hessian without rattlers (``mechanics.modes``, ascending: all of
    them up to ``mechanics.DENSE_LIMIT`` coordinates, the lowest ones above).

    A state that is not a converged minimum at the target (``converged`` False) has no
    moduli (None), no eigenvalues and ``n_zero_modes`` None: they would describe a point
    that is not a minimum."""

    target: float
    config: Configuration
    analysis: Analysis
    moduli: Moduli | None
    eigenvalues: np.ndarray
    n_zero_modes: int | None
    converged: bool
    n_modes: int = 10

    @property
    def lowest_modes(self) -> np.ndarray:
        """The ``n_modes`` lowest eigenvalues after the zero modes (none if not converged)."""
        if self.n_zero_modes is None:
            return self.eigenvalues[:0]
        return self.eigenvalues[self.n_zero_modes:self.n_zero_modes + self.n_modes]

    @property
    def unstable(self) -> str:
        """The moduli (record names, space-separated) that are negative: an instability of
        the packing at fixed box shape (module docstring); empty if none or not converged."""
        if self.moduli is None:
            return ""
        return " ".join(k for k, f in MODULI.items() if getattr(self.moduli, f) < 0)

    def record(self) -> dict:
        m, mo = self.analysis.measurements, self.moduli
        moduli = {k: (None if mo is None else getattr(mo, f)) for k, f in MODULI.items()}
        return dict(target_pressure=self.target, pressure=m.pressure, phi=self.config.phi,
                    z=m.z_J, n_m=m.n_m, n_rattlers=m.n_rattlers, n_contacts=m.n_contacts,
                    **moduli, n_zero_modes=self.n_zero_modes, converged=self.converged,
                    max_residual=m.max_residual, unstable=self.unstable,
                    lowest_modes=[float(w) for w in self.lowest_modes])


class Compressor:
    """A packing under compression: ``relax_at(phi)`` is the one call into the engine's
    minimiser (a ``System`` minimised by ``Fire``)."""

    def __init__(self, config: Configuration, surface: Surface, fire: FireParams = FireParams()):
        self.surface = surface
        self.system = System(config, surface, fire.skin)
        self.params = fire
        self.area = float(np.pi * np.sum(config.radii**2))

    def relax_at(self, phi: float) -> tuple[Configuration, bool]:
        """Box of packing fraction phi, minimised; returns (config, converged).

        FIRE's time step is that of ``FireParams.h_ref`` = max(h_ref, largest |h| after the
        box is shrunk): the stiffness of a contact on a rounded corner, |h| f''/R, at the
        overlaps of this minimisation (with the fixed h_ref = 4e-5 of the jams, FIRE
        oscillated on such contacts above p ~ 1e-4 and stopped at its step cap)."""
        self.system.set_box(math.sqrt(self.area / phi))
        fire = self.params
        if not self.surface.smooth:
            h = contacts(self.system.config, self.surface).h
            if len(h):
                fire = dataclasses.replace(fire, h_ref=max(fire.h_ref, float(-h.min())))
        converged = Fire(fire).minimise(self.system, self.surface).converged
        return self.system.config, converged


def _state(target, config, surface, converged, params, threshold) -> PressureState:
    """The state's record: moduli and modes only for a converged minimum; above
    DENSE_LIMIT coordinates the lowest n_modes + 10 modes (more if the zero modes take
    them)."""
    analysis = analyse(config, surface, threshold)
    if not converged:
        return PressureState(target, config, analysis, None, np.zeros(0), None, False,
                             params.n_modes)
    mo = moduli_of(config, surface, analysis)
    k = params.n_modes + 10
    while True:
        md = modes(config, surface, analysis, k)
        if md.n_zero + params.n_modes <= len(md.eigenvalues) or k >= len(md.coords) - 1:
            break
        k = min(2 * k, len(md.coords) - 1)
    return PressureState(target, config, analysis, mo, md.eigenvalues, md.n_zero, converged,
                         params.n_modes)


class Unjammed(RuntimeError):
    """The packing lost its contacts and did not regain them (``_secant``)."""


def _secant(comp, target, rtol, phi_a, p_a, slope, params, threshold):
    """Packing fraction with |p / target - 1| < rtol by secant steps on p(phi).

    A minimisation may end in a rearrangement (p falls) or even unjammed (p = 0, or every
    particle a rattler).  After a step down in phi (an overshoot corrected) the next try is
    halfway back to the last jammed phi (bisection); otherwise phi grows by 1e-5, 1.5e-5, ...
    until p > 0 again.  The secant then goes on from the unjammed point (p = 0); a secant
    slope is kept above a tenth of the last one.  Returns (phi, p, slope, config, converged)."""
    def step(phi, p):       # secant step, at most 1 % of phi
        return phi + min((target - p) / slope, 0.01 * phi)

    phi_j = phi_a           # the last jammed packing fraction
    phi_b = step(phi_a, p_a)
    dphi, steps = 1e-5, 0
    for _ in range(4 * params.max_steps):
        config, converged = comp.relax_at(phi_b)
        analysis = analyse(config, comp.surface, threshold)
        p_b = analysis.measurements.pressure
        if p_b <= 0.0 or analysis.rattler.all():
            if dphi > 0.2:
                break
            if phi_j > phi_b:
                phi_a, p_a, phi_b = phi_b, 0.0, 0.5 * (phi_b + phi_j)
            else:
                phi_a, p_a, phi_b, dphi = phi_b, 0.0, phi_b * (1 + dphi), 1.5 * dphi
            continue
        phi_j, dphi, steps = phi_b, 1e-5, steps + 1
        if abs(p_b / target - 1) < rtol:
            return phi_b, p_b, slope, config, converged
        if steps >= params.max_steps:
            return phi_b, p_b, slope, config, False
        if phi_b != phi_a and p_b > p_a:
            slope = max((p_b - p_a) / (phi_b - phi_a), 0.1 * slope)
        phi_a, p_a = phi_b, p_b
        phi_b = step(phi_a, p_a)
    raise Unjammed(f"the packing unjammed near phi = {phi_b:.6f} and did not re-jam")


def compress(packing, pressures, params: PressureParams = PressureParams(), progress=None):
    """PressureStates of ``packing`` (jammed) at the increasing ``pressures``.

    p is raised by at most a factor ``params.growth`` per intermediate minimisation (rough
    packings unjam when overlaps jump past the asperity height max f).  Raises ValueError
    for a failed packing, a target not above the packing's own pressure or targets not
    strictly increasing, and Unjammed (``_secant``).
    """
    if packing.analysis is None:
        raise ValueError("packing must be jammed (got a failed packing)")
    pressures = [float(p) for p in pressures]
    p_a = packing.analysis.measurements.pressure
    if pressures[0] <= p_a:
        raise ValueError(f"pressures must exceed the packing's own p = {p_a:.3e} "
                         f"(got {pressures[0]:.3e})")
    if any(b <= a for a, b in zip(pressures, pressures[1:])):
        raise ValueError("pressures must be strictly increasing")
    surface, threshold = packing.surface, packing.params.rattler_threshold
    comp = Compressor(packing.config, surface)
    phi_a = packing.config.phi
    slope = moduli_of(packing.config, surface, packing.analysis).bulk / phi_a
    out = []
    for target in pressures:
        for _ in range(10 * params.max_steps):
            sub = min(target, p_a * params.growth)
            rtol = params.rtol if sub == target else 0.5 * (params.growth - 1)
            phi_a, p_a, slope, config, converged = _secant(comp, sub, rtol, phi_a, p_a, slope,
                                                           params, threshold)
            if sub == target:
                break
        out.append(_state(target, config, surface, converged, params, threshold))
        if progress:
            progress(out[-1])
    return out


def pressure_targets(spec) -> np.ndarray:
    """Target pressures from 'LO:HI:K' (K >= 2 values log-spaced from LO to HI), one number,
    or a list of numbers; raises ValueError unless they are finite, > 0, increasing, at most
    ``MAX_PRESSURE`` (with k_n = 1 the overlaps are then of the order of the radii) and at
    most ``MAX_TARGETS`` of them."""
    try:
        if isinstance(spec, str):
            parts = [float(x) for x in spec.split(":")]
            if len(parts) == 3 and parts[2] == int(parts[2]) and parts[2] > MAX_TARGETS:
                raise OverflowError
            if len(parts) == 3 and parts[2] == int(parts[2]) and parts[2] >= 2:
                values = np.geomspace(parts[0], parts[1], int(parts[2]))
            elif len(parts) == 1:
                values = np.array(parts)
            else:
                raise ValueError
        else:
            items = spec if isinstance(spec, (list, tuple)) else [spec]
            if not items or any(isinstance(x, bool) or not isinstance(x, (int, float))
                                for x in items):
                raise ValueError
            if len(items) > MAX_TARGETS:
                raise OverflowError
            values = np.array(items, dtype=float)
    except OverflowError:
        raise ValueError(f"p must give at most {MAX_TARGETS} pressures (got {spec!r})"[:200]) \
            from None
    except ValueError:
        raise ValueError(f"p must be 'LO:HI:K' with K >= 2, a number or a list of numbers "
                         f"(got {spec!r})") from None
    if not (np.all(np.isfinite(values)) and np.all(values > 0)) or np.any(np.diff(values) <= 0):
        raise ValueError(f"p must give increasing pressures > 0 (got {spec!r})")
    if values[-1] > MAX_PRESSURE:
        raise ValueError(f"p must be at most {MAX_PRESSURE:g}: overlaps of the order of the radii "
                         f"are beyond the harmonic contact model (got {values[-1]:g})")
    return values


def series(packing, pressures, params: PressureParams = PressureParams()) -> dict:
    """The pressure series of one packing as a JSON-ready dict: phi_J, p_J, the records
    (``PressureState.record``) of the targets reached, and ``stopped``, the reason the
    series ended early (a failed packing, the packing unjamming, targets not above its
    own pressure), or None.  Targets at or below the packing's own pressure are left out."""
    out = dict(seed=packing.seed, phi_J=packing.config.phi, p_J=None, states=[], stopped=None)
    if packing.analysis is None:
        return out | dict(stopped=f"the packing is {packing.status}")
    own = packing.analysis.measurements.pressure
    above = [float(p) for p in pressures if p > own]
    out["p_J"] = own
    if not above:
        return out | dict(stopped=f"no target above the packing's own p = {own:.3e}")
    try:
        compress(packing, above, params, lambda st: out["states"].append(st.record()))
    except Unjammed as e:
        out["stopped"] = str(e)
    return out


def restate(target: float, packing, params: PressureParams = PressureParams()) -> PressureState:
    """The PressureState of a state written before (``as_packing``), for a series that goes
    on: a converged minimum if its residual is below FIRE's tolerance."""
    converged = packing.analysis.measurements.max_residual < FireParams().tol
    return _state(target, packing.config, packing.surface, converged, params,
                  packing.params.rattler_threshold)


def as_packing(packing, state: PressureState):
    """The packing (same surface and parameters) at the state's configuration."""
    return dataclasses.replace(packing, config=state.config, analysis=state.analysis)
