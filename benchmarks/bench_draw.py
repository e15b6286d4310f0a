"""Time draw_packing against one matplotlib artist per particle and per contact.

    python benchmarks/bench_draw.py PACKING.h5 [PACKING.h5 ...]

For each packing: the best of 3 of drawing and saving a 150 dpi PNG (to memory) with
``draw.draw_packing`` (collections) and with a baseline that adds one Polygon patch
per particle and one Line2D per contact (the same outlines and segments, no images,
no colour bar).  Prints both times and their ratio.
"""
import io
import sys
import time

from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from roughjam.draw import body_outline, contact_segments, draw_packing, outlines, wrapped
from roughjam.storage import load_packing

def per_artist(packing):
    ax = Figure(figsize=(6.0, 5.4)).subplots()
    c = packing.config
    centres = wrapped(c)
    for poly in outlines(centres, c.angles, c.radii, body_outline(packing.surface)):
        ax.add_patch(Polygon(poly, facecolor="0.85", edgecolor="0.3", lw=0.6))
    ct = packing.analysis.contacts
    seg, _, _ = contact_segments(centres, ct.i, ct.j, c.box_length)
    for s, f in zip(seg, ct.f_n / ct.f_n.max()):
        ax.plot(s[:, 0], s[:, 1], color="C0", lw=4 * f)
    ax.set_xlim(0, c.box_length)
    ax.set_ylim(0, c.box_length)
    return ax

def best(draw, packing, repeat=3):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        draw(packing).figure.savefig(io.BytesIO(), format="png", dpi=150)
        times.append(time.perf_counter() - t0)
    return min(times)

for path in sys.argv[1:]:
    p = load_packing(path)
    ours, base = best(draw_packing, p), best(per_artist, p)
    print(f"{path}: N={p.config.N} n={p.surface.n} contacts={len(p.analysis.contacts)}  "
          f"draw_packing {ours:.3f} s  per-artist baseline {base:.3f} s  ratio {base / ours:.2f}"
          f"  ({len(body_outline(p.surface))} vertices per outline)")
