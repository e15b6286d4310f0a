"""Packings and jamming trajectories in files that OVITO, HOOMD's GSD, freud and ASE read.

GSD (``gsd.hoomd``, HOOMD's schema, single precision as HOOMD writes it):
  configuration/dimensions = 2, configuration/box = (L, L, 0, 0, 0, 0)  (a 2D box)
  particles/position    (N, 3) float32: wrapped x_i - L/2 (HOOMD's box is centred), z = 0
  particles/orientation (N, 4) float32: (cos(u_i/2), 0, 0, sin(u_i/2)), rotation by u_i about z
  particles/diameter    (N,) float32: 2 R_i
  particles/types = ["L", "S"], particles/typeid: 0 for R_i > min R (large), 1 for min R
  particles/type_shapes: per type a "Polygon" (counterclockwise vertices, rounding_radius 0)
      tracing the outline (1 - f(a)) (cos a, sin a) in the particle's frame and in units
      of its radius: OVITO scales a GSD shape by each particle's Radius (diameter / 2) and
      turns it by its orientation (``shape_vertices``: a circle where max f < 2e-3)
  bonds/types = ["contact", "mobilised"], bonds/group (C, 2) uint32: the pairs (i, j) in
      contact (h_ij < 0: the only true contacts), bonds/typeid 1 for a fully mobilised contact
  log/bonds/f_n, f_t, force_ratio (|f_t / (mu f_n)|) float64 and mobilised uint8, in bond
      order: OVITO reads log/bonds/* as bond properties
  log/particles/rattler uint8 and log/particles/roughjam/angle float64 (the exact u_i):
      OVITO reads log/particles/* as particle properties (``rattler``, ``roughjam_angle``)
  log/roughjam/...  float64: the model's parameters (``to_attrs``), max_f and
      model_id (``models.model_id``: 0 triangle, 1 sine, 2 coulomb), seed, status
      (0 jammed, 1 failed), phi and every measurement of a jammed packing (global
      attributes in OVITO).

Extended XYZ (``ase.io.write``, format "extxyz"): Lattice (L, L, 2 max R_i rows: a cell of
non-zero volume, so that OVITO's analyses accept it, with z = 0 in its bottom face),
pbc="T T F", columns type (S or L: the first, species-like column), pos (x_i in [0, L),
z = 0), radius (R_i), angle (u_i), rattler; the surface and measurements as comment-line
keys.  ASE cannot hold "S" and "L" as chemical symbols, so it reads them into the array
"type" with every chemical symbol "X"; OVITO reads the column "type" as its particle
types, in the order of their names (L, S), the order of the GSD's types.

``GsdTrajectory`` is an observer for ``protocol.jam`` that writes a frame at the start,
every ``every`` compression steps, at every flip of dphi and at the end.
"""
from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .files import StorageError, atomic_path

if TYPE_CHECKING:
    from .model import Configuration
    from .protocol import Packing

TYPES = ("L", "S")            # alphabetical: the order OVITO gives the XYZ types
BOND_TYPES = ("contact", "mobilised")
FORMATS = ("gsd", "xyz")
EVENTS = ("start", "step", "flip", "end")
MEASURED = ("phi_J", "z_J", "n_m", "n_rattlers", "n_contacts", "n_mobilised", "pressure",
            "energy_per_particle", "max_residual")


# ---------------------------------------------------------------- the surface (engine calls)


def surface_record(surface) -> dict:
    """The model's numeric parameters (``to_attrs``), max f and model_id, the model's
    index in ``models.MODELS`` (0 triangle, 1 sine, 2 coulomb), for GSD's numeric log."""
    from .models import model_id

    attrs = surface.to_attrs()
    attrs.pop("model")
    return dict(attrs, max_f=float(surface.max_f), model_id=model_id(surface))


def current_contacts(config: Configuration, surface):
    """The contacts of a configuration (the model's ``contacts``)."""
    from .models import contacts

    return contacts(surface, config)


# ---------------------------------------------------------------- GSD


SHAPE_VERTICES = 512           # the most vertices of a type's polygon (particles/type_shapes)


def typeid(radii: np.ndarray) -> np.ndarray:
    """Indices into ``TYPES``: 0 (L) for the radii above the smallest, 1 (S) for the smallest."""
    return (radii == radii.min()).astype(np.uint32)


def shape_vertices(surface) -> np.ndarray:
    """(M, 2) counterclockwise vertices of the outline (1 - f(a)) (cos a, sin a) of a
    particle of unit radius in its own frame (``draw.body_outline``, at most
    ``SHAPE_VERTICES``; a circle of 96 vertices where max f < 2e-3)."""
    from .draw import body_outline

    return body_outline(surface, max_vertices=SHAPE_VERTICES)


def type_shapes(surface) -> list[dict]:
    """HOOMD's shape of each of ``TYPES``: {"type": "Polygon", "rounding_radius": 0,
    "vertices": [[x, y], ...]} in units of the particle's radius (gsd's
    particles/type_shapes; OVITO multiplies it by each particle's Radius)."""
    vertices = shape_vertices(surface).tolist()
    return [{"type": "Polygon", "rounding_radius": 0.0, "vertices": vertices} for _ in TYPES]


def force_ratio(ct, surface) -> np.ndarray:
    """|f_t / (mu f_n)| of each contact, mu = ``surface.max_slope`` (0 where mu f_n = 0)."""
    scale = surface.max_slope * np.asarray(ct.f_n, dtype=np.float64)
    safe = np.where(scale > 0, scale, 1.0)
    return np.where(scale > 0, np.abs(ct.f_t) / safe, 0.0)


def quaternion(angles: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions (w, x, y, z) of rotations by u_i about the z axis."""
    q = np.zeros((len(angles), 4))
    q[:, 0] = np.cos(0.5 * angles)
    q[:, 3] = np.sin(0.5 * angles)
    return q


def gsd_frame(config: Configuration, step: int = 0, ct=None, log: dict | None = None,
              surface=None, rattler: np.ndarray | None = None):
    """One ``gsd.hoomd.Frame`` of a configuration.

    ``ct`` (the model's contacts) become bonds with the bond properties f_n, f_t,
    force_ratio and mobilised (``force_ratio`` needs ``surface``); ``surface`` adds the
    type shapes; ``rattler`` (N,) bool the particle property rattler; ``log`` entries go
    to log/roughjam/<name>.
    """
    import gsd.hoomd

    L = config.box_length
    frame = gsd.hoomd.Frame()
    frame.configuration.step = int(step)
    frame.configuration.dimensions = 2
    frame.configuration.box = [L, L, 0.0, 0.0, 0.0, 0.0]
    p = frame.particles
    p.N = config.N
    p.types = list(TYPES)
    p.typeid = typeid(config.radii)
    p.position = np.c_[np.mod(config.positions, L) - 0.5 * L, np.zeros(config.N)]
    p.orientation = quaternion(config.angles)
    p.diameter = 2.0 * config.radii
    if surface is not None:
        p.type_shapes = type_shapes(surface)
    if ct is not None:
        frame.bonds.N = len(ct)
        frame.bonds.types = list(BOND_TYPES)
        frame.bonds.typeid = ct.mobilised.astype(np.uint32)
        frame.bonds.group = np.c_[ct.i, ct.j].astype(np.uint32)
    frame.log = {"particles/roughjam/angle": np.asarray(config.angles, dtype=np.float64)}
    if rattler is not None:
        frame.log["particles/rattler"] = np.asarray(rattler, dtype=np.uint8)
    if ct is not None:
        frame.log["bonds/f_n"] = np.ascontiguousarray(ct.f_n, dtype=np.float64)
        frame.log["bonds/f_t"] = np.ascontiguousarray(ct.f_t, dtype=np.float64)
        if surface is not None:
            frame.log["bonds/force_ratio"] = force_ratio(ct, surface)
        frame.log["bonds/mobilised"] = np.asarray(ct.mobilised, dtype=np.uint8)
    for k, v in (log or {}).items():
        exact = isinstance(v, (int, np.integer)) and not isinstance(v, bool)
        frame.log[f"roughjam/{k}"] = np.atleast_1d(np.asarray(v, np.int64 if exact else np.float64))
    return frame


def packing_log(packing: Packing) -> dict:
    """The surface, seed, status and measurements of a packing, as numbers."""
    out = surface_record(packing.surface)
    out.update(seed=packing.seed, status=0 if packing.jammed else 1, phi=packing.config.phi,
               steps=packing.steps, flips=packing.flips)
    if packing.analysis is not None:
        m = packing.analysis.measurements.to_dict()
        out.update({k: m[k] for k in MEASURED})
    return out


def write_gsd(packing: Packing, path: str | os.PathLike) -> Path:
    """Write one packing as a one-frame GSD file (HOOMD schema), atomically."""
    import gsd.hoomd

    a = packing.analysis
    rattler = a.rattler if a is not None else np.zeros(packing.config.N, dtype=bool)
    frame = gsd_frame(packing.config, packing.steps, None if a is None else a.contacts,
                      packing_log(packing), packing.surface, rattler)
    path = Path(path)
    with atomic_path(path) as tmp:
        with gsd.hoomd.open(tmp, mode="w") as f:
            f.append(frame)
    return path


# ---------------------------------------------------------------- extended XYZ


def xyz_atoms(packing: Packing):
    """An ``ase.Atoms`` of a packing with the arrays type, radius, angle, rattler."""
    from ase import Atoms

    c = packing.config
    L = c.box_length
    atoms = Atoms(numbers=np.zeros(c.N, dtype=int),
                  positions=np.c_[np.mod(c.positions, L), np.zeros(c.N)],
                  cell=[[L, 0, 0], [0, L, 0], [0, 0, 2.0 * float(c.radii.max())]],
                  pbc=[True, True, False])
    atoms.new_array("type", np.array(TYPES)[typeid(c.radii)])
    atoms.new_array("radius", np.asarray(c.radii, dtype=np.float64))
    atoms.new_array("angle", np.asarray(c.angles, dtype=np.float64))
    rattler = (packing.analysis.rattler if packing.analysis is not None
               else np.zeros(c.N, dtype=bool))
    atoms.new_array("rattler", rattler.astype(bool))
    atoms.info.update(packing_log(packing))
    atoms.info["status"] = packing.status
    atoms.info["model"] = packing.surface.key
    return atoms


def write_xyz(packing: Packing, path: str | os.PathLike) -> Path:
    """Write one packing as extended XYZ through ASE, atomically."""
    import ase.io

    path = Path(path)
    with atomic_path(path) as tmp:
        ase.io.write(tmp, xyz_atoms(packing), format="extxyz",
                     columns=["type", "positions", "radius", "angle", "rattler"])
    return path


def export(packing: Packing, path: str | os.PathLike) -> Path:
    """Write ``packing`` in the format of the extension of ``path`` (.gsd or .xyz); a
    model without the capability "export" is refused (``models.ModelError``)."""
    from .models import require

    fmt = Path(path).suffix[1:].lower()
    if fmt not in FORMATS:
        raise ValueError(f"output extension must be .gsd or .xyz (got {Path(path).name!r})")
    require(packing.surface, "export")
    return (write_gsd if fmt == "gsd" else write_xyz)(packing, path)


# ---------------------------------------------------------------- trajectories


class GsdTrajectory:
    """Observer for ``protocol.jam`` writing the approach to jamming as a GSD file.

    A frame is written at "start" (the relaxed random start), at every "step"
    whose number is a multiple of ``every``, at every "flip" (unless that step's
    frame was just written) and at "end", so a jam of S steps with F flips gives
    2 + |{s <= S : s % every == 0 or dphi flips at s}| frames.  Each frame's log
    holds phi, energy_per_particle, step, flips and the event (0 start, 1 step,
    2 flip, 3 end); with a ``surface`` the current contacts are the bonds.

    The file is written under a temporary name and renamed into place at "end"
    (or by ``close``), so an interrupted jam leaves no trajectory behind.  A write that
    fails (a full disk) never stops the jam: the trajectory is abandoned and ``error``
    holds the StorageError to report.  As a context manager it closes the file on
    success and abandons it on an exception.
    """

    def __init__(self, path: str | os.PathLike, every: int = 1, surface=None):
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
            raise ValueError(f"every must be an integer >= 1 (got {every!r})")
        self.path, self.every, self.surface = Path(path), int(every), surface
        self.frames = 0
        self.error = None
        self._last_step = None
        self._open = None          # ExitStack holding the temporary file and the GSD writer
        self._file = None

    def __enter__(self):
        return self

    def __exit__(self, kind, value, trace):
        if kind is None:
            self.close()
        else:
            self.abandon()

    def __call__(self, event: str, config: Configuration, info: dict) -> None:
        if event not in EVENTS:
            raise ValueError(f"event must be one of {', '.join(EVENTS)} (got {event!r})")
        step = int(info.get("step", 0))
        if self.error is not None or (event == "step" and step % self.every):
            return
        if event == "flip" and self._last_step == step:
            return
        try:
            self._write(event, config, info, step)
            if event == "end":
                self.close()
        except OSError as e:
            self.abandon()
            self.error = e if isinstance(e, StorageError) else StorageError(
                self.path, e.strerror or str(e), e.errno)

    def _write(self, event, config, info, step) -> None:
        import gsd.hoomd

        if self._file is None:
            self._open = contextlib.ExitStack()
            tmp = self._open.enter_context(atomic_path(self.path))
            self._file = self._open.enter_context(gsd.hoomd.open(tmp, mode="w"))
        ct = current_contacts(config, self.surface) if self.surface is not None else None
        log = dict(phi=info.get("phi", config.phi),
                   energy_per_particle=info.get("energy_per_particle", np.nan),
                   step=step, flips=info.get("flips", 0), event=EVENTS.index(event))
        self._file.append(gsd_frame(config, step, ct, log, self.surface))
        self._last_step = step
        self.frames += 1

    def close(self) -> None:
        """Finish the file and rename it into place (nothing happens if no frame was written)."""
        if self._open is not None:
            self._open.close()
        self._open = self._file = None

    def abandon(self) -> None:
        """Close and delete the temporary file (an interrupted jam); no-op once closed."""
        if self._open is not None:
            err = KeyboardInterrupt()
            try:
                self._open.__exit__(type(err), err, None)
            except BaseException:       # the interrupt handed back, or a failing close
                pass
        self._open = self._file = None
