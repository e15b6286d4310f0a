"""Parameter sweeps: a TOML file, Dask's distributed scheduler, a resumable store.

A sweep file holds

    output  = "results/quick"     # folder of the results store
    samples = 5                   # seeds 0 .. samples - 1 per parameter point
    [[grid]]                      # one or more grids; their points are united
    profile = "triangle"          # optional: a surface model (surfaces.PROFILES)
    n   = [10, 100]               # each of the profile's parameters and N: a value or a list
    mu  = [0.1, 1.0]
    eps = 0.1
    N   = 128
    radius_small = 0.5            # optional, as in JamParams
    radius_large = 0.7
    max_f = 0.1                   # optional: drop points whose roughness amplitude exceeds it
    [protocol]                    # optional overrides of the other JamParams fields
    dphi = 1e-4

The store: ``packings/<point>_seed<k>.h5`` (one atomic file per jam, failed jams
included with their reason), ``results.csv`` (one row per file) and
``aggregate.csv`` (mean and standard error over the jammed seeds of each point).
A jam is finished exactly when its file exists, so a killed sweep restarted with
the same command runs only what is missing, and the tables are rebuilt from the
files: nothing is lost or counted twice.  A store whose files were made with other
protocol parameters (a changed ``[protocol]``) is refused before any jam runs.
No command-line code here: ``cli.sweep`` parses the arguments and shows progress.
"""
from __future__ import annotations

import itertools
import logging
import math
import os
import signal
import tomllib
from collections import namedtuple
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Protocol

import h5py
import numpy as np
import pandas as pd

from .files import atomic_write
from .protocol import JamParams
from .surfaces import PROFILES, Surface, surface_class

SIZE_KEYS = ("N", "radius_small", "radius_large")
PROTOCOL_KEYS = {f.name for f in fields(JamParams)} - set(SIZE_KEYS)
TOP_KEYS = {"output", "samples", "grid", "protocol"}
# the surface columns: "profile" and every profile's parameters, in order of first appearance
SURFACE_KEYS = ["profile"] + list(dict.fromkeys(k for cls in PROFILES.values() for k in cls.FIELDS))
POINT_KEYS = SURFACE_KEYS + list(SIZE_KEYS)
COLUMNS = POINT_KEYS + ["minimiser", "seed", "status", "reason", "phi_J", "z_J", "n_m",
                        "n_rattlers", "n_contacts", "n_mobilised", "pressure",
                        "energy_per_particle", "max_residual", "fire_steps", "lbfgs_evaluations",
                        "steps", "flips", "wall_time", "file"]
OBSERVABLES = ["phi_J", "z_J", "n_m", "n_rattlers", "pressure"]
Results = namedtuple("Results", "results aggregate")
Results.__doc__ = "A sweep's tables: one row per jam, and per parameter point."


class SweepError(ValueError):
    """An invalid sweep file, or a store it cannot go on with: one line naming the key."""


@dataclass(frozen=True)
class Point:
    """One parameter point: a surface and the protocol's size and radii."""

    surface: Surface
    N: int
    radius_small: float
    radius_large: float

    @property
    def name(self) -> str:
        return (f"{self.surface.name}_N{self.N}"
                f"_rs{self.radius_small:g}_rl{self.radius_large:g}")


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: its points, seeds, protocol overrides and output folder."""

    points: tuple
    samples: int
    protocol: dict
    output: Path

    def params(self, p: Point) -> JamParams:
        return JamParams(N=p.N, radius_small=p.radius_small, radius_large=p.radius_large,
                         **self.protocol)

    def path(self, p: Point, seed: int) -> Path:
        return self.output / "packings" / f"{p.name}_seed{seed}.h5"

    def jobs(self):
        """Every (point, seed), seed by seed, so that each point gets data early."""
        return [(p, s) for s in range(self.samples) for p in self.points]

    def pending(self):
        return [(p, s) for p, s in self.jobs() if not self.path(p, s).exists()]

    def check_store(self) -> None:
        """Raise SweepError if a finished jam of this sweep was made with other
        protocol parameters than this sweep's (its results would be mixed in)."""
        from .storage import stored_params

        for p, s in self.jobs():
            path = self.path(p, s)
            if not path.exists():
                continue
            try:
                stored = stored_params(path)
            except (OSError, KeyError) as e:
                raise SweepError(f"{path} is not a readable packing file ({e})") from None
            wanted = self.params(p)
            for f in fields(JamParams):
                old, new = getattr(stored, f.name), getattr(wanted, f.name)
                if old != new:
                    fix = (f"set protocol.{f.name} = {_toml(old)} to go on with this store, or "
                           if f.name in PROTOCOL_KEYS else "")
                    raise SweepError(f"{path.relative_to(self.output)} was made with {f.name} = "
                                     f"{old!r}, this sweep has {new!r}: {fix}use a new output folder")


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


def _grid_points(g, where):
    profile = g.get("profile", "triangle")
    try:
        cls = surface_class(profile)
    except ValueError as e:
        raise SweepError(f"{where}.{e}") from None
    allowed = {"profile", "max_f", *cls.FIELDS, *SIZE_KEYS}
    unknown = set(g) - allowed
    if unknown:
        raise SweepError(f"unknown key {where}.{sorted(unknown)[0]} for profile {profile!r} "
                         f"(allowed: {', '.join(sorted(allowed))})")
    listed = {**cls.FIELDS, "N": int}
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
            surface = cls(**dict(zip(cls.FIELDS, surface_values)))
            JamParams(N=N, radius_small=extra["radius_small"], radius_large=extra["radius_large"])
        except ValueError as e:
            raise SweepError(f"{where}: {e}") from None
        if surface.max_f <= extra["max_f"]:
            points.append(Point(surface, N, float(extra["radius_small"]),
                                float(extra["radius_large"])))
    return points


def _output(v, base: Path) -> Path:
    if not isinstance(v, str) or not v:
        raise SweepError(f"output must be a folder path string (got {v!r})")
    out = (base / v).resolve()
    try:
        (out / "packings").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise SweepError(f"output folder {out} cannot be created ({e.strerror})") from None
    if not os.access(out / "packings", os.W_OK):
        raise SweepError(f"output folder {out} is not writable")
    return out


def load_sweep(path: str | os.PathLike, create: bool = True) -> Sweep:
    """Read and fully validate a sweep file; raise SweepError naming the bad key."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as e:
        raise SweepError(f"sweep file {path} cannot be read ({e.strerror})") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"sweep file {path} is not valid TOML ({e})") from None
    unknown = set(doc) - TOP_KEYS
    if unknown:
        raise SweepError(f"unknown key {sorted(unknown)[0]} (allowed: {', '.join(sorted(TOP_KEYS))})")
    samples = doc.get("samples")
    if not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
        raise SweepError(f"samples must be an integer >= 1 (got {samples!r})")
    grids = doc.get("grid")
    if isinstance(grids, dict):
        grids = [grids]
    if not isinstance(grids, list) or not grids or not all(isinstance(g, dict) for g in grids):
        raise SweepError("grid must be one or more [[grid]] tables")
    protocol = doc.get("protocol", {})
    if not isinstance(protocol, dict):
        raise SweepError("protocol must be a table")
    unknown = set(protocol) - PROTOCOL_KEYS
    if unknown:
        raise SweepError(f"unknown key protocol.{sorted(unknown)[0]} "
                         f"(allowed: {', '.join(sorted(PROTOCOL_KEYS))})")
    try:
        JamParams(**protocol)
    except (ValueError, TypeError) as e:
        raise SweepError(f"protocol: {e}") from None
    points = []
    for k, g in enumerate(grids):
        points += [p for p in _grid_points(g, f"grid[{k}]") if p not in points]
    if not points:
        raise SweepError("grid has no parameter point (all dropped by max_f?)")
    if "output" not in doc:
        raise SweepError("output is required")
    output = _output(doc["output"], path.parent) if create else Path(doc["output"])
    return Sweep(tuple(points), samples, protocol, output)


def run_one(sweep: Sweep, point: Point, seed: int) -> dict:
    """Jam one (point, seed) and store its file; runs on a Dask worker."""
    from .protocol import jam
    from .storage import save_packing

    packing = jam(point.surface, sweep.params(point), seed)
    save_packing(sweep.path(point, seed), packing)
    return packing.summary()


def read_row(path: Path, root: Path) -> dict:
    """One results row from a packing file's attributes (format 0.1 files included)."""
    from .storage import work_counts

    with h5py.File(path, "r") as f:
        a = f.attrs
        row = {k: (a[k].item() if isinstance(a[k], np.generic) else a[k])
               for k in COLUMNS if k in a}
        row.setdefault("profile", "triangle")
        row.setdefault("minimiser", "fire")
        row.update(work_counts(a, row["minimiser"]))
    row["file"] = str(path.relative_to(root))
    return row


def collect(sweep: Sweep) -> pd.DataFrame:
    """Rebuild results.csv and aggregate.csv from the files (atomically); return the rows."""
    rows = [read_row(sweep.path(p, s), sweep.output) for p, s in sweep.jobs()
            if sweep.path(p, s).exists()]
    table = pd.DataFrame(rows, columns=COLUMNS)
    _write_csv(table, sweep.output / "results.csv")
    _write_csv(aggregate(table), sweep.output / "aggregate.csv")
    return table


def aggregate(table: pd.DataFrame) -> pd.DataFrame:
    """Mean and standard error over jammed seeds of each parameter point.

    A parameter that a point's profile does not have (eps of a sine) is empty.
    """
    jammed = table[table.status == "jammed"]
    g = jammed.groupby(POINT_KEYS, dropna=False)[OBSERVABLES]
    out = g.mean().add_suffix("_mean").join(g.sem(ddof=1).add_suffix("_sem"))
    counts = table.groupby(POINT_KEYS, dropna=False).status.agg(
        jammed=lambda s: int((s == "jammed").sum()), failed=lambda s: int((s != "jammed").sum()))
    return counts.join(out).reset_index()


def load_results(folder: str | os.PathLike) -> Results:
    """A sweep's tables, ``results.csv`` and ``aggregate.csv``, as DataFrames."""
    folder = Path(folder)
    return Results(pd.read_csv(folder / "results.csv"), pd.read_csv(folder / "aggregate.csv"))


def _write_csv(df: pd.DataFrame, path: Path) -> None:
    atomic_write(path, lambda tmp: df.to_csv(tmp, index=False))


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


def execute(sweep: Sweep, scheduler: str | None = None, workers: int | None = None,
            reporter: Reporter = Silent()) -> dict:
    """Run every pending jam on Dask; return counts of jams done, failed, raised, skipped.

    Raises SweepError, before any jam, if the store holds jams made with other protocol
    parameters (``Sweep.check_store``).  A jam that raises (a bug, not a failed jam)
    writes no file, so it runs again on the next invocation; ``reporter.error`` says so.
    """
    from dask.distributed import Client, LocalCluster, as_completed

    sweep.check_store()
    todo = sweep.pending()
    counts = dict(done=0, failed=0, errors=0, remaining=len(todo),
                  skipped=len(sweep.jobs()) - len(todo))
    if not todo:
        collect(sweep)
        return counts
    cluster = None
    if scheduler is None:
        # Worker processes inherit an ignored SIGINT: Ctrl-C reaches this process alone,
        # which then shuts the cluster down.  Their own log is kept to critical messages: a
        # jam's exception reaches this process through its future and is reported here, while
        # a worker busy compiling when the cluster shuts down would log a heartbeat traceback.
        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "critical")
        handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            cluster = LocalCluster(n_workers=workers or os.cpu_count(), threads_per_worker=1,
                                   processes=True, dashboard_address=None)
        finally:
            signal.signal(signal.SIGINT, handler)
    client = Client(scheduler or cluster)
    futures = [client.submit(run_one, sweep, p, s, pure=False, key=f"jam-{p.name}-seed{s}")
               for p, s in todo]
    reporter.start(len(todo))
    try:
        for fut in as_completed(futures):
            if fut.status == "error":
                counts["errors"] += 1
                reporter.error(f"{fut.key} raised {fut.exception()!r}")
            else:
                counts["done" if fut.result()["status"] == "jammed" else "failed"] += 1
            counts["remaining"] -= 1
            reporter.update(counts)
    finally:
        reporter.close()
        # every result has been read or is abandoned: what Dask logs while shutting down
        # (keys it can no longer gather after Ctrl-C) is noise
        log = logging.getLogger("distributed")
        level = log.level
        log.setLevel(logging.CRITICAL)
        try:
            for fut in futures:
                fut.cancel()
            client.close()
            if cluster is not None:
                cluster.close()
        finally:
            log.setLevel(level)
        collect(sweep)
    return counts
