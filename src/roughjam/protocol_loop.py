"""The paper's protocol with FIRE or L-BFGS, compiled: many compression steps in one call.

``protocol.jam`` takes its steps in Python around any minimiser.  With FIRE (the
default) or L-BFGS and no observer it hands them to ``compress_loop`` instead, which
takes the same decisions on the same floats, so that the packing is the same bit for
bit (tests/test_protocol.py compares the two paths): one step is

    phi -> phi + dphi, L = sqrt(pi sum_i R_i^2 / phi), x -> (L / L_old) x,
    with L-BFGS, ``lbfgs.lbfgs_loop`` with the floor v_low N (0 if not
    ``stop_below_window``), done if it stops below the floor or at a non-finite value
    (``lbfgs.Lbfgs.minimise``);
    FIRE from rest (``fire.fire_loop``) with the same floor, confirmed on a fresh pair
    list for rough surfaces (``fire.Fire.minimise``); a converged minimum with
    v_low < V/N < v_high is minimised once more, without floor and confirmed,

then the bisection: jammed if v_low < V/N < v_high, dphi -> -dphi/2 on V/N >= v_low
while compressing or V/N <= v_low while decompressing.  Python is left only for what
it must do: at the end of the jam, to enlarge a full pair list, and after a batch of
about ``BATCH`` particle-steps, to show progress.  Most minimisations far below
jamming take a handful of FIRE steps, so a call per minimisation, with its argument
conversions, would cost as much as the minimisation itself.
"""
from __future__ import annotations

import math
from collections import namedtuple

import numba as nb
import numpy as np

from .fire import Fire, FireState, fire_loop
from .lbfgs import Lbfgs, LbfgsState, lbfgs_loop
from .neighbours import build_pairs
from .result import BELOW_FLOOR, CONVERGED, LIST_FULL, NOT_FINITE
from .surfaces import n_coordinates

ProtocolState = namedtuple("ProtocolState", "phi dphi L steps flips phase event status "
                                            "energy max_residual iterations evaluations")
ProtocolState.__doc__ = """Where the compiled protocol is (all float64): phi, dphi and the box side
L, the steps and flips so far, the ``phase`` of the current step, the ``event`` that
ended the last call, the last minimisation's status, energy and max residual, the
iterations (FIRE steps and L-BFGS evaluations) of the protocol so far, and of those
the L-BFGS evaluations."""
LbfgsRun = namedtuple("LbfgsRun", "work c c_confirm")
LbfgsRun.__doc__ = """L-BFGS in the compiled steps: its ``lbfgs.LbfgsWork`` and its
``lbfgs.LbfgsConstants`` with the floor and without."""
ProtocolConstants = namedtuple("ProtocolConstants", "N rad2 v_low v_high dphi_min max_steps "
                                                    "min_box_length dt_start alpha_start batch")
ProtocolConstants.__doc__ = """The protocol's constants (float64): N, sum_i R_i^2, the window,
dphi_min, max_steps, the smallest box side, FIRE's first dt and alpha, and the FIRE
iterations after which a call returns (``BATCH`` / N)."""

BATCH = 4_000_000          # particle-steps between returns to Python (tens of ms)

# phases of a step: before its box change, in its minimisation (FIRE), in the confirmation
# (FIRE), and the L-BFGS parts of those two
START, MAIN, CONFIRM, LBFGS_MAIN, LBFGS_CONFIRM = 0.0, 1.0, 2.0, 3.0, 4.0
# events: why the call returned
RUNNING, JAMMED, MAX_STEPS, SMALL_BOX, NOT_CONVERGED, DPHI_MIN, REBUILD = range(7)


@nb.njit(cache=True)
def _fresh(pos, ref, scale):
    """True if the pair list was built at exactly these positions (``System.fresh``)."""
    if scale != 1.0:
        return False
    for i in range(pos.shape[0]):
        if pos[i, 0] != ref[i, 0] or pos[i, 1] != ref[i, 1]:
            return False
    return True


@nb.njit(cache=True, inline="always")
def _at_rest(vel, npairs, scale, k):
    """FIRE's state at the start of a minimisation, with the pair list's count and scale."""
    vel[:, :] = 0.0
    return FireState(k.dt_start, k.alpha_start, 0.0, 0.0, npairs, 0.0, 0.0, scale)


@nb.njit(cache=True)
def compress_loop(pos, u, arc, rad, inv_rad, params, nbr, vel, force, fs, c, c_confirm, par,
                  lb, ls, ps, k):
    """Protocol steps from ``ps`` (``ProtocolState``) until an event, or a batch of
    ``k.batch`` iterations has been run (RUNNING, at the end of a step).

    ``fs`` (``fire.FireState``) is the FIRE minimisation in progress, ``c`` FIRE's
    constants with the floor and ``c_confirm`` without; ``u`` and ``arc`` None for
    frictionless disks, as in ``fire.fire_loop``, ``par`` its parallel buffers or None.
    ``lb`` (``LbfgsRun``) runs L-BFGS before FIRE in every minimisation (None: FIRE
    alone), ``ls`` (``lbfgs.LbfgsState``) is the L-BFGS minimisation in progress.  On
    REBUILD the pair list is full: the caller enlarges and rebuilds it and calls again,
    which resumes the step where it stopped.  Returns (ProtocolState, FireState,
    LbfgsState).
    """
    phi, dphi, L, steps, flips, phase = ps.phi, ps.dphi, ps.L, ps.steps, ps.flips, ps.phase
    status, energy, residual, work = int(ps.status), ps.energy, ps.max_residual, ps.iterations
    evaluations = ps.evaluations
    end = work + k.batch
    event = RUNNING
    while True:
        if phase == START:
            if steps >= k.max_steps:
                event = MAX_STEPS
                break
            phi += dphi
            L_new = math.sqrt(math.pi * k.rad2 / phi)
            if L_new <= k.min_box_length:
                event = SMALL_BOX
                break
            lam = L_new / L
            for i in range(pos.shape[0]):
                pos[i, 0] *= lam
                pos[i, 1] *= lam
            L = L_new
            fs = _at_rest(vel, fs.npairs, fs.scale * lam, k)
            phase = MAIN
            if lb is not None:
                ls = LbfgsState(0.0, fs.npairs, 0.0, 0.0, fs.scale)
                phase = LBFGS_MAIN
        if lb is not None:                  # (pruned at compile time for FIRE alone)
            if phase == LBFGS_MAIN or phase == LBFGS_CONFIRM:
                status, ls = lbfgs_loop(pos, u, arc, rad, inv_rad, L, params, nbr, force,
                                        lb.work, ls, lb.c if phase == LBFGS_MAIN else lb.c_confirm)
                if status == LIST_FULL:
                    event = REBUILD
                    break
                work += ls.evaluations
                evaluations += ls.evaluations
                fs = _at_rest(vel, ls.npairs, ls.scale, k)
                phase = MAIN if phase == LBFGS_MAIN else CONFIRM
                if status == BELOW_FLOOR or status == NOT_FINITE:     # L-BFGS alone
                    energy, residual = ls.energy, ls.max_residual
                    phase = START
        if phase == MAIN or phase == CONFIRM:
            status, fs = fire_loop(pos, u, arc, rad, inv_rad, L, params, nbr, vel, force, fs,
                                   c if phase == MAIN else c_confirm, par)
            if status == LIST_FULL:
                event = REBUILD
                break
            confirm = u is not None or phase == CONFIRM
            if status == CONVERGED and confirm and not _fresh(pos, nbr.ref, fs.scale):
                count = build_pairs(pos, rad, L, nbr.reach, nbr.skin, nbr.pairs, nbr.table,
                                    nbr.ref, nbr.rank, nbr.angles)
                fs = FireState(fs.dt, fs.alpha, fs.n_pos, fs.iterations, float(count), fs.energy,
                               fs.max_residual, 1.0)
                if count > nbr.pairs.shape[0]:
                    event = REBUILD
                    break
                continue
            work += fs.iterations
            energy, residual = fs.energy, fs.max_residual
            if phase == MAIN and status == CONVERGED and k.v_low < energy / k.N < k.v_high:
                phase = CONFIRM
                fs = _at_rest(vel, fs.npairs, fs.scale, k)
                if lb is not None:
                    ls = LbfgsState(0.0, fs.npairs, 0.0, 0.0, fs.scale)
                    phase = LBFGS_CONFIRM
                continue
        steps += 1
        phase = START
        if not (status == CONVERGED or status == BELOW_FLOOR):
            event = NOT_CONVERGED
            break
        e = energy / k.N
        if k.v_low < e < k.v_high:
            event = JAMMED
            break
        if (dphi > 0 and e >= k.v_low) or (dphi < 0 and e <= k.v_low):
            dphi = -dphi / 2
            flips += 1
            if abs(dphi) < k.dphi_min:
                event = DPHI_MIN
                break
        if work >= end:
            break
    return ProtocolState(phi, dphi, L, steps, flips, phase, float(event), float(status), energy,
                         residual, work, evaluations), fs, ls


def compress(minimiser: Fire | Lbfgs, system, surface, params, ps: ProtocolState,
             floor: float) -> tuple[ProtocolState, str]:
    """Run ``compress_loop`` on ``system`` (a ``System``) from ``ps`` until its next event
    (RUNNING after a batch); the pair list is enlarged and the call resumed whenever it
    is full (``System.run``).  ``params`` is the ``JamParams``, ``floor`` the floor of
    the minimisations (v_low N, or 0).  Returns the new state and the minimiser whose
    status the last minimisation ended with ("lbfgs" if L-BFGS stopped without FIRE
    taking a step, as ``protocol.stage`` names it; else "fire")."""
    lbfgs = minimiser if isinstance(minimiser, Lbfgs) else None
    fire = minimiser.fire if lbfgs is not None else minimiser
    system.prepare(surface)
    c, c_confirm = fire.constants(surface, system, floor), fire.constants(surface, system, 0.0)
    k = ProtocolConstants(float(params.N), float(np.sum(system.radii**2)), params.v_low,
                          params.v_high, params.dphi_min, float(params.max_steps),
                          system.min_box_length, min(fire.params.dt_start, c.dt_max),
                          fire.params.alpha_start, float(max(1, BATCH // params.N)))
    rough = not surface.smooth
    u, arc = (system.u, system.arc) if rough else (None, None)
    fs = FireState(k.dt_start, k.alpha_start, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    ls = LbfgsState(0.0, 0.0, 0.0, 0.0, 1.0)
    lb = None if lbfgs is None else LbfgsRun(lbfgs.work(system.N, n_coordinates(surface)),
                                             lbfgs.constants(system, floor),
                                             lbfgs.constants(system, 0.0))

    def loop():
        nonlocal ps, fs, ls
        count, scale = float(system.plist.count), system.plist.scale
        fs, ls = fs._replace(npairs=count, scale=scale), ls._replace(npairs=count, scale=scale)
        ps, fs, ls = compress_loop(system.pos, u, arc, system.radii, system.inv_rad,
                                   surface.params, system.neighbours(), system.vel,
                                   system.force, fs, c, c_confirm, fire.blocks(system), lb, ls,
                                   ps._replace(event=RUNNING), k)
        system.L = ps.L
        last = ls if ps.phase in (LBFGS_MAIN, LBFGS_CONFIRM) else fs    # the running minimiser
        return (LIST_FULL if ps.event == REBUILD else int(ps.status)), int(last.npairs), last.scale

    system.run(loop)
    alone = lbfgs is not None and ls.evaluations > 0 and fs.iterations == 0
    return ps, "lbfgs" if alone else "fire"
