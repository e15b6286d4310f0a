"""Scaling of a pressure sweep (a sweep file with ``[pressure]``): medians over seeds of G, B,
z and the share of states with G < 0 at each target pressure, and the least-squares slope of
log median G against log p over a range of p.

    python studies/pressure_scaling.py results/pressure-large [--fit 1e-5:1e-1]
"""
import argparse
from pathlib import Path

import numpy as np
import pandas as pd


def summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per point and target pressure: seeds, medians of p, G, B, z, and the share of G < 0,
    over the converged states (``unconverged`` counts the others, which have no moduli)."""
    keys = [k for k in ("profile", "n", "mu", "eps", "N") if k in table]
    states = table.dropna(subset=["target_pressure"])
    ok = states.converged.astype(str).str.lower() == "true"
    left = (~ok).groupby([states[k] for k in keys + ["target_pressure"]]).sum()
    g = states[ok].groupby(keys + ["target_pressure"])
    return pd.DataFrame({"seeds": g.G.size(), "unconverged": left, "p": g.pressure.median(),
                         "G": g.G.median(),
                         "B": g.B.median(), "z": g.z.median(),
                         "G<0": g.G.apply(lambda x: float((x < 0).mean()))})


def slope(rows: pd.DataFrame, lo: float, hi: float) -> float:
    """d log G / d log p of the medians with lo <= target <= hi."""
    sel = rows[(rows.index.get_level_values("target_pressure") >= lo * (1 - 1e-9))
               & (rows.index.get_level_values("target_pressure") <= hi * (1 + 1e-9))]
    return float(np.polyfit(np.log(sel.p), np.log(sel.G), 1)[0])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("store", type=Path, help="a sweep's output folder (with pressure.csv)")
    ap.add_argument("--fit", default="0:inf", help="LO:HI, the targets fitted")
    args = ap.parse_args()
    lo, hi = (float(x) for x in args.fit.split(":"))
    table = summary(pd.read_csv(args.store / "pressure.csv"))
    with pd.option_context("display.width", 160, "display.max_columns", None,
                           "display.float_format", "{:.4g}".format):
        print(table)
    for point, rows in table.groupby(level=list(range(table.index.nlevels - 1))):
        print(f"{point}: d log G / d log p = {slope(rows, lo, hi):.3f} over {lo:g} .. {hi:g}")


if __name__ == "__main__":
    main()
