"""The systematics of the Coulomb baseline: each variant (damping b = b_r, Cundall's local
damping, k_t / k_n) against the default (b = 0.05, no local damping, k_t = 1), per mu.

    python studies/coulomb_systematics.py results/coulomb results/coulomb-damping results/coulomb-options

Prints one markdown row per (variant, mu): jammed / failed seeds, phi_J, z_J and n_m (mean
+- standard error) and their shift from the default in combined standard errors, then the
spread of phi_J over the viscous dampings as a systematic uncertainty, then the paired
comparison: per (variant, mu), the mean +- standard error of the differences from the
default on the seeds that jammed in both, with the median MD steps per jam.
"""
import sys

import numpy as np
import pandas as pd

OPTIONS = ("damping", "damping_rot", "local_damping", "k_t")
QUANTITIES = ("phi_J", "z_J", "n_m")


def variants(stores) -> pd.DataFrame:
    """The aggregates of the stores' Coulomb points, one row per (options, mu)."""
    frames = [pd.read_csv(f"{s}/aggregate.csv") for s in stores]
    agg = pd.concat(frames, ignore_index=True)
    return agg[agg.profile == "coulomb"].drop_duplicates(subset=[*OPTIONS, "mu"])


def label(row) -> str:
    return (f"b = {row.damping:g}" + (f", alpha = {row.local_damping:g}" if row.local_damping else "")
            + (f", k_t = {row.k_t:.3g}" if row.k_t != 1 else ""))


def paired(stores) -> None:
    """The per-seed differences of each variant from the default (``results.csv`` rows)."""
    rows = pd.concat([pd.read_csv(f"{s}/results.csv") for s in stores], ignore_index=True)
    rows = rows[rows.profile == "coulomb"].drop_duplicates(subset=[*OPTIONS, "mu", "seed"])
    rows = rows.assign(variant=[label(r) for r in rows.itertuples()])
    default = rows[rows.variant == "b = 0.05"].set_index(["mu", "seed"])
    print("| variant | mu | jammed / run | " + " | ".join(f"d {q}" for q in QUANTITIES)
          + " | MD steps per jam (median) |")
    print("|---" * (4 + len(QUANTITIES)) + "|")
    for (variant, mu), g in rows[rows.variant != "b = 0.05"].groupby(["variant", "mu"]):
        ok = g[g.status == "jammed"].set_index(["mu", "seed"])
        both = ok.join(default[default.status == "jammed"].add_suffix("_ref"), how="inner")
        cells = [variant, f"{mu:g}", f"{len(ok)} / {len(g)}"]
        for q in QUANTITIES:
            d = both[q] - both[f"{q}_ref"]
            cells.append(f"{d.mean():+.4f} +- {d.std() / np.sqrt(len(d)):.4f}" if len(d) > 1 else "-")
        cells.append(f"{ok.md_steps.median() / 1e6:.1f}M" if len(ok) else "-")
        print("| " + " | ".join(cells) + " |")


def main(stores) -> None:
    agg = variants(stores)
    default = agg[(agg.damping == 0.05) & (agg.local_damping == 0) & (agg.k_t == 1)].set_index("mu")
    varied = (agg.damping != 0.05) | (agg.local_damping != 0) | (agg.k_t != 1)
    mus = sorted(set(agg[varied].mu))
    print("| variant | mu | jammed / failed | " + " | ".join(f"{q} | shift (s.e.)" for q in QUANTITIES) + " |")
    print("|---" * (3 + 2 * len(QUANTITIES)) + "|")
    for _, row in agg[agg.mu.isin(mus)].sort_values(["mu", *OPTIONS]).iterrows():
        cells = [label(row), f"{row.mu:g}", f"{row.jammed} / {row.failed}"]
        ref = default.loc[row.mu] if row.mu in default.index else None
        for q in QUANTITIES:
            m, s = row[f"{q}_mean"], row[f"{q}_sem"]
            cells.append(f"{m:.4f} +- {s:.4f}")
            se = np.hypot(s, ref[f"{q}_sem"]) if ref is not None else np.nan
            shift = (m - ref[f"{q}_mean"]) / se if ref is not None and se > 0 else np.nan
            cells.append("-" if np.isnan(shift) else f"{shift:+.1f}")
        print("| " + " | ".join(cells) + " |")
    viscous = agg[(agg.local_damping == 0) & (agg.k_t == 1) & agg.mu.isin(mus)]
    for mu, g in viscous.groupby("mu"):
        spread = g.phi_J_mean.max() - g.phi_J_mean.min()
        print(f"mu = {mu:g}: phi_J over b = {', '.join(f'{b:g}' for b in g.damping)}: "
              f"{g.phi_J_mean.min():.4f} .. {g.phi_J_mean.max():.4f} (spread {spread:.4f})")


if __name__ == "__main__":
    main(sys.argv[1:])
    print()
    paired(sys.argv[1:])
