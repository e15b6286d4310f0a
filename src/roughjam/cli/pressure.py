"""``roughjam pressure PACKING.h5 LO:HI:K -o DIR``: a jammed packing at controlled pressure
(``--p LO:HI:K`` of older commands still works).

Writes DIR/pressure.json (one record per target: phi, p, z, n_m, B, G, the lowest modes) and
DIR/p<k>.h5, the packing at each target.  A state that is not a converged minimum has no
moduli and no modes (null in the file; its line says NOT CONVERGED); a converged state with a
negative modulus is unstable at fixed box shape (its line says UNSTABLE and names them).  Bad input (a missing or failed packing, a target
not above the packing's own pressure, an existing DIR/pressure.json without --overwrite):
one line, exit status 2.  pressure.json is written last, of the files written; a series
stopped before it continues with the same command (``finished_states``).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from ..files import StorageError, atomic_write
from .paths import check_input
from .usage import UsageError, add_verbosity, examples


def add_parser(sub):
    p = sub.add_parser("pressure", help="compress a jammed packing to target pressures",
                       description="Compress a jammed packing to each target pressure in "
                                   "turn and measure it there\n(phi, z, n_m, the moduli B and "
                                   "G, the lowest modes): OUT/pressure.json and the packing\n"
                                   "at each target as OUT/p<k>.h5.",
                       epilog=examples("roughjam pressure p.h5 1e-4:1e-2:5 -o p-series",
                                       "roughjam pressure p.h5 1e-3 -o p-1e-3       # one target",
                                       "roughjam pressure p.h5 --p 1e-4:1e-2:5 -o p-series  "
                                       "# the older form"))
    p.add_argument("packing", type=Path, metavar="PACKING.h5",
                   help="HDF5 packing file of a jammed packing (roughjam jam -o)")
    p.add_argument("pressures", nargs="?", default=None, metavar="PRESSURES",
                   help="LO:HI:K, K log-spaced target pressures from LO to HI, or one value")
    p.add_argument("--p", default=None, metavar="LO:HI:K",
                   help="the same as PRESSURES (older commands)")
    p.add_argument("--rtol", type=float, default=2e-3,
                   help="relative tolerance of p (default 2e-3)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT",
                   help="output folder (made if missing)")
    p.add_argument("--overwrite", action="store_true", help="replace existing results")
    add_verbosity(p, quiet="no line per target: only the summary file's name (and errors)")
    return p


def pressures_text(args) -> str:
    """PRESSURES or --p: one of them, or both the same."""
    if args.pressures is None and args.p is None:
        raise UsageError("the target pressures are required: PRESSURES (LO:HI:K or one "
                         "value) after the packing")
    if None not in (args.pressures, args.p) and args.pressures != args.p:
        raise UsageError(f"PRESSURES {args.pressures} and --p {args.p} differ; give one")
    return args.pressures if args.pressures is not None else args.p


def parse_pressures(text: str) -> np.ndarray:
    """'LO:HI:K' -> K log-spaced values (or a single value): ``pressure.pressure_targets``."""
    from ..pressure import pressure_targets
    try:
        return pressure_targets(text)
    except ValueError as e:
        raise UsageError(f"--{e}") from None


def _write_json(path: Path, data) -> None:
    text = json.dumps(data, indent=1).encode()
    atomic_write(path, lambda tmp: tmp.write_bytes(text), size=len(text))


def _load(path: Path):
    from ..models import ModelError, require
    from ..storage import PackingFileError, load_packing

    check_input(path, "packing file")
    try:
        packing = load_packing(path)
    except PackingFileError as e:
        raise UsageError(str(e)) from None
    try:
        require(packing.surface, "pressure")
    except ModelError as e:
        raise UsageError(f"{path}: {e}") from None
    if not packing.jammed:
        raise UsageError(f"packing must be jammed (got status {packing.status!r} in {path})")
    return packing


def finished_states(out: Path, packing, pressures, params) -> list:
    """The states p0.h5, p1.h5, ... that a series stopped before its summary left in
    ``out``, as PressureStates (``pressure.restate``): each must be of this packing's model,
    seed and disks at its target (within 2 rtol where it converged), else UsageError."""
    from ..pressure import restate
    from ..storage import PackingFileError, load_packing

    states = []
    for k, target in enumerate(pressures):
        path = out / f"p{k}.h5"
        if not path.is_file():
            break
        try:
            q = load_packing(path)
        except PackingFileError as e:
            raise UsageError(f"cannot continue the series in {out}: {e}") from None
        state = restate(target, q, params) if q.analysis is not None else None
        ours = (state is not None and q.surface == packing.surface and q.seed == packing.seed
                and np.array_equal(q.config.radii, packing.config.radii))
        p = q.analysis.measurements.pressure if state is not None else float("nan")
        if not ours or (state.converged and not abs(p / target - 1) <= 2 * params.rtol):
            raise UsageError(f"{path} is not the state of this series at p = {target:.3e}: "
                             "pass --overwrite to start it again, or another --output")
        states.append(state)
    return states


def run(args) -> int:
    from ..pressure import PressureParams, Unjammed, as_packing, compress
    from ..storage import save_packing

    pressures = parse_pressures(pressures_text(args))
    try:
        params = PressureParams(rtol=args.rtol)
    except ValueError as e:
        raise UsageError(str(e)) from None
    packing = _load(args.packing)
    own = packing.analysis.measurements.pressure
    if pressures[0] <= own:
        raise UsageError(f"--p must exceed the packing's own pressure {own:.3e} "
                         f"(got {pressures[0]:.3e})")
    out = args.output
    if out.exists() and not out.is_dir():
        raise UsageError(f"--output must be a folder (got the file {out})")
    summary = out / "pressure.json"
    if summary.exists() and not args.overwrite:
        raise UsageError(f"{summary} exists (use --overwrite to replace it)")
    done = [] if args.overwrite or not out.is_dir() else finished_states(out, packing,
                                                                          pressures, params)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        print(f"roughjam: error: cannot make {out} ({e.strerror or e})", file=sys.stderr)
        return 1
    records = []

    def progress(state, written=False):
        k = len(records)
        name = f"p{k}.h5"           # the record only once its file is written
        if not written:
            save_packing(out / name, as_packing(packing, state), overwrite=args.overwrite)
        records.append(state.record() | {"file": name})
        r = records[-1]
        line = (f"p = {r['pressure']:.3e}  phi = {r['phi']:.6f}  z = {r['z']:.4f}  "
                f"n_m = {r['n_m']:.4f}  ")
        if not r["converged"]:
            line += (f"NOT CONVERGED (residual {r['max_residual']:.1e}): no moduli, no modes")
        else:
            line += f"B = {r['B']:.4g}  G = {r['G']:.4g}"
            if r["unstable"]:
                line += f"  UNSTABLE ({', '.join(r['unstable'].split())} < 0)"
        if args.verbosity >= 0:
            print(line, flush=True)

    if done:
        print(f"roughjam pressure: continuing the series in {out} after its {len(done)} "
              "state(s) written before", file=sys.stderr)
    for state in done:
        progress(state, written=True)
    status = 0
    try:
        if len(done) < len(pressures):
            start = as_packing(packing, done[-1]) if done else packing
            compress(start, pressures[len(done):], params, progress)
    except Unjammed as e:
        print(f"roughjam pressure: stopped: {e}", file=sys.stderr)
        status = 1
    except FileExistsError as e:
        print(f"roughjam: error: {e}; a series stopped before its end leaves its files: "
              "pass --overwrite to replace them", file=sys.stderr)
        status = 1
    except (StorageError, OSError) as e:
        print(f"roughjam: error: {e}", file=sys.stderr)
        status = 1
    failed = sum(not r["converged"] for r in records)
    unstable = sum(bool(r["unstable"]) for r in records)
    if failed:
        print(f"roughjam pressure: warning: {failed} of {len(records)} states are not converged "
              f"minima (no moduli, no modes)", file=sys.stderr)
    try:
        _write_json(summary, dict(packing=str(args.packing), **packing.surface.to_attrs(),
                                  N=packing.config.N, seed=packing.seed,
                                  phi_J=packing.config.phi, p_J=own, not_converged=failed,
                                  unstable=unstable, states=records))
    except StorageError as e:
        print(f"roughjam: error: {e}", file=sys.stderr)
        return 1
    print(f"written to {summary}")
    return status
