"""``roughjam export`` (packings to GSD or extended XYZ) and ``roughjam jam --trajectory``.

    roughjam export PACKING.h5 [-o FILE.gsd|FILE.xyz]     (default: PACKING.gsd)
    roughjam export SWEEP_FOLDER -o OUT_FOLDER [--format gsd|xyz]

A sweep folder is one holding packings/*.h5; each packing becomes OUT_FOLDER/<name>.gsd
(or .xyz); OUT_FOLDER must not have a file extension.  Nothing is written when any target
exists, unless --overwrite.
"""
from __future__ import annotations

import sys
from pathlib import Path

from ..export import FORMATS
from .draw import check_target, read_packing
from .usage import UsageError, examples


def add_parser(sub):
    p = sub.add_parser("export", help="write packings as GSD (HOOMD, OVITO) or extended XYZ (ASE)",
                       description="Write a packing file, or every packing of a sweep folder "
                                   "(packings/*.h5),\nas GSD (HOOMD, OVITO, freud) or extended "
                                   "XYZ (ASE, OVITO).  Nothing is written when\na target exists, "
                                   "unless --overwrite.",
                       epilog=examples("roughjam export p.h5                  # writes p.gsd",
                                       "roughjam export p.h5 -o p.xyz",
                                       "roughjam export results -o results-xyz --format xyz"))
    p.add_argument("source", type=Path, metavar="PACKING.h5|SWEEP_FOLDER",
                   help="a packing file (roughjam jam -o) or a sweep's output folder")
    p.add_argument("-o", "--output", type=Path, metavar="FILE.gsd|FILE.xyz|FOLDER",
                   help="for a packing: the file, its extension picks the format (default: "
                        "PACKING.gsd, or .xyz with --format xyz); for a sweep folder: a "
                        "folder without extension (required)")
    p.add_argument("--format", choices=FORMATS, default=None,
                   help="file format for a sweep folder, or of the default output file "
                        "(default gsd)")
    p.add_argument("--overwrite", action="store_true", help="replace existing files")
    return p


def sweep_targets(source: Path, out: Path, fmt: str, overwrite: bool) -> list[tuple[Path, Path]]:
    """(packing, target) for every packings/*.h5 of a sweep folder; the checks of ``run``."""
    files = sorted((source / "packings").glob("*.h5"))
    if not files:
        raise UsageError(f"{source} is a folder without packings/*.h5 (not a sweep folder)")
    if out.exists() and not out.is_dir():
        raise UsageError(f"--output must be a folder for a sweep folder ({out} is a file)")
    if not out.exists() and out.suffix:
        raise UsageError(f"--output must be a folder for a sweep folder, named without a "
                         f"file extension (got {out.name!r})")
    if not out.parent.is_dir():
        raise UsageError(f"--output must be in an existing folder ({out.parent})")
    pairs = [(f, out / f"{f.stem}.{fmt}") for f in files]
    taken = [t for _, t in pairs if t.exists()]
    if taken and not overwrite:
        raise UsageError(f"{len(taken)} of the {len(pairs)} files exist in {out}, e.g. "
                         f"{taken[0].name} (pass --overwrite to replace them)")
    return pairs


def needs(fmt: str) -> None:
    """Reject a format whose package (gsd or ase) is not installed, in one line."""
    from importlib.util import find_spec

    package = {"gsd": "gsd", "xyz": "ase"}[fmt]
    if find_spec(package) is None:
        raise UsageError(f".{fmt} files need the {package} package "
                         "(pip install 'roughjam[export]')")


def exportable(packing, path) -> None:
    """Refuse, in one line, a packing whose model has no export."""
    from ..models import ModelError, require

    try:
        require(packing.surface, "export")
    except ModelError as e:
        raise UsageError(f"{path}: {e}") from None


def run(args) -> int:
    from ..export import export
    from ..files import StorageError

    source, out, fmt = args.source, args.output, args.format or "gsd"
    if source.is_dir():
        if out is None:
            raise UsageError(f"{source} is a folder: pass -o OUT_FOLDER for its packings")
        pairs = sweep_targets(source, out, fmt, args.overwrite)
        needs(fmt)
        for f, _ in pairs:              # every file readable before any is written
            exportable(read_packing(f), f)
    else:
        if not source.exists():
            raise UsageError(f"packing file {source} does not exist")
        if out is None:
            out = source.with_suffix(f".{fmt}")
        needs(check_target(out, FORMATS, args.overwrite))
        exportable(read_packing(source), source)
        pairs = [(source, out)]
    try:
        if source.is_dir():
            out.mkdir(exist_ok=True)
        for f, target in pairs:         # one packing in memory at a time
            print(export(read_packing(f), target))
    except OSError as e:
        why = e if isinstance(e, StorageError) else f"cannot write {out}: {e.strerror or e}"
        print(f"roughjam: error: {why}", file=sys.stderr)
        return 1
    return 0


# ---------------------------------------------------------------- roughjam jam --trajectory


def add_trajectory_arguments(p) -> None:
    """--trajectory FILE.gsd and --every K for ``roughjam jam``."""
    p.add_argument("--trajectory", type=Path, metavar="FILE.gsd",
                   help="write the approach to jamming as GSD frames (see docs/drawing.md)")
    p.add_argument("--every", type=int, default=None, metavar="K",
                   help="with --trajectory: a frame every K compression steps, besides every "
                        "flip (default 100)")


def trajectory_observer(args, surface):
    """The observer for ``protocol.jam`` that ``--trajectory`` asks for (checked here)."""
    if args.trajectory is None:
        if args.every is not None:
            raise UsageError("--every needs --trajectory FILE.gsd")
        return None
    from ..export import GsdTrajectory
    from ..models import ModelError, require

    try:
        require(surface, "trajectory")
    except ModelError as e:
        raise UsageError(f"--trajectory: {e}") from None
    needs(check_target(args.trajectory, ("gsd",), None, "--trajectory"))
    try:
        return GsdTrajectory(args.trajectory, 100 if args.every is None else args.every, surface)
    except ValueError as e:
        raise UsageError(f"--{e}") from None
