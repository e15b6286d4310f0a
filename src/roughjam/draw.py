"""Pictures of one packing: particles, their rough outlines and the contact-force network.

``draw_packing`` draws on a matplotlib Axes (a new ``Figure`` when none is given, no
pyplot state) with one collection per kind of object:

  particles  -- a PolyCollection of outlines: the reference disk of radius R_i,
                or, where the roughness is visible, the curve
                r(phi) = R_i (1 - f(phi - u_i)) around x_i.  This is an illustration
                of the pair model, not a particle shape: the model's
                h_ij = |x_i - x_j| - (R_i + R_j)(1 - f(omega_ij)) is defined per pair,
                and the curve is the surface that a point probe (R_j -> 0) touches.
                Small and large disks in two shades, rattlers hollow with dashed grey
                edges, periodic images of disks crossing the box edge paler.
  angle ticks -- a LineCollection of short radial ticks at angle u_i.
  forces     -- a LineCollection with one segment per contact from x_i to the image
                of x_j nearest to it, width proportional to f_n, coloured by
                |f_t / (mu f_n)| (from 0 to the largest value of a contact that is not
                mobilised, at least 1; see ``force_colours``), fully mobilised contacts
                (|f'| = mu) in
                ``MOBILISED_COLOUR``; a second collection ("force-images") repeats
                the segments that leave the box from the other side.
  mobilised  -- a dot at the contact point of each mobilised contact (so that weak
                ones show), on its segment and on its wrapped copy.
  box        -- the periodic box [0, L]^2.
  key        -- a legend (gid "key") of what is drawn: small and large disks, rattlers,
                periodic images, contact lines (width proportional to f_n) and
                mobilised contacts; the axes are labelled x and y, in the units of the
                radii (R_S, R_L).

Collections carry ``gid`` labels ("particles", "particle-images", "angles",
"forces", "force-images", "mobilised", "box") so that they can be found on the Axes.
The Figure is a ``PackingFigure``: a matplotlib Figure that Jupyter shows as a PNG
without pyplot or ``%matplotlib inline``.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import Normalize, to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from .model import Configuration

MOBILISED_COLOUR = "#d62728"
FORCE_CMAP = "viridis"
FACE_SMALL, FACE_LARGE = "#dedede", "#c4c4c4"
EDGE = "#505050"
RATTLER_EDGE = "0.55"
IMAGE_ALPHA = 0.45
MAX_FORCE_WIDTH = 4.0         # points, for the largest f_n
VISIBLE_ROUGHNESS = 2e-3      # max f below this: outlines drawn as circles
CIRCLE_VERTICES = 96
MAX_VERTICES = 4096
VERTICES_PER_PERIOD = 48


# ---------------------------------------------------------------- the surface (engine calls)


def profile(surface, theta: np.ndarray) -> np.ndarray:
    """f(theta) of the packing's surface, shape of theta (dimensionless)."""
    return surface.f(theta)[0]


def surface_label(surface) -> str:
    """``Surface.label``, or 'smooth disks' at mu = 0."""
    return "smooth disks" if surface.smooth else surface.label


# ---------------------------------------------------------------- geometry


def wrapped(config: Configuration) -> np.ndarray:
    """Centres (N, 2) folded into the box [0, L)^2."""
    return np.mod(config.positions, config.box_length)


def body_outline(surface, max_vertices: int = MAX_VERTICES) -> np.ndarray:
    """(M, 2) outline of a unit disk in its own frame: (1 - f(a)) (cos a, sin a), counterclockwise.

    Where the roughness is visible (max f >= VISIBLE_ROUGHNESS), M gives every period of
    f about ``VERTICES_PER_PERIOD`` vertices, the period estimated from the contract as
    2 pi max f / max f' (exact for a sine, within 2 for the triangle), at least 512 and at
    most ``max_vertices``; otherwise the unit circle (``CIRCLE_VERTICES``).
    """
    if surface.smooth or surface.max_f < VISIBLE_ROUGHNESS:
        a = np.linspace(0.0, 2.0 * np.pi, CIRCLE_VERTICES, endpoint=False)
        return np.stack([np.cos(a), np.sin(a)], axis=1)
    periods = surface.max_slope / surface.max_f
    vertices = int(min(max_vertices, max(512, VERTICES_PER_PERIOD * math.ceil(periods))))
    a = np.linspace(0.0, 2.0 * np.pi, vertices, endpoint=False)
    r = 1.0 - profile(surface, a)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def outlines(centres: np.ndarray, angles: np.ndarray, radii: np.ndarray,
             body: np.ndarray) -> np.ndarray:
    """(N, M, 2) outlines: body outline rotated by u_i, scaled by R_i, moved to x_i."""
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    x = c * body[None, :, 0] - s * body[None, :, 1]
    y = s * body[None, :, 0] + c * body[None, :, 1]
    return centres[:, None, :] + radii[:, None, None] * np.stack([x, y], axis=2)


def image_shifts(centres: np.ndarray, reach: np.ndarray, L: float):
    """Periodic images of the disks that cross the box edge.

    ``reach`` (N,) is each disk's largest radius.  Returns (index (M,), shift (M, 2)):
    disk index[k] is drawn again at centres[index[k]] + shift[k].
    """
    low = centres - reach[:, None] < 0.0
    high = centres + reach[:, None] > L
    sx = np.where(low[:, 0], L, np.where(high[:, 0], -L, 0.0))
    sy = np.where(low[:, 1], L, np.where(high[:, 1], -L, 0.0))
    in_x, in_y = sx != 0, sy != 0
    index, shift = [], []
    for crosses, dx, dy in ((in_x, 1, 0), (in_y, 0, 1), (in_x & in_y, 1, 1)):   # edges, corner
        sel = np.flatnonzero(crosses)
        index.append(sel)
        shift.append(np.stack([sx[sel] * dx, sy[sel] * dy], axis=1))
    return np.concatenate(index), np.concatenate(shift)


def contact_segments(centres: np.ndarray, i: np.ndarray, j: np.ndarray, L: float):
    """Segments (C, 2, 2) from x_i to the nearest image of x_j, and their wrapped copies.

    Returns (segments, image_index, image_segments): a segment whose far end leaves
    the box is drawn once more ending at x_j itself (image_segments[k] repeats
    contact image_index[k]).
    """
    d = centres[j] - centres[i]
    d -= L * np.round(d / L)
    seg = np.stack([centres[i], centres[i] + d], axis=1)
    out = np.any((seg[:, 1] < 0.0) | (seg[:, 1] > L), axis=1)
    idx = np.flatnonzero(out)
    img = np.stack([centres[j[idx]] - d[idx], centres[j[idx]]], axis=1)
    return seg, idx, img


# ---------------------------------------------------------------- colours


def force_colours(ratio: np.ndarray, mobilised: np.ndarray):
    """(values, cmap, norm) colouring |f_t / (mu f_n)|, the mobilised contacts apart.

    The norm runs from 0 to the largest ratio of a contact that is not mobilised, at
    least 1: the ratio is (R_i + R_j) |f'(omega)| / (r mu), and r = (R_i + R_j)(1 - f)
    at contact lets it exceed 1 by up to about max f (0.13 at n = 10, mu = 1) while
    |f'| < mu.  Mobilised contacts (|f'| = mu) get values above the norm, hence the
    colour map's 'over' colour, ``MOBILISED_COLOUR``; no other contact gets it.
    """
    free = ratio[~mobilised]
    top = max(1.0, float(free.max())) if free.size else 1.0
    values = np.where(mobilised, 2.0 * top, ratio)
    cmap = colormaps[FORCE_CMAP].with_extremes(over=MOBILISED_COLOUR)
    return values, cmap, Normalize(0.0, top)


def particle_faces(radii: np.ndarray, rattler: np.ndarray):
    """Face and edge colours (N, 4): small/large shades; rattlers hollow with grey edges."""
    face = np.where((radii > radii.min())[:, None], to_rgba(FACE_LARGE), to_rgba(FACE_SMALL))
    edge = np.tile(to_rgba(EDGE), (len(radii), 1))
    face[rattler] = (1.0, 1.0, 1.0, 0.0)
    edge[rattler] = to_rgba(RATTLER_EDGE)
    return face, edge


# ---------------------------------------------------------------- drawing


class PackingFigure(Figure):
    """A matplotlib Figure that shows itself in Jupyter (``_repr_png_``), no pyplot needed."""

    def _repr_png_(self) -> bytes:
        import io

        buffer = io.BytesIO()
        self.savefig(buffer, format="png", dpi=REPR_DPI)
        return buffer.getvalue()


REPR_DPI = 80


@dataclass(frozen=True)
class Region:
    """A zoom window [x0, x1] x [y0, y1] in box units (x0 < x1, y0 < y1)."""

    x0: float
    x1: float
    y0: float
    y1: float

    def __post_init__(self):
        for name in ("x0", "x1", "y0", "y1"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"region {name} must be finite (got {getattr(self, name)})")
        if not (self.x0 < self.x1 and self.y0 < self.y1):
            raise ValueError(f"region must have x0 < x1 and y0 < y1 (got {self.x0:g}, "
                             f"{self.x1:g}, {self.y0:g}, {self.y1:g})")


def _draw_particles(ax, packing: Packing, centres, rattler, body) -> None:
    c = packing.config
    face, edge = particle_faces(c.radii, rattler)
    poly = outlines(centres, c.angles, c.radii, body)
    dashes = [(0, (2.0, 1.5)) if r else "solid" for r in rattler]
    ax.add_collection(PolyCollection(poly, facecolors=face, edgecolors=edge, linewidths=0.6,
                                     linestyles=dashes, zorder=1, gid="particles"))
    reach = c.radii * float(np.max(np.hypot(body[:, 0], body[:, 1])))
    idx, shift = image_shifts(centres, reach, c.box_length)
    faded = face[idx].copy()
    faded[:, 3] *= IMAGE_ALPHA
    edges = edge[idx].copy()
    edges[:, 3] *= IMAGE_ALPHA
    ax.add_collection(PolyCollection(poly[idx] + shift[:, None, :], facecolors=faded,
                                     edgecolors=edges, linewidths=0.6,
                                     linestyles=[dashes[k] for k in idx], zorder=1,
                                     gid="particle-images"))
    tick = np.stack([np.cos(c.angles), np.sin(c.angles)], axis=1) * c.radii[:, None]
    ticks = np.stack([centres + 0.55 * tick, centres + 0.95 * tick], axis=1)
    ax.add_collection(LineCollection(np.concatenate([ticks, ticks[idx] + shift[:, None, :]]),
                                     colors=EDGE, linewidths=0.7, zorder=2, gid="angles"))


def _draw_forces(ax, packing: Packing, centres) -> ScalarMappable | None:
    """The force network; returns the mappable for the colour bar (None on smooth disks)."""
    ct, c, surface = packing.analysis.contacts, packing.config, packing.surface
    seg, idx, img = contact_segments(centres, ct.i, ct.j, c.box_length)
    top = float(ct.f_n.max()) if len(ct) else 1.0
    width = MAX_FORCE_WIDTH * ct.f_n / top
    kw = dict(capstyle="round", zorder=3)
    if surface.smooth:
        lines = LineCollection(seg, linewidths=width, colors="k", gid="forces", **kw)
        ax.add_collection(lines)
        ax.add_collection(LineCollection(img, linewidths=width[idx], colors="k",
                                         gid="force-images", **kw))
        return None
    ratio = np.abs(ct.f_t / (surface.max_slope * ct.f_n))
    values, cmap, norm = force_colours(ratio, ct.mobilised)
    for segments, v, w, gid in ((seg, values, width, "forces"),
                                (img, values[idx], width[idx], "force-images")):
        lines = LineCollection(segments, linewidths=w, cmap=cmap, norm=norm, gid=gid, **kw)
        lines.set_array(v)
        ax.add_collection(lines)
    _mark_mobilised(ax, packing, seg, idx, img)
    return ScalarMappable(norm=norm, cmap=cmap)


def _mark_mobilised(ax, packing: Packing, seg, idx, img) -> None:
    """A dot at the contact point, R_i / (R_i + R_j) of the way from x_i to x_j, of each
    mobilised contact (on its segment and on its wrapped copy), so that weak ones show."""
    ct, R = packing.analysis.contacts, packing.config.radii
    s = (R[ct.i] / (R[ct.i] + R[ct.j]))[:, None]
    points = seg[:, 0] + s * (seg[:, 1] - seg[:, 0])
    copies = img[:, 0] + s[idx] * (img[:, 1] - img[:, 0])
    points = np.concatenate([points[ct.mobilised], copies[ct.mobilised[idx]]])
    ax.scatter(points[:, 0], points[:, 1], s=14, c=MOBILISED_COLOUR, edgecolors="white",
               linewidths=0.4, zorder=5, gid="mobilised")


def title(packing: Packing) -> str:
    """Surface, N and seed; phi_J, z_J, n_m of a jammed packing (else its status)."""
    head = f"{surface_label(packing.surface)}, $N = {packing.config.N}$, seed {packing.seed}"
    if packing.analysis is None:
        return f"{head}\n{packing.status}, $\\varphi = {packing.config.phi:.4f}$"
    m = packing.analysis.measurements
    return (f"{head}\n$\\varphi_J = {m.phi_J:.4f}$, $z_J = {m.z_J:.3f}$, "
            f"$n_m = {m.n_m:.3f}$")


def key_handles(packing: Packing, rattler, images: bool, forces: bool, outlines: bool):
    """Legend handles of what ``draw_packing`` draws (only the kinds present)."""
    handles = []
    if outlines:
        handles += [Patch(facecolor=FACE_SMALL, edgecolor=EDGE, label="small disk"),
                    Patch(facecolor=FACE_LARGE, edgecolor=EDGE, label="large disk")]
        if rattler.any():
            handles.append(Patch(facecolor="none", edgecolor=RATTLER_EDGE, linestyle=(0, (2, 1.5)),
                                 label="rattler"))
        if images:
            handles.append(Patch(facecolor=FACE_LARGE, edgecolor=EDGE, alpha=IMAGE_ALPHA,
                                 label="periodic image"))
    if forces and packing.analysis is not None and len(packing.analysis.contacts):
        top = float(packing.analysis.contacts.f_n.max())
        colour = "k" if packing.surface.smooth else colormaps[FORCE_CMAP](0.5)
        handles.append(Line2D([], [], color=colour, linewidth=MAX_FORCE_WIDTH,
                              label=f"contact, width $\\propto f_n$ (max {top:.2g})"))
        if packing.analysis.contacts.mobilised.any():
            handles.append(Line2D([], [], color=MOBILISED_COLOUR, marker="o", linestyle="none",
                                  markeredgecolor="white", label="mobilised contact"))
    return handles


def axis_labels(packing: Packing) -> tuple[str, str]:
    """x and y labels: lengths in the units of the radii."""
    R = packing.config.radii
    unit = f"units with $R_S = {R.min():g}$" + (f", $R_L = {R.max():g}$" if R.max() > R.min()
                                                else "")
    return f"$x$ ({unit})", "$y$"


def draw_packing(packing: Packing, ax=None, *, forces: bool = True, outlines: bool = True,
                 region: Region | tuple | None = None, colorbar: bool = True,
                 show_title: bool = True, key: bool = True):
    """Draw a packing on ``ax`` (a new 6 x 6 inch ``PackingFigure``'s Axes when None); return ax.

    Args:
        packing: a ``protocol.Packing`` (``storage.load_packing``); the force network
            needs its analysis (a jammed packing), else only particles are drawn.
        forces: draw the contact-force network.
        outlines: draw the particles (outlines, angle ticks, images).
        region: (x0, x1, y0, y1) zoom window in box units; default the box plus the
            largest radius on each side.
        colorbar: add a colour bar of |f_t / (mu f_n)| (rough surfaces, with forces).
        show_title: title with the surface, N, seed, phi_J, z_J and n_m.
        key: a legend below the box of the kinds of objects drawn.
    """
    if ax is None:
        ax = PackingFigure(figsize=(6.0, 6.0), layout="constrained").subplots()
    c = packing.config
    L = c.box_length
    centres = wrapped(c)
    rattler = (packing.analysis.rattler if packing.analysis is not None
               else np.zeros(c.N, dtype=bool))
    body = body_outline(packing.surface)
    if outlines:
        _draw_particles(ax, packing, centres, rattler, body)
    mappable = None
    if forces and packing.analysis is not None:
        mappable = _draw_forces(ax, packing, centres)
    ax.add_collection(LineCollection([[(0, 0), (L, 0), (L, L), (0, L), (0, 0)]], colors="k",
                                     linewidths=1.0, zorder=4, gid="box"))
    margin = float(c.radii.max()) * 1.15
    if region is None:
        region = Region(-margin, L + margin, -margin, L + margin)
    r = region if isinstance(region, Region) else Region(*region)
    ax.set_xlim(r.x0, r.x1)
    ax.set_ylim(r.y0, r.y1)
    ax.set_aspect("equal")
    ax.tick_params(labelsize="small")
    xlabel, ylabel = axis_labels(packing)
    ax.set_xlabel(xlabel, fontsize="small")
    ax.set_ylabel(ylabel, fontsize="small")
    if key:
        images = outlines and any(cl.get_gid() == "particle-images" and len(cl.get_paths())
                                  for cl in ax.collections)
        handles = key_handles(packing, rattler, images, forces, outlines)
        if handles:
            legend = ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.1),
                               ncols=3, fontsize="x-small", frameon=False)
            legend.set_gid("key")
    if show_title:
        ax.set_title(title(packing), fontsize="medium")
    if mappable is not None and colorbar:
        bar = ax.figure.colorbar(mappable, ax=ax, extend="max", shrink=0.8, pad=0.02,
                                 extendfrac=0.08)
        bar.set_label(r"$|f_t / (\mu f_n)|$ (line width $\propto f_n$)")
        bar.ax.text(0.5, 1.11, "mobilised", transform=bar.ax.transAxes, ha="center",
                    va="bottom", fontsize="small", color=MOBILISED_COLOUR)
    return ax


def save_drawing(ax, path: str | os.PathLike, dpi: int = 200) -> Path:
    """Write the Axes' figure to ``path`` (format from its extension), atomically."""
    from .files import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        ax.figure.savefig(tmp, format=path.suffix[1:].lower(), dpi=dpi)
    return path


# ---------------------------------------------------------------- example pictures of a sweep


EXAMPLE_EPS = 0.1


def example_points(df) -> list[tuple[int, float]]:
    """(n, mu) of the packings to show: at the largest n the smallest, the middle (closest
    to 1 on a log scale) and the largest mu > 0; at the smallest n the mu closest to 1.

    On the paper's grid: n = 10^4 at mu = 0.01, 1, 10 and n = 10 at mu = 1.
    """
    rough = df[df["mu"] > 0]
    if rough.empty:
        return []
    points = []
    big, small = rough["n"].max(), rough["n"].min()
    mus = np.sort(rough.loc[rough["n"] == big, "mu"].unique())
    middle = mus[np.argmin(np.abs(np.log(mus)))]
    points += [(big, mus[0]), (big, middle), (big, mus[-1])]
    if small != big:
        mus = rough.loc[rough["n"] == small, "mu"].unique()
        points.append((small, mus[np.argmin(np.abs(np.log(mus)))]))
    return list(dict.fromkeys((int(n), float(mu)) for n, mu in points))


def example_rows(df, results_dir):
    """One row per ``example_points``: eps closest to 0.1, then the largest N, the lowest seed.

    ``df`` holds the jammed rows (``plots.jammed_rows``); rows whose packing file is
    missing are passed over.
    """
    if df.empty:
        return []
    present = df["file"].map(lambda f: isinstance(f, str) and (Path(results_dir) / f).is_file())
    df = df[present]
    out = []
    for n, mu in example_points(df):
        rows = df[(df["n"] == n) & np.isclose(df["mu"], mu, rtol=1e-12, atol=0)]
        rows = rows.assign(_d=(rows["eps"] - EXAMPLE_EPS).abs(), _N=-rows["N"])
        out.append(rows.sort_values(["_d", "_N", "seed"]).iloc[0])
    return out


def example_figures(packings, out_dir) -> list[Path]:
    """Draw example packings (``plots.example_packings``) as packing_<surface name>.png/.pdf.

    Any sweep with a jammed rough packing gives at least one picture, so no
    missing-data message is needed (figs. 3-6 already report an empty sweep).
    """
    files = []
    for packing in packings:
        name = f"packing_{packing.surface.name}"
        ax = draw_packing(packing)
        for ext in ("png", "pdf"):
            files.append(save_drawing(ax, Path(out_dir) / f"{name}.{ext}", dpi=150))
    return files
