"""The numbers and the picture of docs/analysing.md: freud's coordination from a GSD file's
bonds and from its diameters, and an OVITO render coloured by |f_t / (mu f_n)|.

    roughjam jam --N 128 --n 10 --mu 1 --eps 0.1 --seed 0 -o p.h5 && roughjam export p.h5 -o p.gsd
    python docs/analysing.py p.gsd docs/figures/ovito_forces.png
"""
import sys

import freud
import gsd.hoomd
import numpy as np


def coordination(path):
    with gsd.hoomd.open(path) as f:
        frame = f[0]
    box = freud.box.Box.from_box(frame.configuration.box, dimensions=2)
    points, d = frame.particles.position, frame.particles.diameter
    g = frame.bonds.group.astype(np.int64)
    rattler = frame.log["particles/rattler"].astype(bool)
    # the contacts: the bonds, in both directions, sorted as freud wants
    q, p = np.r_[g[:, 0], g[:, 1]], np.r_[g[:, 1], g[:, 0]]
    order = np.lexsort((p, q))
    bonds = freud.locality.NeighborList.from_arrays(len(points), len(points), q[order],
                                                    p[order], box.wrap(points[p[order]] - points[q[order]]))
    z = bonds.neighbor_counts
    kept = ~rattler
    print(f"{path}: {frame.bonds.N} bonds; z_J from the bonds = {z[kept].sum() / kept.sum():.3f}"
          f" (log: {frame.log['roughjam/z_J'][0]:.3f})")
    # the disks' overlaps: pairs closer than R_i + R_j (what a neighbour query by diameters finds)
    query = freud.locality.AABBQuery(box, points).query(
        points, dict(r_max=float(d.max()), exclude_ii=True))
    close = {(a, b) for a, b, r in query if a < b and r < 0.5 * (d[a] + d[b])}
    true = set(map(tuple, np.sort(g, axis=1).tolist()))
    print(f"  pairs with r < R_i + R_j: {len(close)}, of which contacts {len(close & true)};"
          f" contacts with r >= R_i + R_j: {len(true - close)}")


def render(path, png):
    from ovito.io import import_file
    from ovito.modifiers import ColorCodingModifier, ComputePropertyModifier
    from ovito.vis import BondsVis, OpenGLRenderer, Viewport

    pipeline = import_file(path)
    pipeline.modifiers.append(ColorCodingModifier(property="force_ratio", operate_on="bonds",
                                                  start_value=0.0, end_value=1.0))
    top = float(np.max(pipeline.compute().particles.bonds["f_n"]))
    pipeline.modifiers.append(ComputePropertyModifier(
        operate_on="bonds", output_property="Width", expressions=[f"0.04 + 0.26 * f_n / {top!r}"]))
    data = pipeline.compute()
    for t, grey in zip(pipeline.source.data.particles_.particle_types_.types_, (0.72, 0.84)):
        t.color = (grey, grey, grey)
    for t in data.particles.particle_types.types:
        print(f"  type {t.name}: {len(t.mesh.get_vertices())} polygon vertices")
    pipeline.add_to_scene()
    pipeline.source.data.particles.bonds.vis.shading = BondsVis.Shading.Flat
    vp = Viewport(type=Viewport.Type.Top)
    vp.zoom_all()
    vp.render_image(size=(700, 700), filename=png, background=(1, 1, 1), renderer=OpenGLRenderer())


if __name__ == "__main__":
    for path in sys.argv[1:-1]:
        coordination(path)
    render(sys.argv[1], sys.argv[-1])
