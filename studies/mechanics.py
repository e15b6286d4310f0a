"""Mechanics against pressure: z - z_J, B, G and the density of states (docs/mechanics.md).

    python studies/mechanics.py run --surface frictionless --seeds 0:10 -o /tmp/mech/study
    python studies/mechanics.py run --surface mu1 --seeds 0:10 -o /tmp/mech/study
    python studies/mechanics.py run --surface frictionless --N 512 --seeds 0:4 -o /tmp/mech/study512
    python studies/mechanics.py plot -o /tmp/mech/study -o /tmp/mech/study512 --figures docs/figures

``run`` jams N = 128 packings (the paper's protocol) and compresses each to 9 log-spaced
pressures from 1e-6 to 1e-2 (``roughjam.pressure.compress``), writing one JSON file per
seed with every record and the full Hessian spectrum (rattlers excluded).  ``plot`` draws
docs/figures/mechanics_scaling.png (medians over seeds: near a rearrangement the non-affine
term makes a packing's G large and negative, which dominates a mean) and mechanics_dos.png, and
prints the exponents fitted to the medians.  States that are not converged minima
(``converged`` false: no moduli, no modes) are left out of the medians and the density of
states, and counted in the printed line.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from roughjam import TriangleSurface
from roughjam.pressure import Unjammed, compress
from roughjam.protocol import JamParams, jam

SURFACES = {"frictionless": dict(n=2, mu=0.0, eps=0.25),
            "mu0.1": dict(n=10000, mu=0.1, eps=0.01),
            "mu1": dict(n=10000, mu=1.0, eps=0.01)}
LABELS = {"frictionless": "frictionless", "mu0.1": r"$n=10^4, \epsilon=0.01, \mu=0.1$",
          "mu1": r"$n=10^4, \epsilon=0.01, \mu=1$"}
PRESSURES = np.geomspace(1e-6, 1e-2, 9)
BOTTOM = {"z": 3e-3, "B": 0.1, "G": 1e-4}     # where a median <= 0 is marked, per panel


def run_one(name, seed, N, out: Path):
    path = out / f"{name}_s{seed}.json"
    if path.exists():
        return
    surface = TriangleSurface(**SURFACES[name])
    t = time.perf_counter()
    packing = jam(surface, JamParams(N=N), seed=seed)
    result = dict(surface=name, seed=seed, N=N, status=packing.status, states=[])
    if packing.jammed:
        m = packing.analysis.measurements
        result.update(phi_J=m.phi_J, z_J=m.z_J, n_m_J=m.n_m, p_J=m.pressure)
        try:
            for st in compress(packing, PRESSURES):
                result["states"].append(st.record() | {"eigenvalues": st.eigenvalues.tolist()})
        except Unjammed as e:
            result["stopped"] = str(e)
    result["wall_time"] = time.perf_counter() - t
    path.write_text(json.dumps(result))
    print(name, seed, packing.status, len(result["states"]), f"{result['wall_time']:.1f} s",
          flush=True)


def load(folders):
    """Complete runs, keyed by (surface, N)."""
    runs = {}
    for out in folders:
        for f in sorted(out.glob("*_s*.json")):
            r = json.loads(f.read_text())
            if r["status"] == "jammed" and len(r["states"]) == len(PRESSURES):
                runs.setdefault((r["surface"], r["N"]), []).append(r)
    return dict(sorted(runs.items()))


def exponent(p, y, lo=0.0):
    """Least-squares slope of log y against log p over p >= lo (y > 0 only)."""
    good = (y > 0) & (p >= lo)
    return np.polyfit(np.log(p[good]), np.log(y[good]), 1)[0]


def median_error(y):
    """Standard error of the median over seeds (axis 0), 0.93 IQR / sqrt(n) (normal data)."""
    q1, q3 = np.nanpercentile(y, [25, 75], axis=0)
    return 0.93 * (q3 - q1) / np.sqrt(np.sum(np.isfinite(y), axis=0))


def table(runs, key):
    """(seeds, pressures) of ``key``; NaN where the state is not a converged minimum
    (the pressure itself is kept, as the abscissa)."""
    return np.array([[s[key] if s["converged"] or key == "pressure" else np.nan
                      for s in r["states"]] for r in runs], dtype=float)


def plot(folders, figures: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    runs = load(folders)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.8))
    for (name, N), rs in runs.items():
        p = table(rs, "pressure").mean(axis=0)
        dz = (table(rs, "z") - np.array([r["z_J"] for r in rs])[:, None])
        B, G = table(rs, "B"), table(rs, "G")
        lab = f"{LABELS[name]}, N = {N} ({len(rs)} seeds)"
        for ax, y, bottom in zip(axes, (dz, B, G), BOTTOM.values()):
            m, err = np.nanmedian(y, axis=0), median_error(y)
            up = m > 0                  # log axes: the lower bar stops short of 0
            bars = [np.where(up, np.minimum(err, 0.9 * m), 0.0), np.where(up, err, 0.0)]
            line = ax.errorbar(np.where(up, p, np.nan), m, yerr=bars,
                               marker="o", ms=4, capsize=2, label=lab)
            low = m <= 0                # log axes: a median <= 0 marked at the bottom
            if low.any():
                ax.plot(p[low], np.full(low.sum(), bottom), "v",
                        ms=7, mfc="none", color=line[0].get_color())
        Gm, dzm = np.nanmedian(G, axis=0), np.nanmedian(dz, axis=0)
        Bm = np.nanmedian(B, axis=0)
        print(f"{name}, N = {N}: {len(rs)} seeds; d log G / d log p = {exponent(p, Gm):.3f} "
              f"(p = 1e-6..1e-2), {exponent(p, Gm, 0.99e-4):.3f} (p = 1e-4..1e-2); "
              f"d log dz / d log p = {exponent(p, dzm, 0.99e-5):.3f} (p = 1e-5..1e-2); "
              f"G/B = {Gm[0] / Bm[0]:.4f} at p = 1e-6, "
              f"{Gm[-1] / Bm[-1]:.4f} at p = 1e-2; B = {Bm[0]:.3f} "
              f".. {Bm[-1]:.3f}; negative G in {np.mean(G[np.isfinite(G)] < 0):.2f} of the "
              f"converged states ({np.mean(G[:, :3][np.isfinite(G[:, :3])] < 0):.2f} at "
              f"p <= 1e-5); {int(np.sum(~np.isfinite(G)))} of {G.size} states not converged")
    pp = np.geomspace(1e-6, 1e-2)
    axes[0].plot(pp, 3 * pp**0.5, "k--", lw=1, label=r"$\propto p^{1/2}$")
    axes[2].plot(pp, 0.7 * pp**0.5, "k--", lw=1, label=r"$\propto p^{1/2}$")
    axes[2].plot([], [], "v", mfc="none", color="0.3", ms=7,
                 label=r"median $\leq 0$ (z = z$_J$; G: packings unstable to shear)")
    for ax, lab, bottom in zip(axes, (r"$z - z_J$", "bulk modulus $B$", "shear modulus $G$"),
                               BOTTOM.values()):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(bottom=0.7 * bottom)
        ax.set_xlabel("pressure $p$")
        ax.set_ylabel(lab)
    handles, labels = axes[2].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("disks compressed from jamming (median over seeds and its standard error)")
    fig.tight_layout(rect=(0, 0.13, 1, 1))
    fig.savefig(figures / "mechanics_scaling.png", dpi=130)
    dos(runs, figures, plt)


def dos(runs, figures: Path, plt):
    """D(omega) (normalised) on logarithmic bins at three pressures, omega = sqrt(lambda)
    (unit masses; the arc lengths s_i have unit mass too), zero modes left out."""
    fig, axes = plt.subplots(1, len(runs), figsize=(4.3 * len(runs), 3.6), squeeze=False)
    bins = np.geomspace(1e-3, 1e3, 49)
    for ax, ((name, N), rs) in zip(axes[0], runs.items()):
        for k in (0, 4, 8):
            parts = [np.sqrt(np.asarray(r["states"][k]["eigenvalues"])
                             [r["states"][k]["n_zero_modes"]:].clip(0))
                     for r in rs if r["states"][k]["converged"]]
            if not parts:               # no converged minimum at this pressure: no modes
                ax.plot([], [], label=f"p = {PRESSURES[k]:.0e}: none converged")
                continue
            w = np.concatenate(parts)
            hist, edges = np.histogram(w, bins=bins)
            ax.plot(np.sqrt(edges[1:] * edges[:-1]), hist / (len(w) * np.diff(edges)),
                    drawstyle="steps-mid", label=f"p = {PRESSURES[k]:.0e}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"$\omega = \sqrt{\lambda}$")
        ax.set_ylabel(r"$D(\omega)$")
        ax.set_title(f"{LABELS[name]}, N = {N} ({len(rs)} seeds)", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figures / "mechanics_dos.png", dpi=130)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["run", "plot"])
    ap.add_argument("--surface", choices=list(SURFACES), action="append")
    ap.add_argument("--seeds", default="0:10")
    ap.add_argument("--N", type=int, default=128)
    ap.add_argument("-o", "--out", type=Path, required=True, action="append",
                    help="results folder (plot: may be repeated)")
    ap.add_argument("--figures", type=Path, default=Path("docs/figures"))
    a = ap.parse_args()
    if a.what == "run":
        a.out = a.out[0]
        a.out.mkdir(parents=True, exist_ok=True)
        lo, hi = (int(x) for x in a.seeds.split(":"))
        for seed in range(lo, hi):
            for name in a.surface or list(SURFACES):
                run_one(name, seed, a.N, a.out)
    else:
        plot(a.out, a.figures)


if __name__ == "__main__":
    main()
