"""The Coulomb baseline against the rough model at n = 10^4, eps = 0.01, point by point.

    python studies/compare_coulomb.py results/coulomb/aggregate.csv docs/paper-aggregate.csv

Prints, per mu, z_J, phi_J and n_m of both models and their difference in combined
standard errors (rough minus Coulomb).
"""
import sys

import numpy as np
import pandas as pd

QUANTITIES = ("z_J", "phi_J", "n_m")


def main(coulomb_csv: str, rough_csv: str) -> None:
    c = pd.read_csv(coulomb_csv)
    c = c[c["profile"] == "coulomb"].set_index("mu")
    r = pd.read_csv(rough_csv)
    if "profile" in r:
        r = r[r["profile"] == "triangle"]
    r = r[np.isclose(r["n"], 1e4) & np.isclose(r["eps"], 0.01)].set_index("mu")
    print("| mu | " + " | ".join(f"{q} rough | {q} Coulomb | diff (s.e.)" for q in QUANTITIES)
          + " |")
    print("|---" * (1 + 3 * len(QUANTITIES)) + "|")
    for mu in sorted(set(c.index) & set(r.index)):
        cells = []
        for q in QUANTITIES:
            a, sa = r.loc[mu, f"{q}_mean"], r.loc[mu, f"{q}_sem"]
            b, sb = c.loc[mu, f"{q}_mean"], c.loc[mu, f"{q}_sem"]
            se = np.hypot(sa, sb)
            cells += [f"{a:.4f}", f"{b:.4f}", f"{(a - b) / se:+.1f}" if se > 0 else "-"]
        print(f"| {mu:g} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(*sys.argv[1:3])
