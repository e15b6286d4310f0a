"""``roughjam draw PACKING.h5 [-o FILE.png|pdf|svg]``: a picture of one packing (by default
PACKING.png beside the packing file)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..files import StorageError
from .paths import check_input, check_output
from .usage import UsageError, examples

PICTURE_FORMATS = ("png", "pdf", "svg")


def read_packing(path: Path):
    """``storage.load_packing``, any failure to read one as a one-line usage error."""
    from ..storage import PackingFileError, load_packing

    check_input(path, "packing file")
    try:
        return load_packing(path)
    except PackingFileError as e:
        raise UsageError(str(e)) from None


def check_target(path: Path, formats, overwrite: bool | None, flag: str = "--output") -> str:
    """The format of ``path`` from its extension; reject unknown ones and existing files.

    ``overwrite`` None: the command has no --overwrite (an existing file is refused).
    """
    fmt = path.suffix[1:].lower()
    if fmt not in formats:
        allowed = ", ".join(f".{f}" for f in formats)
        raise UsageError(f"{flag} must end in {allowed} (got {path.name!r})")
    check_output(path, flag)
    if path.exists() and not overwrite:
        fix = "remove it or choose another name" if overwrite is None else \
            "pass --overwrite to replace it"
        raise UsageError(f"{path} exists ({fix})")
    return fmt


def region(text: str):
    """'x0,x1,y0,y1' -> draw.Region."""
    from ..draw import Region

    try:
        values = [float(v) for v in text.split(",")]
        if len(values) != 4:
            raise ValueError(f"region must be four numbers x0,x1,y0,y1 (got {text!r})")
        return Region(*values)
    except ValueError as e:
        msg = str(e) if "region" in str(e) else f"region must be four numbers x0,x1,y0,y1 (got {text!r})"
        raise argparse.ArgumentTypeError(msg) from None


def add_parser(sub):
    p = sub.add_parser("draw", help="draw a packing: particles, outlines, contact forces",
                       description="Draw one packing file (roughjam jam -o): the particles "
                                   "with their outlines,\nthe contact forces as lines of width "
                                   "proportional to f_n, mobilised contacts in red.",
                       epilog=examples("roughjam draw p.h5                 # writes p.png",
                                       "roughjam draw p.h5 -o p.pdf --no-forces",
                                       "roughjam draw p.h5 -o zoom.png --region 3,8,3,8 --dpi 300"))
    p.add_argument("packing", type=Path, metavar="PACKING.h5",
                   help="HDF5 packing file (roughjam jam -o)")
    p.add_argument("-o", "--output", type=Path, metavar="FILE.png|pdf|svg",
                   help="the picture; its extension picks the format (default: PACKING.png)")
    p.add_argument("--no-forces", action="store_true", help="leave out the force network")
    p.add_argument("--no-outlines", action="store_true",
                   help="leave out the particles (outlines, angle ticks, images)")
    p.add_argument("--region", type=region, metavar="X0,X1,Y0,Y1",
                   help="zoom on [X0, X1] x [Y0, Y1] (box units)")
    p.add_argument("--dpi", type=int, default=200, help="resolution of a PNG (default 200)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing file")
    return p


def run(args) -> int:
    from ..draw import draw_packing, save_drawing

    if args.output is None:
        args.output = args.packing.with_suffix(".png")
    check_target(args.output, PICTURE_FORMATS, args.overwrite)
    if not 10 <= args.dpi <= 2400:
        raise UsageError(f"--dpi must be an integer in [10, 2400] (got {args.dpi})")
    packing = read_packing(args.packing)
    ax = draw_packing(packing, forces=not args.no_forces, outlines=not args.no_outlines,
                      region=args.region)
    try:
        print(save_drawing(ax, args.output, dpi=args.dpi))
    except StorageError as e:
        print(f"roughjam: error: {e}", file=sys.stderr)
        return 1
    return 0
