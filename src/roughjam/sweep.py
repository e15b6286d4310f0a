"""Parameter sweeps: a TOML file, Dask's distributed scheduler, a resumable store.

A sweep file holds

    output  = "results/quick"     # folder of the results store
    samples = 5                   # seeds 0 .. samples - 1 per parameter point
    [[grid]]                      # one or more grids; their points are united
    model = "triangle"            # optional: the model (models.MODELS; default triangle)
    n   = [10, 100]               # each of the model's parameters and N: a value or a list
    mu  = [0.1, 1.0]
    eps = 0.1
    N   = 128
    radius_small = 0.5            # optional, as in JamParams
    radius_large = 0.7
    max_f = 0.1                   # optional: drop points whose roughness amplitude exceeds it
    [protocol]                    # optional overrides of the other JamParams fields
    dphi = 1e-4
    [pressure]                    # optional: compress each jammed packing to target pressures
    p = "1e-6:1e-2:9"             # 'LO:HI:K' log-spaced, or a list; rtol, max_steps, growth,
                                  # n_modes as in pressure.PressureParams

The store: ``packings/<point>_seed<k>.h5`` (one atomic file per jam, failed jams
included with their reason), ``results.csv`` (one row per file) and
``aggregate.csv`` (mean and standard error over the jammed seeds of each point).
With ``[pressure]``, ``pressure/<point>_seed<k>.json`` holds each packing's pressure
series (``pressure.series``) and ``pressure.csv`` one row per state reached.
A jam is finished exactly when its file exists (and its series file, with
``[pressure]``), so a killed sweep restarted with the same command runs only what is missing, and the tables are rebuilt from the
files: nothing is lost or counted twice.  A store whose files were made with other
protocol parameters (a changed ``[protocol]``) is refused before any jam runs.
No command-line code here: ``cli.sweep`` parses the arguments and shows progress.
"""
from __future__ import annotations

import contextlib
import errno
import fcntl
import itertools
import logging
import math
import os
import signal
import threading
import tomllib
from collections import namedtuple
from dataclasses import dataclass, fields
from numbers import Integral
from pathlib import Path
from typing import Iterator, Protocol

import numpy as np
import pandas as pd

from . import checks
from .analysis import measurement_error
from .files import StorageError, atomic_write
from .pressure import PressureParams, pressure_targets
from .md import MdParams, md_stiffness
from .protocol import JamParams, check_jam
from .models import DEFAULT, LEGACY, MODELS, ModelError, require
from .surfaces import PROFILES, Surface

MAX_JOBS = 1_000_000            # jams in one sweep (points x samples)
IN_FLIGHT_PER_WORKER = 4        # jams submitted ahead of the results, per worker thread
WORKERS_PER_CORE = 4            # local worker processes per core, at most
WORKER_MEMORY = 300 * 2**20     # bytes a local worker process holds (Python, numba, Dask)

SIZE_KEYS = ("N", "radius_small", "radius_large")
PROTOCOL_KEYS = {f.name for f in fields(JamParams)} - set(SIZE_KEYS)
TOP_KEYS = {"output", "samples", "grid", "protocol", "pressure", "md"}
MD_KEYS = {f.name for f in fields(MdParams)}
SERIES_KEYS = {"p", *(f.name for f in fields(PressureParams))}
# a row's columns: "model", the parameters of the models present (in the registry's
# order of first appearance), the point's size and radii, then the jam's
OUTCOME = ["minimiser", "seed", "status", "reason", "phi_J", "z_J", "n_m", "n_rattlers",
           "n_contacts", "n_mobilised", "pressure", "energy_per_particle", "max_residual",
           "fire_steps", "lbfgs_evaluations", "md_steps", "steps", "flips", "wall_time", "file"]
INTEGERS = {"N", "seed", "n_rattlers", "n_contacts", "n_mobilised", "fire_steps",
            "lbfgs_evaluations", "md_steps", "steps", "flips"}


def point_keys(names) -> list[str]:
    """The columns that identify a point, for the models ``names``: "model", every
    parameter of those models (in registry order) and the size and radii."""
    present = [cls for key, cls in MODELS.items() if key in set(names)]
    return ["model", *dict.fromkeys(k for cls in present for k in cls.FIELDS), *SIZE_KEYS]


def columns(names) -> list[str]:
    """The columns of a results table whose rows are of the models ``names``."""
    return point_keys(names) + OUTCOME


def as_table(rows: list[dict]) -> pd.DataFrame:
    """The results rows as a table of their models' columns, integer columns (the
    models' integer parameters and the counts) as integers, empty where a row's model
    lacks the parameter."""
    names = [r["model"] for r in rows]
    table = pd.DataFrame(rows, columns=columns(names))
    ints = INTEGERS | {k for key in set(names) for k, t in MODELS[key].FIELDS.items() if t is int}
    for k in ints & set(table):
        table[k] = table[k].astype("Int64")
    return table
OBSERVABLES = ["phi_J", "z_J", "n_m", "n_rattlers", "pressure"]
Results = namedtuple("Results", "results aggregate")
Results.__doc__ = "A sweep's tables: one row per jam, and per parameter point."


class SweepError(ValueError):
    """An invalid sweep file, or a store it cannot go on with: one line naming the key."""


class SweepStopped(RuntimeError):
    """A sweep that stopped before its end (a storage fault, an unreachable scheduler):
    one line saying why; every finished jam is kept."""


@dataclass(frozen=True)
class Point:
    """One parameter point: a surface and the protocol's size and radii."""

    surface: Surface
    N: int
    radius_small: float
    radius_large: float

    @property
    def legacy_name(self) -> str:
        """The file-name stem of roughjam 0.2.0: readable fields only (a Coulomb point's
        lacks damping_rot, local_damping, dt and the others)."""
        return (f"{self.surface.name}_N{self.N}"
                f"_rs{checks.token(self.radius_small)}_rl{checks.token(self.radius_large)}")

    @property
    def key(self) -> str:
        """12 hex digits of the SHA-256 of every parameter of the point: the model's
        (``to_attrs``), N and the radii, as exact JSON (floats by repr)."""
        import hashlib
        import json

        doc = dict(model=self.surface.to_attrs(), N=self.N, radius_small=self.radius_small,
                   radius_large=self.radius_large)
        text = json.dumps(doc, sort_keys=True, allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    @property
    def name(self) -> str:
        """A file-name stem: the readable fields and ``key``, so that points that differ in
        any parameter have different names."""
        return f"{self.legacy_name}_{self.key}"

    def made(self, attrs) -> bool:
        """Whether a packing file's attributes are of this point (model, N and radii)."""
        from .storage import model_of

        return (model_of(attrs) == self.surface and int(attrs["N"]) == self.N
                and float(attrs["radius_small"]) == self.radius_small
                and float(attrs["radius_large"]) == self.radius_large)


@dataclass(frozen=True)
class PressureSeries:
    """The ``[pressure]`` table: target pressures and the compression's parameters."""

    targets: tuple
    params: PressureParams = PressureParams()


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: its points, seeds, protocol overrides, output folder, the
    optional pressure series of each packing and the damped MD's parameters (the ``[md]``
    table, for ``protocol.minimiser = "md"``)."""

    points: tuple
    samples: int
    protocol: dict
    output: Path
    duplicates: int = 0
    pressure: PressureSeries | None = None
    md: MdParams = MdParams()

    def params(self, p: Point) -> JamParams:
        return JamParams(N=p.N, radius_small=p.radius_small, radius_large=p.radius_large,
                         **self.protocol)

    def path(self, p: Point, seed: int) -> Path:
        return self.output / "packings" / f"{p.name}_seed{seed}.h5"

    @property
    def n_jobs(self) -> int:
        return self.samples * len(self.points)

    def legacy_path(self, p: Point, seed: int) -> Path:
        return self.output / "packings" / f"{p.legacy_name}_seed{seed}.h5"

    def jobs(self) -> Iterator[tuple[Point, int]]:
        """Every (point, seed), seed by seed, so that each point gets data early (lazily)."""
        return ((p, s) for s in range(self.samples) for p in self.points)

    def located(self, p: Point, seed: int, names: set | None = None) -> Path | None:
        """The packing file of a finished job, or None: the file under the point's name, or
        a file of roughjam 0.2.0 under its old name (``Point.legacy_name``) whose model, N
        and radii are the point's (read with its digest or checksums verified; a damaged one
        raises PackingFileError).  ``names``: the store's file names, if listed already."""
        from .storage import open_verified

        if names is None:
            names = {f.name for f in (self.output / "packings").glob("*.h5")}
        if self.path(p, seed).name in names:
            return self.path(p, seed)
        old = self.legacy_path(p, seed)
        if old.name in names:
            with open_verified(old) as f:
                if p.made(f.attrs):
                    return old
        return None

    def finished(self) -> Iterator[tuple[Point, int, Path]]:
        """(point, seed, file) of the jobs whose packing file exists (``located``)."""
        names = {f.name for f in (self.output / "packings").glob("*.h5")}
        for p, s in self.jobs():
            path = self.located(p, s, names)
            if path is not None:
                yield p, s, path

    def series_path(self, p: Point, seed: int, packing: Path | None = None) -> Path:
        """The series file of a job (beside a packing file of 0.2.0, under its old name)."""
        stem = packing.stem if packing is not None else f"{p.name}_seed{seed}"
        return self.output / "pressure" / f"{stem}.json"

    def pending(self) -> Iterator[tuple[Point, int]]:
        """The jobs without a packing file, or without a series file under ``[pressure]``."""
        from .storage import PackingFileError

        names = {f.name for f in (self.output / "packings").glob("*.h5")}
        series = {f.name for f in (self.output / "pressure").glob("*.json")}
        for p, s in self.jobs():
            try:
                path = self.located(p, s, names)
            except PackingFileError:
                path = None
            if path is None or (self.pressure and self.series_path(p, s, path).name not in series):
                yield p, s

    def check_store(self) -> list[str]:
        """Verify every finished packing of this sweep before it counts; return what was
        wrong with the damaged ones, each moved aside to ``<file>.damaged`` (so that its
        jam runs again; nothing is deleted).

        Raises SweepError if a finished jam of this sweep was made with other protocol
        parameters than this sweep's (its results would be mixed in).
        """
        from .storage import PackingFileError, open_verified, stored_md, stored_params

        damaged = []
        names = {f.name for f in (self.output / "packings").glob("*.h5")}
        for p, s in self.jobs():
            for path in (self.path(p, s), self.legacy_path(p, s)):
                if path.name not in names:
                    continue
                try:
                    with open_verified(path) as f:      # the digest, every dataset
                        f.attrs["status"]
                except PackingFileError as e:
                    names.discard(path.name)
                    damaged.append(f"{e}; moved to {_set_aside(path).name}, its jam runs again")
        for p, s in self.jobs():
            path = self.located(p, s, names)
            if path is None:
                continue
            stored = stored_params(path)
            wanted = self.params(p)
            for f in fields(JamParams):
                old, new = getattr(stored, f.name), getattr(wanted, f.name)
                if old != new:
                    fix = (f"set protocol.{f.name} = {_toml(old)} to go on with this store, or "
                           if f.name in PROTOCOL_KEYS else "")
                    raise SweepError(f"{path.relative_to(self.output)} was made with {f.name} = "
                                     f"{old!r}, this sweep has {new!r}: {fix}use a new output folder")
            if wanted.minimiser == "md":
                made = stored_md(path)
                for f in fields(MdParams):
                    old, new = getattr(made, f.name), getattr(self.md, f.name)
                    if old != new:
                        raise SweepError(f"{path.relative_to(self.output)} was made with "
                                         f"md.{f.name} = {old!r}, this sweep has {new!r}: set "
                                         f"md.{f.name} = {_toml(old)} to go on with this store, "
                                         "or use a new output folder")
        return damaged

    def check_tables(self) -> None:
        """Raise SweepError naming the tables in the output folder that a sweep did not
        write (``_own_tables``): a sweep never replaces them."""
        foreign = [name for name in TABLES if not _own_table(self.output, name)]
        if foreign:
            raise SweepError(f"{', '.join(foreign)} in {self.output} not written by a sweep "
                             "(or edited since): move them away or use another output folder")


TABLES = ("results.csv", "aggregate.csv", "pressure.csv")
MANIFEST = "store.json"         # what the sweep wrote: its packing files and its tables


def _set_aside(path: Path) -> Path:
    """Rename a damaged packing file to ``<name>.damaged`` (``.damaged.1``, ... if taken)."""
    for k in itertools.count():
        target = path.with_name(path.name + (".damaged" if k == 0 else f".damaged.{k}"))
        if not target.exists():
            try:
                os.rename(path, target)
            except OSError as e:
                raise StorageError(path, e.strerror or str(e), e.errno) from None
            return target


def _sha256(path: Path) -> str:
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()


def _manifest(output: Path) -> dict | None:
    """The store's manifest (``MANIFEST``), or None without one (a store of 0.2.0)."""
    import json

    path = output / MANIFEST
    if not path.exists():
        return None
    try:
        doc = json.loads(path.read_bytes())
        if not (isinstance(doc, dict) and isinstance(doc.get("files"), list)
                and isinstance(doc.get("tables"), dict)):
            raise ValueError("not a store manifest")
        return doc
    except (OSError, ValueError) as e:
        raise SweepError(f"{path} is not a readable store manifest ({e}); move it away to "
                         "rebuild the tables") from None


# columns that the header of each table of a sweep of 0.2.0 has (it starts with "profile")
LEGACY_HEADERS = {"results.csv": {"profile", "seed", "status", "phi_J", "file"},
                  "aggregate.csv": {"profile", "N", "jammed", "failed"},
                  "pressure.csv": {"profile", "seed"}}


def _own_table(output: Path, name: str) -> bool:
    """Whether the table ``name`` is absent or a sweep wrote it: its SHA-256 is one the
    manifest records (the last two written), or, in a store without a manifest (0.2.0),
    its first line is a sweep's header."""
    path = output / name
    if not path.exists():
        return True
    if not path.is_file():
        return False
    manifest = _manifest(output)
    if manifest is not None:
        return _sha256(path) in manifest["tables"].get(name, [])
    try:
        with open(path, "rb") as fh:
            first = fh.readline().decode("utf-8", "replace").rstrip("\r\n")
    except OSError:
        return False
    header = first.split(",")
    return header[0] == "profile" and LEGACY_HEADERS[name] <= set(header)


def _toml(v) -> str:
    return str(v).lower() if isinstance(v, bool) else repr(v)


def _number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _values(key, where, v, kind: type):
    vals = v if isinstance(v, list) else [v]
    integer = kind is int
    ok = all(isinstance(x, int) and not isinstance(x, bool) if integer else _number(x) for x in vals)
    if not vals or not ok:
        what = "an integer" if integer else "a number"
        raise SweepError(f"{where}.{key} must be {what} or a non-empty list of them (got {v!r})")
    return vals


def _model_class(g, where) -> type:
    """The grid's model: ``model`` (a key of ``models.MODELS``, the default one without);
    ``profile``, a rough surface's name, is the same choice in sweep files of 0.2.0, where
    ``model = "rough"`` meant a rough surface."""
    model, profile = g.get("model", LEGACY), g.get("profile")
    if model == LEGACY:
        model = DEFAULT if profile is None else profile
        if not isinstance(model, str) or model not in PROFILES:
            raise SweepError(f"{where}.profile must be one of "
                             f"{', '.join(map(repr, PROFILES))} (got {profile!r})")
    elif profile is not None and profile != model:
        raise SweepError(f"{where}.profile {profile!r} and {where}.model {model!r} name two "
                         "models; give one")
    if not isinstance(model, str) or model not in MODELS:
        raise SweepError(f"{where}.model must be one of {', '.join(map(repr, MODELS))} "
                         f"(got {model!r})")
    return MODELS[model]


def _grid_points(g, where, protocol: dict):
    cls = _model_class(g, where)
    allowed = {"profile", "model", "max_f", *cls.FIELDS, *SIZE_KEYS}
    unknown = set(g) - allowed
    if unknown:
        raise SweepError(f"unknown key {where}.{sorted(unknown)[0]} for model {cls.key!r} "
                         f"(allowed: {', '.join(sorted(allowed))})")
    required = cls.REQUIRED                                     # the others have defaults
    keys = [k for k in cls.FIELDS if k in g or k in required]
    listed = {**{k: cls.FIELDS[k] for k in keys}, "N": int}
    missing = [k for k in listed if k not in g]
    if missing:
        raise SweepError(f"{where}.{missing[0]} is required")
    lists = [_values(k, where, g[k], kind) for k, kind in listed.items()]
    extra = {}
    for k, default in (("radius_small", 0.5), ("radius_large", 0.7), ("max_f", math.inf)):
        extra[k] = g.get(k, default)
        if not _number(extra[k]):
            raise SweepError(f"{where}.{k} must be a number (got {extra[k]!r})")
    points = []
    for values in itertools.product(*lists):
        *surface_values, N = values
        try:
            surface = cls(**dict(zip(keys, surface_values)))
            params = JamParams(N=N, radius_small=extra["radius_small"],
                               radius_large=extra["radius_large"], **protocol)
            check_jam(surface, params, 0, memory=False)
        except ValueError as e:
            raise SweepError(f"{where}: {e}") from None
        if surface.max_f <= extra["max_f"]:
            points.append(Point(surface, N, float(extra["radius_small"]),
                                float(extra["radius_large"])))
    return points


def _table(doc, name: str, allowed: set) -> dict:
    """The sweep file's table ``name`` ({} without one), refused if it holds another key
    than the ``allowed`` ones."""
    table = doc.get(name, {})
    if not isinstance(table, dict):
        raise SweepError(f"{name} must be a table")
    unknown = set(table) - allowed
    if unknown:
        raise SweepError(f"unknown key {name}.{sorted(unknown)[0]} "
                         f"(allowed: {', '.join(sorted(allowed))})")
    return table


def _pressure(doc, points) -> PressureSeries | None:
    """The validated ``[pressure]`` table, or None without one."""
    if "pressure" not in doc:
        return None
    table = _table(doc, "pressure", SERIES_KEYS)
    if "p" not in table:
        raise SweepError("pressure.p is required")
    for p in points:
        try:
            require(p.surface, "pressure")
        except ModelError as e:
            raise SweepError(f"pressure: {e} (the point {p.name})") from None
    try:
        targets = tuple(float(x) for x in pressure_targets(table["p"]))
        params = PressureParams(**{k: v for k, v in table.items() if k != "p"})
    except ValueError as e:
        raise SweepError(f"pressure.{e}") from None
    return PressureSeries(targets, params)


def _output(v, base: Path, folders=("packings",)) -> Path:
    if not isinstance(v, str) or not v:
        raise SweepError(f"output must be a folder path string (got {v!r})")
    out = (base / v).resolve()
    try:
        for name in folders:
            (out / name).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise SweepError(f"output folder {out} cannot be created ({e.strerror})") from None
    if not os.access(out / "packings", os.W_OK):
        raise SweepError(f"output folder {out} is not writable")
    return out


def load_sweep(path: str | os.PathLike, create: bool = True) -> Sweep:
    """Read and fully validate a sweep file; raise SweepError naming the bad key."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_bytes().decode("utf-8"))
    except OSError as e:
        raise SweepError(f"sweep file {path} cannot be read ({e.strerror})") from None
    except UnicodeDecodeError as e:
        raise SweepError(f"sweep file {path} is not UTF-8 text (byte {e.start})") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"sweep file {path} is not valid TOML ({e})") from None
    unknown = set(doc) - TOP_KEYS
    if unknown:
        raise SweepError(f"unknown key {sorted(unknown)[0]} (allowed: {', '.join(sorted(TOP_KEYS))})")
    try:
        samples = checks.integer(lo=1, hi=MAX_JOBS)("samples", doc.get("samples"))
    except ValueError as e:
        raise SweepError(str(e)) from None
    grids = doc.get("grid")
    if isinstance(grids, dict):
        grids = [grids]
    if not isinstance(grids, list) or not grids or not all(isinstance(g, dict) for g in grids):
        raise SweepError("grid must be one or more [[grid]] tables")
    protocol = _table(doc, "protocol", PROTOCOL_KEYS)
    try:
        JamParams(**protocol)
    except (ValueError, TypeError) as e:
        raise SweepError(f"protocol: {e}") from None
    listed = [p for k, g in enumerate(grids) for p in _grid_points(g, f"grid[{k}]", protocol)]
    points = list(dict.fromkeys(listed))        # a point given twice is one point
    if not points:
        raise SweepError("grid has no parameter point (all dropped by max_f?)")
    names = {}
    for p in points:
        if names.setdefault(p.name, p) != p:
            raise SweepError(f"grid points {names[p.name]} and {p} would share the file "
                             f"name {p.name}")
    md = _md(doc, protocol, points)
    largest = max(points, key=lambda p: p.N)
    try:
        check_jam(largest.surface, JamParams(N=largest.N, radius_small=largest.radius_small,
                                             radius_large=largest.radius_large, **protocol), 0,
                  md=md)
    except ValueError as e:
        raise SweepError(f"grid: {e}") from None
    if samples * len(points) > MAX_JOBS:
        raise SweepError(f"samples must keep the sweep within {MAX_JOBS} jams (got samples = "
                         f"{samples} for {len(points)} points: {samples * len(points)} jams)")
    pressure = _pressure(doc, points)
    if "output" not in doc:
        raise SweepError("output is required")
    folders = ("packings", "pressure") if pressure else ("packings",)
    output = _output(doc["output"], path.parent, folders) if create else Path(doc["output"])
    return Sweep(tuple(points), samples, protocol, output, len(listed) - len(points), pressure,
                 md)


def _md(doc, protocol: dict, points) -> MdParams:
    """The validated ``[md]`` table (``MdParams``; its defaults without one), checked against
    the integrator's stability limits at every point; refused without
    ``protocol.minimiser = "md"``."""
    table = _table(doc, "md", MD_KEYS)
    if table and protocol.get("minimiser") != "md":
        raise SweepError(f"md.{sorted(table)[0]} applies to protocol.minimiser = \"md\" only "
                         f"(got minimiser = {protocol.get('minimiser', 'fire')!r})")
    try:
        md = MdParams(**table)
    except (ValueError, TypeError) as e:
        raise SweepError(f"md.{e}") from None
    if protocol.get("minimiser") == "md":
        for p in points:
            try:
                md.check_size(p.radius_small, md_stiffness(p.surface, p.radius_small))
            except ValueError as e:
                raise SweepError(f"md.{e} (the point {p.name})") from None
    return md


def run_one(point: Point, seed: int, path: Path, params: JamParams,
            series: PressureSeries | None = None, series_path: Path | None = None,
            md: MdParams = MdParams()) -> str:
    """Jam one (point, seed) into the file ``path``, unless it exists, then (with
    ``series``) write its pressure series to ``series_path``, unless it exists; runs on a
    Dask worker (its arguments are all a task carries) and returns the packing's status.
    A storage fault raises StorageError.

    The work runs on one numba thread, whatever NUMBA_NUM_THREADS says: a sweep runs one
    jam per worker thread, one per core, and the parallel engine's packings are the
    same on any number of threads (docs/performance.md).
    """
    import numba

    from .protocol import jam
    from .storage import load_packing, save_packing, stored_status

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        packing = None
        if not path.exists():           # else finished by a worker that was lost since
            packing = jam(point.surface, params, seed, md=md)
            with contextlib.suppress(FileExistsError):
                save_packing(path, packing, overwrite=False)
        if series and not series_path.exists():
            _write_series(series_path, packing or load_packing(path), series)
    finally:
        numba.set_num_threads(threads)
    return packing.status if packing else stored_status(path)


def _write_series(path: Path, packing, series: PressureSeries) -> None:
    import json

    from .pressure import series as pressure_series

    data = json.dumps(pressure_series(packing, series.targets, series.params), indent=1).encode()
    with contextlib.suppress(FileExistsError):
        atomic_write(path, lambda tmp: tmp.write_bytes(data), overwrite=False, size=len(data))


def read_row(path: Path, root: Path) -> dict:
    """One results row from a packing file's attributes (format 0.1 files included)."""
    from .storage import model_of, open_verified, work_counts

    with open_verified(path) as f:
        a = f.attrs
        model = model_of(a)
        row = {k: (a[k].item() if isinstance(a[k], np.generic) else a[k])
               for k in columns([model.key]) if k in a}
        row["model"] = model.key                # files of 0.2.0 say profile
        row.setdefault("minimiser", "fire")
        row.update(work_counts(a, row["minimiser"]))
    row["file"] = str(path.relative_to(root))
    return row


def collect(sweep: Sweep) -> pd.DataFrame:
    """Rebuild results.csv and aggregate.csv from the files (atomically); return the rows.

    Raises SweepError naming the file if a packing file cannot be read or holds
    measurements out of range (``analysis.measurement_error``).
    """
    from .storage import PackingFileError

    rows = []
    try:
        for p, s, path in sweep.finished():
            rows.append(verified_row(path, sweep.output, p.N))
    except PackingFileError as e:
        raise SweepError(f"{e}; remove the file to run the jam again") from None
    table = as_table(rows)
    tables = {"results.csv": _csv_bytes(table), "aggregate.csv": _csv_bytes(aggregate(table))}
    if sweep.pressure:
        tables["pressure.csv"] = _csv_bytes(series_table(sweep))
    _write_tables(sweep.output, tables, list(table.file))
    return table


def verified_row(path: Path, root: Path, N: int | None = None) -> dict:
    """``read_row`` of a verified packing file; PackingFileError if it is damaged or holds
    measurements out of range (``analysis.measurement_error``)."""
    from .storage import PackingFileError

    row = read_row(path, root)
    why = (measurement_error(row, int(row["N"]) if N is None else N)
           if row.get("status") == "jammed" else None)
    if why:
        raise PackingFileError(f"{path}: {why}")
    return row


def _csv_bytes(df: pd.DataFrame) -> bytes:
    return df.to_csv(index=False).encode()


def _write_tables(output: Path, tables: dict, files: list) -> None:
    """Write the tables and the manifest that says they are the sweep's (atomically, the
    manifest first: it keeps the previous digest of each table too, so that a sweep
    killed between the two writes still owns its tables).  Refuses (SweepError) to
    replace a table that a sweep did not write."""
    import hashlib
    import json

    foreign = [name for name in tables if not _own_table(output, name)]
    if foreign:
        raise SweepError(f"{', '.join(foreign)} in {output} not written by a sweep "
                         "(or edited since): move them away or use another output folder")
    old = (_manifest(output) or {}).get("tables", {})
    digests = {}
    for name, data in tables.items():
        new = hashlib.sha256(data).hexdigest()
        previous = [d for d in old.get(name, []) if d != new][-1:]
        if not previous and (output / name).is_file():      # a table of 0.2.0, owned
            previous = [_sha256(output / name)]
        digests[name] = previous + [new]
    doc = json.dumps(dict(format=1, files=files, tables=digests), indent=1).encode()
    atomic_write(output / MANIFEST, lambda tmp: tmp.write_bytes(doc))
    for name, data in tables.items():
        atomic_write(output / name, lambda tmp, data=data: tmp.write_bytes(data))


def series_table(sweep: Sweep) -> pd.DataFrame:
    """One row per state of every pressure series written: the point, the seed, and the
    state's record (``PressureState.record``; ``lowest_mode`` the lowest non-zero
    eigenvalue); a series that ended early says why in ``stopped`` on its last row."""
    import json

    rows = []
    for p, s, packing in sweep.finished():
        path = sweep.series_path(p, s, packing)
        if not path.exists():
            continue
        try:
            data = json.loads(path.read_bytes())
            states = data["states"]
        except (OSError, ValueError, KeyError) as e:
            raise SweepError(f"{path} is not a readable pressure series ({e})") from None
        point = p.surface.to_attrs() | dict(N=p.N, radius_small=p.radius_small,
                                            radius_large=p.radius_large, seed=s)
        for k, st in enumerate(states):
            modes = st.pop("lowest_modes", [])
            stopped = data["stopped"] if k == len(states) - 1 else None
            rows.append(point | st | dict(lowest_mode=modes[0] if modes else np.nan,
                                          stopped=stopped))
        if not states and data["stopped"]:
            rows.append(point | dict(stopped=data["stopped"]))
    return pd.DataFrame(rows)


def aggregate(table: pd.DataFrame) -> pd.DataFrame:
    """Mean and standard error over jammed seeds of each parameter point.

    A point is every parameter of its model (``point_keys``): rows that differ in any one
    are never averaged together.  A parameter that a point's model does not have (eps of a
    sine) is empty.
    """
    keys = point_keys(table["model"])
    jammed = table[table.status == "jammed"]
    g = jammed.groupby(keys, dropna=False)[OBSERVABLES]
    out = g.mean().add_suffix("_mean").join(g.sem(ddof=1).add_suffix("_sem"))
    counts = table.groupby(keys, dropna=False).status.agg(
        jammed=lambda s: int((s == "jammed").sum()), failed=lambda s: int((s != "jammed").sum()))
    return counts.join(out).reset_index()


def load_results(folder: str | os.PathLike) -> Results:
    """A sweep's tables, ``results.csv`` and ``aggregate.csv``, as DataFrames, checked
    against the store: each row must be the row of its packing file (read with its digest
    verified), the aggregate that of the rows, and the rows those of every packing file
    the sweep recorded (its manifest; in a store of 0.2.0, every file in ``packings/``).

    Raises SweepError naming the table and what does not match (a cut table, an edited
    row, a damaged packing).
    """
    import io

    from .storage import PackingFileError

    folder = Path(folder)
    texts = {}
    for name in ("results.csv", "aggregate.csv"):
        try:
            texts[name] = (folder / name).read_bytes()
        except OSError as e:
            raise SweepError(f"{folder / name} cannot be read ({e.strerror})") from None
    try:
        table = pd.read_csv(io.BytesIO(texts["results.csv"]))
        files = [str(x) for x in table["file"]]
    except (ValueError, KeyError) as e:
        raise SweepError(f"{folder / 'results.csv'} is not a readable results table "
                         f"({str(e).splitlines()[0][:160]})") from None
    manifest = _manifest(folder)
    if manifest is not None:
        recorded = [str(x) for x in manifest["files"]]
    else:
        recorded = sorted(str(x.relative_to(folder)) for x in (folder / "packings").glob("*.h5"))
    if sorted(files) != sorted(recorded):
        raise SweepError(f"{folder / 'results.csv'} does not match the store: it has "
                         f"{len(files)} rows for {len(recorded)} packing files; run the sweep "
                         "again to rebuild it")
    try:
        rows = [verified_row(folder / name, folder) for name in files]
    except PackingFileError as e:
        raise SweepError(f"{folder / 'results.csv'} does not match the store ({e})") from None
    rebuilt = as_table(rows)
    for name, df in (("results.csv", rebuilt), ("aggregate.csv", aggregate(rebuilt))):
        if _csv_bytes(df) != texts[name]:
            raise SweepError(f"{folder / name} does not match the packing files it lists "
                             "(edited or damaged); run the sweep again to rebuild it")
    return Results(table, pd.read_csv(io.BytesIO(texts["aggregate.csv"])))


class Reporter(Protocol):
    """What ``execute`` tells about its progress (the command line draws a bar)."""

    def start(self, total: int) -> None: ...

    def update(self, counts: dict) -> None: ...

    def error(self, message: str) -> None: ...

    def close(self) -> None: ...


class Silent:
    """A Reporter that says nothing."""

    def start(self, total):
        pass

    def update(self, counts):
        pass

    def error(self, message):
        pass

    def close(self):
        pass


@contextlib.contextmanager
def store_lock(output: Path):
    """Hold the results store for one sweep (an fcntl lock on ``output/.lock``).

    Raises SweepError naming the process that holds it.  The lock goes with the process,
    so a killed sweep leaves none behind.
    """
    path = output / ".lock"
    try:            # held read-only, so that the folder can still be remounted read-only
        fd = os.open(path, os.O_RDONLY | os.O_CREAT, 0o666)
    except OSError as e:
        raise SweepError(f"output folder {output} cannot be locked ({e.strerror})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            if e.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise SweepError(f"output folder {output} cannot be locked ({e.strerror})") from None
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
            raise SweepError(f"another sweep (process {holder}) is running on {output}; "
                             "wait for it or use another output folder") from None
        with contextlib.suppress(OSError):
            path.write_text(f"{os.getpid()}\n")
        yield
    finally:
        os.close(fd)


def physical_memory() -> int | None:
    """Bytes of physical memory of this machine, or None where the system does not say."""
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None
    return pages * size if pages > 0 and size > 0 else None


def max_workers() -> tuple[int, str]:
    """(most local worker processes, why): WORKERS_PER_CORE per core and as many as the
    physical memory holds at WORKER_MEMORY each."""
    cores = os.cpu_count() or 1
    bound, why = WORKERS_PER_CORE * cores, f"{WORKERS_PER_CORE} per core on {cores} cores"
    memory = physical_memory()
    if memory is not None and memory // WORKER_MEMORY < bound:
        bound = max(1, memory // WORKER_MEMORY)
        why = (f"{memory / 2**30:.1f} GiB of memory at about {WORKER_MEMORY / 2**20:.0f} MiB "
               "per worker process")
    return bound, why


def check_workers(workers: int | None) -> int | None:
    """``workers`` for a local cluster, or SweepError (one line naming the bound) for a
    count below 1 or beyond what the machine holds (``max_workers``)."""
    if workers is None:
        return None
    bound, why = max_workers()
    if isinstance(workers, bool) or not isinstance(workers, Integral) or not 1 <= workers <= bound:
        raise SweepError(f"workers must be an integer in [1, {bound}] ({why}; got {workers!r})")
    return int(workers)


def _connect(scheduler: str | None, workers: int | None, timeout: float):
    """(client, cluster or None): a local cluster, or the scheduler at ``scheduler``."""
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout=timeout), None
        except Exception as e:          # OSError, TimeoutError, or a TLS or address error
            cause = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise SweepStopped(f"cannot reach the Dask scheduler at {scheduler} within "
                               f"{timeout:g} s ({cause[:120]})") from None
    # Worker processes inherit an ignored SIGINT: Ctrl-C reaches this process alone,
    # which then shuts the cluster down.  Their own log is kept to critical messages: a
    # jam's exception reaches this process through its future and is reported here, while
    # a worker busy compiling when the cluster shuts down would log a heartbeat traceback.
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "critical")
    handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        # ":0": the scheduler's HTTP server takes a free port, so a second cluster on the
        # machine (8787 taken) prints no warning on stderr
        cluster = LocalCluster(n_workers=workers or min(os.cpu_count() or 1, max_workers()[0]),
                               threads_per_worker=1,
                               processes=True, dashboard_address=":0")
    finally:
        signal.signal(signal.SIGINT, handler)
    return Client(cluster), cluster


@contextlib.contextmanager
def quiet_after_interrupt():
    """Ctrl-C raises KeyboardInterrupt as usual; from then on, until the block exits,
    the records of the event loop's failed callbacks ("tornado.application") are dropped.

    A Ctrl-C that lands while ``distributed`` waits on a call it has not yet started makes
    the cancel it schedules fail (distributed 2026.11's ``utils.sync``), and the event loop
    logs that failure with a traceback: shutdown noise, like what ``_close`` silences.  The
    signal handler marks the interrupt before ``distributed`` sees it and schedules the
    cancel, so the filter already drops its record.  Only in the main thread and only where
    SIGINT has Python's default handler (another handler, or an ignored SIGINT, is left
    alone).
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    interrupted = False

    def on_sigint(signum, frame):
        nonlocal interrupted
        interrupted = True
        signal.default_int_handler(signum, frame)

    def keep(record) -> bool:
        return not interrupted

    log = logging.getLogger("tornado.application")
    log.addFilter(keep)
    signal.signal(signal.SIGINT, on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        log.removeFilter(keep)


def _close(client, cluster, futures) -> None:
    """Cancel what is left and shut down; what Dask logs meanwhile (keys it can no
    longer gather after Ctrl-C) is noise."""
    log = logging.getLogger("distributed")
    level = log.level
    log.setLevel(logging.CRITICAL)
    try:
        client.cancel(list(futures))
        client.close(timeout=10)
        if cluster is not None:
            cluster.close(timeout=10)
    except Exception:           # shutting down after an interrupt: nothing is left to save
        pass
    finally:
        log.setLevel(level)


class _Width:
    """How many jams to keep submitted: IN_FLIGHT_PER_WORKER per worker thread, the count
    asked of the scheduler at most every 2 s (a cluster may grow or shrink)."""

    def __init__(self, client):
        self.client, self.value, self.when = client, IN_FLIGHT_PER_WORKER, -math.inf

    def __call__(self) -> int:
        import time

        now = time.monotonic()
        if now - self.when > 2.0:
            self.when = now
            n = sum(self.client.nthreads().values())
            self.value = IN_FLIGHT_PER_WORKER * max(1, n)
        return self.value


def execute(sweep: Sweep, scheduler: str | None = None, workers: int | None = None,
            reporter: Reporter = Silent(), connect_timeout: float = 10.0) -> dict:
    """Run every pending jam on Dask; return counts of jams done, failed, raised, skipped.

    One sweep at a time holds the store (``store_lock``).  Jams are submitted lazily, a
    few per worker ahead of the results, so a sweep of any size starts at once and stops
    within seconds.  The tables are rebuilt from the files on every exit, Ctrl-C
    included.

    Raises:
        SweepError: before any jam, if another sweep holds the store or the store holds
            jams made with other protocol parameters (``Sweep.check_store``), or if a
            local cluster is asked for more workers than the machine holds
            (``check_workers``).
        SweepStopped: at the first storage fault of a jam (every finished jam is kept),
            or if the scheduler cannot be reached within ``connect_timeout`` seconds.

    A jam that raises anything else (a bug, not a failed jam) writes no file, so it runs
    again on the next invocation; ``reporter.error`` says so.
    """
    from dask.distributed import as_completed

    if scheduler is None:
        workers = check_workers(workers)        # before the store is locked or a cluster starts
    with store_lock(sweep.output), quiet_after_interrupt():
        sweep.check_tables()
        damaged = sweep.check_store()
        for message in damaged:
            reporter.error(message)
        todo = sweep.pending()
        first = next(todo, None)
        pending = sum(1 for _ in sweep.pending())
        counts = dict(done=0, failed=0, errors=0, remaining=pending,
                      skipped=sweep.n_jobs - pending, damaged=len(damaged))
        if first is None:
            collect(sweep)
            return counts
        stopped, client, cluster, running = None, None, None, set()
        try:
            client, cluster = _connect(scheduler, workers, connect_timeout)
            jobs, done = itertools.chain([first], todo), as_completed()
            width = _Width(client)

            def top_up():
                """Keep IN_FLIGHT_PER_WORKER jams per worker submitted ahead."""
                for p, s in itertools.islice(jobs, max(0, width() - len(running))):
                    path = sweep.located(p, s) or sweep.path(p, s)
                    f = client.submit(run_one, p, s, path, sweep.params(p),
                                      sweep.pressure, sweep.series_path(p, s, path), sweep.md,
                                      pure=False, key=f"jam-{p.name}-seed{s}")
                    running.add(f)
                    done.add(f)

            top_up()
            reporter.start(pending)
            for fut in done:
                running.discard(fut)
                if fut.status not in ("finished", "error"):
                    stopped = f"the Dask cluster lost {fut.key} ({fut.status})"
                    break
                if fut.status == "error":
                    e = fut.exception()
                    if isinstance(e, StorageError):
                        stopped = f"stopped at a storage fault: {e}"
                        break
                    counts["errors"] += 1
                    reporter.error(f"{fut.key} raised {e!r}")
                else:
                    counts["done" if fut.result() == "jammed" else "failed"] += 1
                counts["remaining"] -= 1
                reporter.update(counts)
                top_up()
        finally:
            reporter.close()
            if client is not None:
                _close(client, cluster, running)
            try:
                collect(sweep)
            except StorageError as e:
                stopped = stopped or f"the tables could not be written: {e}"
        if stopped:
            raise SweepStopped(f"{stopped}; {counts['done'] + counts['failed']} jams of this "
                               f"run finished and kept, run the same command to continue")
        return counts
