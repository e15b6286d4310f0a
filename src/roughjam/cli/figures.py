"""``roughjam figures``: the paper's Figs. 2-6 from one or several results folders."""
from __future__ import annotations

import sys
from pathlib import Path

from .paths import check_input
from .usage import UsageError, examples


def add_parser(sub):
    p = sub.add_parser("figures", help="draw the paper's Figs. 2-6 from a results folder",
                       description="Draw the paper's Figs. 2-6 (phi_J, z_J, n_m against mu "
                                   "and n, ...) and example packings\nfrom the results.csv "
                                   "and packing files of one or several sweep folders.",
                       epilog=examples("roughjam figures results          # results/figures/",
                                       "roughjam figures results -o figs --overwrite",
                                       "roughjam figures paper coulomb -o figs   # drawn together"))
    p.add_argument("results", type=Path, metavar="RESULTS_FOLDER", nargs="+",
                   help="folder with results.csv and the packing files; several folders "
                        "(a paper sweep, the Coulomb grid, ...) are drawn together")
    p.add_argument("-o", "--output", type=Path, metavar="FIGURES_FOLDER",
                   help="folder for fig2..fig6 .png/.pdf (default: the first "
                        "RESULTS_FOLDER/figures)")
    p.add_argument("--overwrite", action="store_true", help="replace figures already there")
    return p


def run(args) -> int:
    """Check the folders, write the figures, print the files and the messages."""
    from ..files import StorageError
    from ..plots import PlotError, existing_figures, write_figures

    for results in args.results:
        check_input(results, "results folder", folder=True)
        if not (results / "results.csv").is_file():
            raise UsageError(f"results folder {results} has no results.csv")
    results = args.results if len(args.results) > 1 else args.results[0]
    out = args.output if args.output is not None else args.results[0] / "figures"
    if out.exists() and not out.is_dir():
        raise UsageError(f"--output must be a folder ({out} is a file)")
    there = existing_figures(out) if out.is_dir() else []
    if there and not args.overwrite:
        raise UsageError(f"{there[0]} exists; pass --overwrite to replace the figures in {out}")
    try:
        out.mkdir(parents=True, exist_ok=True)
        files, messages = write_figures(results, out)
    except PlotError as e:
        raise UsageError(str(e)) from None
    except (StorageError, OSError) as e:
        print(f"roughjam: error: {e}", file=sys.stderr)
        return 1
    for line in [str(f) for f in files] + messages:
        print(line)
    return 0
