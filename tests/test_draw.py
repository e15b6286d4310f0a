"""Pictures of packings: geometry of the outlines, the force network, the command line."""
import io
import time

import h5py
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.image import imread

from roughjam import Configuration, TriangleSurface
from roughjam.cli import main
from roughjam.draw import (MOBILISED_COLOUR, Region, body_outline, contact_segments,
                           draw_packing, image_shifts, outlines, profile, wrapped)
from roughjam.model import contacts
from roughjam.protocol import JamParams, Packing, jam
from roughjam.storage import save_packing


@pytest.fixture(scope="module")
def rough():
    """A visibly rough jammed packing (n = 10, mu = 1) with mobilised contacts."""
    p = jam(TriangleSurface(n=10, mu=1.0, eps=0.1), JamParams(N=128), 0)
    assert p.jammed and p.analysis.contacts.mobilised.any()
    return p


@pytest.fixture(scope="module")
def smooth():
    p = jam(TriangleSurface(n=2, mu=0.0, eps=0.25), JamParams(N=16), 1)
    assert p.jammed
    return p


def collection(ax, gid):
    found = [c for c in ax.collections if c.get_gid() == gid]
    assert len(found) <= 1
    return found[0] if found else None


def rendered(ax):
    FigureCanvasAgg(ax.figure).draw()
    return ax


# ---------------------------------------------------------------- geometry


def test_body_outline_is_one_minus_f():
    s = TriangleSurface(n=10, mu=1.0, eps=0.1)
    body = body_outline(s)
    assert len(body) >= 40 * s.n        # every period of f resolved
    a = np.arctan2(body[:, 1], body[:, 0])
    np.testing.assert_allclose(np.hypot(*body.T), 1.0 - profile(s, a), rtol=0, atol=1e-14)
    # the vertices come within 1 % of max f of the peaks and valleys of f
    assert np.hypot(*body.T).min() == pytest.approx(1.0 - s.max_f, abs=0.01 * s.max_f)
    assert np.hypot(*body.T).max() == pytest.approx(1.0 + s.max_f, abs=0.01 * s.max_f)


def test_invisible_roughness_is_drawn_as_a_circle():
    body = body_outline(TriangleSurface(n=10000, mu=1.0, eps=0.1))
    np.testing.assert_allclose(np.hypot(*body.T), 1.0, atol=1e-14)


def test_outlines_are_rotated_by_u_scaled_by_r_and_centred():
    s = TriangleSurface(n=10, mu=1.0, eps=0.1)
    body = body_outline(s)
    centres, u, R = np.array([[1.0, 2.0], [3.0, -1.0]]), np.array([0.3, -4.0]), np.array([0.5, 0.7])
    poly = outlines(centres, u, R, body)
    d = poly - centres[:, None, :]
    a = np.arctan2(body[:, 1], body[:, 0])
    for k in range(2):
        np.testing.assert_allclose(np.hypot(*d[k].T), R[k] * (1 - profile(s, a)), atol=1e-13)
        lab = np.arctan2(d[k, :, 1], d[k, :, 0])
        np.testing.assert_allclose(np.angle(np.exp(1j * (lab - a - u[k]))), 0, atol=1e-12)


@pytest.mark.parametrize("k", [0, 13, 77, 260])
def test_outlines_meet_where_the_pair_model_says_for_equal_angles(k):
    """With u_i = u_j the two outlines along the line of centres add up to
    (R_i + R_j)(1 - f(omega)), so h_ij = r - rho_i(theta) - rho_j(theta + pi)."""
    s = TriangleSurface(n=10, mu=1.0, eps=0.1)
    body = body_outline(s)
    M = len(body)
    u, R = 0.4, np.array([0.5, 0.7])
    theta = np.arctan2(body[k, 1], body[k, 0]) + u
    rho_i = R[0] * np.hypot(*body[k])
    rho_j = R[1] * np.hypot(*body[(k + M // 2) % M])
    r = 0.999 * (rho_i + rho_j)
    L = 20.0
    x = np.array([[5.0, 5.0], [5.0 + r * np.cos(theta), 5.0 + r * np.sin(theta)]])
    ct = contacts(Configuration(x, [u, u], R, L), s)
    assert len(ct) == 1
    assert np.isclose(ct.h[0], r - rho_i - rho_j, rtol=0, atol=1e-12)


def test_periodic_images_cover_every_disk_crossing_the_edge():
    rng = np.random.default_rng(3)
    L = 10.0
    centres, reach = rng.random((400, 2)) * L, rng.uniform(0.3, 0.8, 400)
    idx, shift = image_shifts(centres, reach, L)
    moved = centres[idx] + shift
    # every image overlaps the box, and is a whole box length away
    assert np.all((moved + reach[idx, None] > 0) & (moved - reach[idx, None] < L))
    assert np.all(np.isin(np.abs(shift), (0.0, L))) and np.all(np.abs(shift).sum(1) > 0)
    crossing = np.any((centres - reach[:, None] < 0) | (centres + reach[:, None] > L), axis=1)
    assert set(idx) == set(np.flatnonzero(crossing))
    corner = np.all((centres - reach[:, None] < 0) | (centres + reach[:, None] > L), axis=1)
    assert np.all(np.bincount(idx, minlength=400)[corner] == 3)


def test_contact_segments_run_through_the_nearest_image():
    L = 10.0
    x = np.array([[0.2, 5.0], [9.7, 5.1], [4.0, 4.0], [5.0, 4.0]])
    seg, idx, img = contact_segments(x, np.array([0, 2]), np.array([1, 3]), L)
    np.testing.assert_allclose(seg[0], [[0.2, 5.0], [-0.3, 5.1]])
    np.testing.assert_allclose(seg[1], [[4.0, 4.0], [5.0, 4.0]])
    assert list(idx) == [0]
    np.testing.assert_allclose(img[0], [[10.2, 5.0], [9.7, 5.1]])


# ---------------------------------------------------------------- the picture


def test_png_is_not_blank_and_n128_draws_in_under_2_s(rough):
    t0 = time.perf_counter()
    ax = draw_packing(rough)
    buf = io.BytesIO()
    ax.figure.savefig(buf, format="png", dpi=100)
    elapsed = time.perf_counter() - t0
    assert elapsed < 2.0, elapsed
    img = imread(io.BytesIO(buf.getvalue()))[..., :3]
    ink = np.any(img < 0.95, axis=2).mean()
    assert 0.3 < ink < 0.95, ink
    assert len(np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 100


def test_one_force_line_per_contact_with_width_proportional_to_f_n(rough):
    ax = rendered(draw_packing(rough))
    ct = rough.analysis.contacts
    lines = collection(ax, "forces")
    seg = lines.get_segments()
    assert len(seg) == len(ct)
    centres = wrapped(rough.config)
    d = centres[ct.j] - centres[ct.i]
    d -= rough.config.box_length * np.round(d / rough.config.box_length)
    np.testing.assert_allclose([s[0] for s in seg], centres[ct.i], atol=1e-12)
    np.testing.assert_allclose([s[1] - s[0] for s in seg], d, atol=1e-12)
    w = np.asarray(lines.get_linewidths())
    np.testing.assert_allclose(w / w.max(), ct.f_n / ct.f_n.max(), rtol=1e-12)
    _, idx, _ = contact_segments(centres, ct.i, ct.j, rough.config.box_length)
    assert len(collection(ax, "force-images").get_segments()) == len(idx)


def test_mobilised_contacts_and_only_they_get_their_colour(rough):
    ax = rendered(draw_packing(rough))
    colours = collection(ax, "forces").get_edgecolor()
    mob = rough.analysis.contacts.mobilised
    is_red = np.all(np.isclose(colours, to_rgba(MOBILISED_COLOUR)), axis=1)
    assert mob.sum() > 0
    np.testing.assert_array_equal(is_red, mob)


def test_colour_follows_the_force_ratio(rough):
    ax = rendered(draw_packing(rough))
    lines = collection(ax, "forces")
    ct, mu = rough.analysis.contacts, rough.surface.max_slope
    free = ~ct.mobilised
    ratio = np.abs(ct.f_t / (mu * ct.f_n))
    expected = lines.get_cmap()(lines.norm(ratio[free]))
    np.testing.assert_allclose(lines.get_edgecolor()[free], expected)
    assert lines.norm.vmin == 0 and lines.norm.vmax == max(1.0, ratio[free].max())
    # at visible roughness the ratio exceeds 1 by up to about max f without mobilisation
    assert 1.0 < ratio[free].max() < 1.0 / (1.0 - rough.surface.max_f)


def test_rattlers_are_hollow(rough):
    ax = rendered(draw_packing(rough))
    faces = collection(ax, "particles").get_facecolor()
    rattler = rough.analysis.rattler
    assert rattler.any()
    assert np.all(faces[rattler, 3] == 0) and np.all(faces[~rattler, 3] == 1)


def test_title_names_surface_and_measurements(rough):
    text = draw_packing(rough).get_title()
    m = rough.analysis.measurements
    for part in ("n = 10", r"\mu = 1", f"{m.phi_J:.4f}", f"{m.z_J:.3f}", f"{m.n_m:.3f}"):
        assert part in text


def test_options_leave_out_forces_or_particles_and_zoom(rough):
    ax = draw_packing(rough, forces=False)
    assert collection(ax, "forces") is None and collection(ax, "particles") is not None
    assert len(ax.figure.axes) == 1                      # no colour bar without forces
    ax = draw_packing(rough, outlines=False, region=(1, 4, 2, 5))
    assert collection(ax, "particles") is None and collection(ax, "angles") is None
    assert ax.get_xlim() == (1, 4) and ax.get_ylim() == (2, 5)
    with pytest.raises(ValueError, match="x0 < x1"):
        Region(4, 1, 2, 5)


def test_smooth_disks_are_drawn_without_colour_bar(smooth):
    ax = rendered(draw_packing(smooth))
    assert len(collection(ax, "forces").get_segments()) == len(smooth.analysis.contacts)
    assert len(ax.figure.axes) == 1
    assert "smooth disks" in ax.get_title()


def test_failed_packing_draws_particles_only(rough):
    p = Packing(rough.config, rough.surface, rough.params, 0, "failed", "test")
    ax = draw_packing(p)
    assert collection(ax, "forces") is None
    assert len(collection(ax, "particles").get_paths()) == p.config.N
    assert "failed" in ax.get_title()


# ---------------------------------------------------------------- command line


def test_cli_draw_writes_png_pdf_svg(rough, tmp_path, capsys):
    src = save_packing(tmp_path / "p.h5", rough)
    heads = {"png": b"\x89PNG", "pdf": b"%PDF", "svg": b"<?xml"}
    for ext, head in heads.items():
        out = tmp_path / f"p.{ext}"
        assert main(["draw", str(src), "-o", str(out)]) == 0
        assert out.read_bytes().startswith(head)
    assert main(["draw", str(src), "-o", str(tmp_path / "z.png"), "--region=-1,5,0,5",
                 "--no-forces"]) == 0


@pytest.mark.parametrize("case", ["not_packing", "hdf5_not_packing", "extension", "exists",
                                  "missing", "region"])
def test_cli_draw_bad_input_one_line_exit_2(case, rough, tmp_path, capsys):
    src = save_packing(tmp_path / "p.h5", rough)
    out = tmp_path / "out.png"
    args = {"not_packing": [str(tmp_path / "junk.h5"), "-o", str(out)],
            "hdf5_not_packing": [str(tmp_path / "other.h5"), "-o", str(out)],
            "extension": [str(src), "-o", str(tmp_path / "out.jpg")],
            "exists": [str(src), "-o", str(out)],
            "missing": [str(tmp_path / "none.h5"), "-o", str(out)],
            "region": [str(src), "-o", str(out), "--region", "1,2,3"]}[case]
    (tmp_path / "junk.h5").write_text("not hdf5\n")
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = np.arange(3)
    if case == "exists":
        out.write_bytes(b"old")
    capsys.readouterr()
    assert main(["draw"] + args) == 2
    err = capsys.readouterr().err
    assert err.startswith("roughjam: error: ") and err.count("\n") == 1
    assert (out.read_bytes() == b"old") if case == "exists" else not out.exists()
    assert not list(tmp_path.glob(".*part"))


def test_example_points_on_the_paper_grid():
    import pandas as pd

    from roughjam.draw import example_points

    mus = [0.01, 0.0215, 0.0464, 0.1, 0.215, 0.464, 1.0, 2.15, 4.64, 10.0]
    rows = [dict(n=n, mu=mu) for n in (10, 100, 1000, 10000) for mu in mus if n > 10 or mu <= 1]
    rows += [dict(n=10000, mu=0.0)]
    assert example_points(pd.DataFrame(rows)) == [(10000, 0.01), (10000, 1.0), (10000, 10.0),
                                                   (10, 1.0)]
    assert example_points(pd.DataFrame([dict(n=10000, mu=0.0)])) == []


def test_mobilised_contacts_are_marked_at_their_contact_points(rough):
    ax = draw_packing(rough)
    ct, R = rough.analysis.contacts, rough.config.radii
    seg = collection(ax, "forces").get_segments()
    dots = collection(ax, "mobilised").get_offsets()
    images = collection(ax, "force-images").get_segments()
    _, idx, _ = contact_segments(wrapped(rough.config), ct.i, ct.j, rough.config.box_length)
    assert len(dots) == ct.mobilised.sum() + ct.mobilised[idx].sum()
    for k in np.flatnonzero(ct.mobilised):
        point = seg[k][0] + R[ct.i[k]] / (R[ct.i[k]] + R[ct.j[k]]) * (seg[k][1] - seg[k][0])
        assert np.min(np.hypot(*(dots - point).T)) < 1e-12
    assert len(images) == len(idx)


# ---------------------------------------------------------------- key, labels, Jupyter


def test_key_names_what_is_drawn_and_axes_are_labelled(rough, smooth):
    ax = rendered(draw_packing(rough))
    legend = ax.get_legend()
    assert legend is not None and legend.get_gid() == "key"
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels[:5] == ["small disk", "large disk", "rattler", "periodic image",
                          labels[4]] and labels[4].startswith("contact, width")
    assert labels[-1] == "mobilised contact"
    assert ax.get_xlabel().startswith("$x$") and "R_S = 0.5" in ax.get_xlabel()
    assert ax.get_ylabel() == "$y$"
    plain = draw_packing(smooth, forces=False).get_legend()
    assert [t.get_text() for t in plain.get_texts()][:2] == ["small disk", "large disk"]
    assert not any("contact" in t.get_text() for t in plain.get_texts())
    assert draw_packing(rough, key=False).get_legend() is None


def test_packing_shows_a_short_repr_and_a_picture(rough):
    from matplotlib.figure import Figure

    text = repr(rough)
    m = rough.analysis.measurements
    assert len(text) < 200 and "\n" not in text
    assert text.startswith("Packing(jammed, triangle n=10 mu=1 eps=0.1, N=128, seed=0")
    assert f"z_J={m.z_J:.3f}" in text
    fig = rough.draw(forces=False)
    assert isinstance(fig, Figure) and fig.axes[0].get_legend() is not None
    png = rough._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    img = imread(io.BytesIO(png))
    assert img.shape[0] > 300 and img[..., :3].std() > 0.05         # not blank
    assert draw_packing(rough).figure._repr_png_()[:4] == b"\x89PNG"
    failed = Packing(rough.config, rough.surface, rough.params, 0, "failed", "budget")
    assert repr(failed).startswith("Packing(failed,") and "reason='budget'" in repr(failed)
