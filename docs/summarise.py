"""Print the aggregate table of a results folder in the form docs/reproduction.md quotes.

Usage: python docs/summarise.py results/paper
"""
import sys
from pathlib import Path

import pandas as pd


def main(folder):
    agg = pd.read_csv(Path(folder) / "aggregate.csv")
    cols = ["n", "eps", "mu", "jammed", "failed", "z_J_mean", "z_J_sem", "phi_J_mean",
            "phi_J_sem", "n_m_mean", "n_m_sem"]
    agg = agg.sort_values(["eps", "n", "mu"])[cols]
    agg["z_J - 3 - n_m"] = agg.z_J_mean - 3 - agg.n_m_mean
    with pd.option_context("display.width", 200, "display.max_rows", 500):
        print(agg.to_string(index=False, float_format=lambda x: f"{x:.4g}"))


if __name__ == "__main__":
    main(sys.argv[1])
