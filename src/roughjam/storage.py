"""One self-describing HDF5 file per packing, written atomically.

Layout (docs/file-format.md; float64 unless marked):
  /positions (N, 2), /angles (N,), /radii (N,), /rattler (N,) bool
  /contacts/{i, j (int64), h, omega, f_n, f_t, mobilised (bool)}
  root attributes: box_length, the surface (``Surface.to_attrs``: profile and its
  parameters), max_f, seed, N, status, reason, warnings, roughjam_version,
  fire_steps, lbfgs_evaluations, steps, flips, wall_time, every JamParams field
  (N, dphi, minimiser, ...), every FireParams field as ``fire_<name>``, every
  LbfgsParams field as ``lbfgs_<name>``, every MdParams field as ``md_<name>``, md_steps,
  and every measurement (phi_J, z_J, n_m,
  n_rattlers, ...) of a jammed packing.

Every dataset is chunked with HDF5's Fletcher32 checksum, and the root attribute
``sha256`` holds a SHA-256 digest of every dataset and every attribute of the file
(``file_digest``: a canonical serialisation of names, types, shapes and bytes), verified on
every read: a damaged or edited file is refused (``PackingFileError``, one line naming the
file), and so is any error HDF5 raises while reading it.  The file is built in memory and written
by ``files.atomic_write`` (free space checked first), so a full or read-only disk
is a ``StorageError`` and never reaches HDF5.  Files of format 0.1 (no ``profile``,
a single ``fire_iterations`` count, no checksums) and of 0.2.0 (no digest) load too:
without a digest, only HDF5's checksums guard them.
"""
from __future__ import annotations

import contextlib
import hashlib
import io
import os
from dataclasses import fields
from pathlib import Path

import h5py
import numpy as np

from . import __version__, checks, models
from .analysis import Measurements
from .files import atomic_write
from .fire import FireParams
from .lbfgs import LbfgsParams
from .md import MdParams
from .model import Configuration
from .protocol import JamParams, Packing, analyse_packing



class PackingFileError(ValueError):
    """A file that is not a readable packing file (missing, truncated, corrupted)."""


DIGEST = "sha256"               # the root attribute with the file's digest (file_digest)
DIGEST_TAG = b"roughjam packing digest 1"
# what h5py and the readers raise on a damaged file (RuntimeError: HDF5's errors in a
# dataset's or attribute's metadata; the others: missing or malformed items)
READ_ERRORS = (OSError, RuntimeError, KeyError, ValueError, TypeError, IndexError,
               OverflowError)


def _canonical(v) -> bytes:
    """A value's bytes with its type: text as UTF-8, numbers and arrays as their
    little-endian dtype, shape and raw bytes."""
    if isinstance(v, str):
        return b"str:" + v.encode("utf-8", "surrogatepass")
    if isinstance(v, bytes):
        return b"bytes:" + v
    a = np.asarray(v)
    if a.dtype.kind in "OSU":
        text = "\x00".join(x.decode("utf-8", "surrogateescape") if isinstance(x, bytes) else str(x)
                           for x in a.ravel())
        return f"strs{a.shape}:".encode() + text.encode("utf-8", "surrogatepass")
    a = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))
    return f"{a.dtype.str}{a.shape}:".encode() + a.tobytes()


def file_digest(f: h5py.File) -> str:
    """The SHA-256 digest (hex) of every group, dataset and attribute of ``f`` (the
    ``sha256`` attribute aside): each item's path, kind, attributes by name, and a
    dataset's dtype, shape and bytes, each length-prefixed, in sorted order."""
    h = hashlib.sha256(DIGEST_TAG)

    def frame(data: bytes) -> None:
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)

    items = []
    f.visititems(lambda name, obj: items.append((name, obj)))
    for name, obj in [("", f)] + sorted(items, key=lambda item: item[0]):
        dataset = isinstance(obj, h5py.Dataset)
        frame(f"{'dataset' if dataset else 'group'} /{name}".encode())
        keys = sorted(k for k in obj.attrs if not (obj is f and k == DIGEST))
        frame(str(len(keys)).encode())
        for k in keys:
            frame(k.encode("utf-8", "surrogatepass"))
            frame(_canonical(obj.attrs[k]))
        if dataset:
            frame(_canonical(obj[()]))
    return h.hexdigest()


def _dataset(group, name: str, data) -> None:
    """A dataset with the Fletcher32 checksum (chunked; an empty one needs no checksum)."""
    data = np.asarray(data)
    if data.size:
        group.create_dataset(name, data=data, chunks=data.shape, fletcher32=True)
    else:
        group.create_dataset(name, data=data)


def _write(f: h5py.File, p: Packing) -> None:
    c = p.config
    for name, data in (("positions", c.positions), ("angles", c.angles), ("radii", c.radii)):
        _dataset(f, name, np.asarray(data, dtype=np.float64))
    models.plug(p.surface).write_state(p.surface, f, c, _dataset)
    a = f.attrs
    a.update(p.surface.to_attrs())
    a.update(dict(box_length=c.box_length, max_f=p.surface.max_f, seed=p.seed, status=p.status,
                  reason=p.reason, warnings="\n".join(p.warnings), roughjam_version=__version__,
                  fire_steps=p.fire_steps, lbfgs_evaluations=p.lbfgs_evaluations,
                  md_steps=p.md_steps,
                  steps=p.steps, flips=p.flips, wall_time=p.wall_time))
    a.update(p.params.to_dict())
    a.update({f"fire_{k.name}": getattr(p.fire, k.name) for k in fields(FireParams)})
    a.update({f"lbfgs_{k.name}": getattr(p.lbfgs, k.name) for k in fields(LbfgsParams)})
    a.update({f"md_{k.name}": getattr(p.md, k.name) for k in fields(MdParams)})
    if p.analysis is None:
        return
    _dataset(f, "rattler", p.analysis.rattler)
    g = f.create_group("contacts")
    for name in type(p.analysis.contacts).FIELDS:
        _dataset(g, name, getattr(p.analysis.contacts, name))
    a.update(p.analysis.measurements.to_dict())


def packing_bytes(packing: Packing) -> bytes:
    """The HDF5 file of ``packing``, built in memory."""
    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as f:
        _write(f, packing)
        f.attrs[DIGEST] = file_digest(f)
    return buffer.getvalue()


def save_packing(path: str | os.PathLike, packing: Packing, overwrite: bool = True) -> Path:
    """Write ``packing`` to ``path`` atomically (``files.atomic_write``).

    Raises:
        StorageError: the disk is full or read-only, or the folder not writable; an
            earlier file at ``path`` is kept.
        FileExistsError: ``path`` exists and ``overwrite`` is False.
        TypeError: ``path`` is no path or ``packing`` no Packing.
    """
    checks.kind("path", path, (str, os.PathLike), "a file path (str or os.PathLike)")
    checks.kind("packing", packing, Packing, "a Packing (what rj.jam returns)")
    data = packing_bytes(packing)
    return atomic_write(path, lambda tmp: tmp.write_bytes(data), overwrite, size=len(data))


# Fields added after the first file format, with the value files without them were made with
# (files from before L-BFGS have no lbfgs_* attributes: its defaults, unused by "fire"; nor
# have files from before the rough models' damped MD md_* ones: its defaults, unused; files
# from before the parallel engine were made by the serial one, parallel_from = 0).
LEGACY = {"stop_below_window": False, "minimiser": "fire", "parallel_from": 0}


def _attrs(a, cls, prefix=""):
    out = {}
    for k in fields(cls):
        if prefix + k.name not in a and (k.name in LEGACY or cls in (LbfgsParams, MdParams)):
            out[k.name] = LEGACY.get(k.name, k.default)
            continue
        v = a[prefix + k.name]
        out[k.name] = v.item() if isinstance(v, np.generic) else v
    return cls(**out)


def work_counts(a, minimiser: str) -> dict:
    """fire_steps and lbfgs_evaluations; format 0.1 stored only their sum (fire_iterations)."""
    if "fire_steps" in a:
        return dict(fire_steps=int(a["fire_steps"]), lbfgs_evaluations=int(a["lbfgs_evaluations"]),
                    md_steps=int(a.get("md_steps", 0)))
    total = int(a["fire_iterations"])
    key = "lbfgs_evaluations" if minimiser == "lbfgs" else "fire_steps"
    return {"fire_steps": 0, "lbfgs_evaluations": 0, "md_steps": 0, key: total}


def model_of(attrs):
    """The model of file attributes (``models.from_attrs``)."""
    return models.from_attrs(attrs)


def _open(path):
    """The HDF5 file at ``path`` for reading, or PackingFileError naming it."""
    if not Path(path).exists():
        raise PackingFileError(f"{path} is not a readable packing file (no such file)")
    if not Path(path).is_file():
        raise PackingFileError(f"{path} is not a readable packing file (a folder, not a file)"
                               if Path(path).is_dir() else
                               f"{path} is not a readable packing file (not a regular file)")
    try:
        return h5py.File(path, "r")
    except READ_ERRORS as e:
        raise PackingFileError(f"{path} is not a readable packing file ({_cause(e)})") from None


def _cause(e: Exception) -> str:
    """HDF5's reason in a few words: the text in its parentheses, else the message."""
    text = str(e).strip("'\"").splitlines()[0] if str(e).strip() else ""
    if "(" in text and text.endswith(")"):
        text = text[text.index("(") + 1:-1]
    return text.strip() or type(e).__name__


def _verify(f: h5py.File, path) -> None:
    """Check the file's digest (``file_digest``; reading every dataset also makes HDF5
    check its Fletcher32 checksum).  A file without one (formats 0.1 and 0.2) has its
    datasets read, so that HDF5 checks their checksums."""
    if DIGEST not in f.attrs:
        f.visititems(lambda name, obj: obj[()] if isinstance(obj, h5py.Dataset) else None)
        return
    stored = f.attrs[DIGEST]
    if isinstance(stored, bytes):
        stored = stored.decode("ascii", "replace")
    if not isinstance(stored, str) or stored != file_digest(f):
        raise PackingFileError(f"{path} is not a readable packing file (its SHA-256 digest does "
                               "not match its contents: the file is damaged or was edited)")


@contextlib.contextmanager
def open_verified(path: str | os.PathLike):
    """The packing file at ``path``, open for reading once its digest is verified.

    Any error while opening or reading it in the block (HDF5's included) becomes a
    PackingFileError naming the file.
    """
    try:
        with _open(path) as f:
            _verify(f, path)
            yield f
    except PackingFileError:
        raise
    except READ_ERRORS as e:
        raise PackingFileError(f"{path} is not a readable packing file ({_cause(e)})") from None


def load_packing(path: str | os.PathLike) -> Packing:
    """Read a packing file; the analysis is recomputed from the stored coordinates.

    Raises:
        PackingFileError: the file is missing, not HDF5, truncated, fails its digest or
            checksums or lacks a packing's datasets and attributes; the message names the
            file.
    """
    try:
        return _load(path)
    except PackingFileError:
        raise
    except READ_ERRORS as e:
        raise PackingFileError(f"{path} is not a readable packing file ({_cause(e)})") from None


def _load(path) -> Packing:
    with open_verified(path) as f:
        a = f.attrs
        surface = model_of(a)
        config = models.plug(surface).read_state(
            surface, f, Configuration(f["positions"][()], f["angles"][()], f["radii"][()],
                                      float(a["box_length"])))
        params = _attrs(a, JamParams)
        fire = _attrs(a, FireParams, "fire_")
        lbfgs = _attrs(a, LbfgsParams, "lbfgs_")
        md = _attrs(a, MdParams, "md_")
        status, seed = str(a["status"]), int(a["seed"])
        extra = dict(reason=str(a["reason"]), steps=int(a["steps"]), flips=int(a["flips"]),
                     wall_time=float(a["wall_time"]),
                     warnings=tuple(w for w in str(a["warnings"]).split("\n") if w),
                     **work_counts(a, params.minimiser))
    analysis = (analyse_packing(config, surface, params.rattler_threshold)
                if status == "jammed" else None)
    return Packing(config, surface, params, seed, status, analysis=analysis, fire=fire,
                   lbfgs=lbfgs, md=md, **extra)


def stored_params(path: str | os.PathLike) -> JamParams:
    """The protocol parameters a packing file was made with (PackingFileError if unreadable
    or if it fails its digest)."""
    with open_verified(path) as f:
        return _attrs(f.attrs, JamParams)


def stored_md(path: str | os.PathLike) -> MdParams:
    """The damped MD's parameters a packing file was made with (its defaults for files
    without ``md_*`` attributes; PackingFileError if unreadable)."""
    with open_verified(path) as f:
        return _attrs(f.attrs, MdParams, "md_")


def stored_measurements(path: str | os.PathLike) -> Measurements:
    """The measurements as written in the file (not recomputed; the digest verified)."""
    with open_verified(path) as f:
        return _attrs(f.attrs, Measurements)


def stored_status(path: str | os.PathLike) -> str:
    """The status ("jammed" or "failed") written in a packing file (the digest verified)."""
    with open_verified(path) as f:
        return str(f.attrs["status"])
