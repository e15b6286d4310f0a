"""One self-describing HDF5 file per packing, written atomically.

Layout (float64 throughout):
  /positions (N, 2), /angles (N,), /radii (N,), /rattler (N,) bool
  /contacts/{i, j, h, omega, f_n, f_t, mobilised}
  root attributes: box_length, n, mu, eps, max_f, seed, N, status, reason,
  warnings, roughjam_version, fire_iterations, steps, flips, wall_time, every
  JamParams field (N, dphi, minimiser, ...), every FireParams field as fire_<name>,
  every LbfgsParams field as lbfgs_<name>, and every measurement (phi_J, z_J, n_m, n_rattlers, ...) of a jammed packing.

The file is written under a temporary name in the target folder and renamed
into place, so a killed run never leaves a file that loads as a result.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import fields
from pathlib import Path

import h5py
import numpy as np

from . import __version__
from .analysis import Measurements, analyse
from .lbfgs import LbfgsParams
from .minimiser import FireParams
from .model import Configuration, Surface
from .protocol import JamParams, Packing

CONTACT_FIELDS = ("i", "j", "h", "omega", "f_n", "f_t", "mobilised")


def _write(f: h5py.File, p: Packing) -> None:
    c = p.config
    for name, data in (("positions", c.positions), ("angles", c.angles), ("radii", c.radii)):
        f.create_dataset(name, data=np.asarray(data, dtype=np.float64))
    a = f.attrs
    a.update(dict(box_length=c.box_length, n=p.surface.n, mu=p.surface.mu, eps=p.surface.eps,
                  max_f=p.surface.max_f, seed=p.seed, status=p.status, reason=p.reason,
                  warnings="\n".join(p.warnings), roughjam_version=__version__,
                  fire_iterations=p.fire_iterations, steps=p.steps, flips=p.flips,
                  wall_time=p.wall_time))
    a.update(p.params.to_dict())
    a.update({f"fire_{k.name}": getattr(p.fire, k.name) for k in fields(FireParams)})
    a.update({f"lbfgs_{k.name}": getattr(p.lbfgs, k.name) for k in fields(LbfgsParams)})
    if p.analysis is None:
        return
    f.create_dataset("rattler", data=p.analysis.rattler)
    g = f.create_group("contacts")
    for name in CONTACT_FIELDS:
        g.create_dataset(name, data=getattr(p.analysis.contacts, name))
    a.update(p.analysis.measurements.to_dict())


def save_packing(path: str | os.PathLike, packing: Packing) -> Path:
    """Write ``packing`` to ``path`` atomically (temporary file, fsync, rename)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        with h5py.File(tmp, "w") as f:
            _write(f, packing)
            f.flush()
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


# Fields added after the first file format, with the value files without them were made with
# (files from before L-BFGS have no lbfgs_* attributes: its defaults, unused by "fire").
LEGACY = {"stop_below_window": False, "minimiser": "fire"}


def _attrs(a, cls, prefix=""):
    out = {}
    for k in fields(cls):
        if prefix + k.name not in a and (k.name in LEGACY or cls is LbfgsParams):
            out[k.name] = LEGACY.get(k.name, k.default)
            continue
        v = a[prefix + k.name]
        out[k.name] = v.item() if isinstance(v, np.generic) else v
    return cls(**out)


def load_packing(path: str | os.PathLike) -> Packing:
    """Read a packing file; the analysis is recomputed from the stored coordinates."""
    with h5py.File(path, "r") as f:
        a = f.attrs
        config = Configuration(f["positions"][()], f["angles"][()], f["radii"][()],
                               float(a["box_length"]))
        surface = Surface(n=int(a["n"]), mu=float(a["mu"]), eps=float(a["eps"]))
        params = _attrs(a, JamParams)
        fire = _attrs(a, FireParams, "fire_")
        lbfgs = _attrs(a, LbfgsParams, "lbfgs_")
        status, seed = str(a["status"]), int(a["seed"])
        extra = dict(reason=str(a["reason"]), fire_iterations=int(a["fire_iterations"]),
                     steps=int(a["steps"]), flips=int(a["flips"]),
                     wall_time=float(a["wall_time"]),
                     warnings=tuple(w for w in str(a["warnings"]).split("\n") if w))
    analysis = analyse(config, surface, params.rattler_threshold) if status == "jammed" else None
    return Packing(config, surface, params, seed, status, analysis=analysis, fire=fire,
                   lbfgs=lbfgs, **extra)


def stored_params(path: str | os.PathLike) -> JamParams:
    """The protocol parameters a packing file was made with."""
    with h5py.File(path, "r") as f:
        return _attrs(f.attrs, JamParams)


def stored_measurements(path: str | os.PathLike) -> Measurements:
    """The measurements as written in the file (not recomputed)."""
    with h5py.File(path, "r") as f:
        return _attrs(f.attrs, Measurements)
