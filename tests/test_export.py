"""GSD and extended XYZ files read back with their own readers (gsd, ASE, OVITO), trajectories."""
import ase.io
import gsd.hoomd
import numpy as np
import pytest

from roughjam import SineSurface, TriangleSurface
from roughjam.cli import main
from roughjam.export import EVENTS, GsdTrajectory, export, write_gsd, write_xyz
from roughjam.protocol import JamParams, jam
from roughjam.storage import save_packing

SURFACE = TriangleSurface(n=10, mu=1.0, eps=0.1)


@pytest.fixture(scope="module")
def packing():
    p = jam(SURFACE, JamParams(N=32), 4)
    assert p.jammed and p.analysis.contacts.mobilised.any() and p.analysis.rattler.any()
    return p


def wrapped(p):
    return np.mod(p.config.positions, p.config.box_length)


def angle_difference(a, b):
    return np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b))))


# ---------------------------------------------------------------- GSD


def test_gsd_holds_positions_angles_radii_box_and_contacts(packing, tmp_path):
    path = write_gsd(packing, tmp_path / "p.gsd")
    c, L = packing.config, packing.config.box_length
    with gsd.hoomd.open(path) as f:
        assert len(f) == 1
        fr = f[0]
    assert fr.configuration.dimensions == 2
    np.testing.assert_array_equal(fr.configuration.box, np.float32([L, L, 0, 0, 0, 0]))
    p = fr.particles
    assert p.N == c.N and p.types == ["L", "S"]
    # single precision, as HOOMD writes: position, orientation, diameter are float32
    assert p.position.dtype == p.orientation.dtype == p.diameter.dtype == np.float32
    np.testing.assert_allclose(p.position[:, :2] + L / 2, wrapped(packing), rtol=0,
                               atol=4 * np.finfo(np.float32).eps * L)
    np.testing.assert_array_equal(p.position[:, 2], 0)
    np.testing.assert_allclose(p.diameter, 2 * c.radii, rtol=1e-7)
    np.testing.assert_array_equal(p.typeid, (c.radii == c.radii.min()).astype(np.uint32))
    q = p.orientation.astype(float)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1, atol=1e-6)
    np.testing.assert_array_equal(q[:, 1:3], 0)
    np.testing.assert_allclose(angle_difference(2 * np.arctan2(q[:, 3], q[:, 0]), c.angles),
                               0, atol=1e-5)
    # the exact angles in double precision in the log
    np.testing.assert_array_equal(fr.log["particles/roughjam/angle"], c.angles)
    ct = packing.analysis.contacts
    assert fr.bonds.N == len(ct) and fr.bonds.types == ["contact", "mobilised"]
    np.testing.assert_array_equal(fr.bonds.group, np.c_[ct.i, ct.j])
    np.testing.assert_array_equal(fr.bonds.typeid, ct.mobilised)
    np.testing.assert_array_equal(fr.log["bonds/f_n"], ct.f_n)
    np.testing.assert_array_equal(fr.log["bonds/f_t"], ct.f_t)
    np.testing.assert_allclose(fr.log["bonds/force_ratio"], np.abs(ct.f_t / (1.0 * ct.f_n)),
                               rtol=1e-15)
    np.testing.assert_array_equal(fr.log["bonds/mobilised"], ct.mobilised)
    np.testing.assert_array_equal(fr.log["particles/rattler"], packing.analysis.rattler)
    assert not any(k.startswith("roughjam/contacts") for k in fr.log)   # no global tuples
    m = packing.analysis.measurements
    for k in ("phi_J", "z_J", "n_m", "pressure"):
        assert fr.log[f"roughjam/{k}"][0] == getattr(m, k)
    for k in ("n", "mu", "eps", "max_f"):
        assert fr.log[f"roughjam/{k}"][0] == getattr(packing.surface, k)
    assert fr.log["roughjam/model_id"][0] == 0


def test_gsd_positions_are_centred_in_the_box(packing, tmp_path):
    with gsd.hoomd.open(write_gsd(packing, tmp_path / "p.gsd")) as f:
        x = f[0].particles.position[:, :2]
    L = packing.config.box_length
    assert np.all(x >= -L / 2) and np.all(x < L / 2)


# ---------------------------------------------------------------- extended XYZ


def test_xyz_holds_positions_radii_angles_box(packing, tmp_path):
    path = write_xyz(packing, tmp_path / "p.xyz")
    a = ase.io.read(path, format="extxyz")
    c, L = packing.config, packing.config.box_length
    assert len(a) == c.N
    np.testing.assert_allclose(a.cell.array, [[L, 0, 0], [0, L, 0], [0, 0, 2 * c.radii.max()]])
    assert a.cell.volume > 0
    assert list(a.pbc) == [True, True, False]
    np.testing.assert_allclose(a.positions[:, :2], wrapped(packing), atol=1e-8)   # %16.8f
    np.testing.assert_array_equal(a.positions[:, 2], 0)
    np.testing.assert_allclose(a.arrays["radius"], c.radii, atol=1e-8)
    np.testing.assert_allclose(a.arrays["angle"], c.angles, atol=1e-8)
    np.testing.assert_array_equal(a.arrays["type"], np.where(c.radii > c.radii.min(), "L", "S"))
    np.testing.assert_array_equal(a.arrays["rattler"], packing.analysis.rattler)
    assert np.isclose(a.info["phi_J"], packing.analysis.measurements.phi_J, rtol=1e-12)
    assert a.info["n"] == 10 and a.info["status"] == "jammed"


def test_failed_packing_exports_without_contacts(packing, tmp_path):
    from roughjam.protocol import Packing

    p = Packing(packing.config, packing.surface, packing.params, 4, "failed", "test")
    with gsd.hoomd.open(write_gsd(p, tmp_path / "f.gsd")) as f:
        fr = f[0]
    assert fr.bonds.N == 0 and fr.log["roughjam/status"][0] == 1
    assert "roughjam/phi_J" not in fr.log
    a = ase.io.read(write_xyz(p, tmp_path / "f.xyz"))
    assert a.info["status"] == "failed" and not a.arrays["rattler"].any()


def test_gsd_type_shapes_trace_each_type_s_rough_outline(packing, tmp_path):
    from roughjam.export import SHAPE_VERTICES

    with gsd.hoomd.open(write_gsd(packing, tmp_path / "p.gsd")) as f:
        fr = f[0]
    shapes = fr.particles.type_shapes
    assert [s["type"] for s in shapes] == ["Polygon", "Polygon"]
    f_of = packing.surface.f
    for shape in shapes:                  # in units of the radius (OVITO scales by Radius)
        R = 1.0
        v = np.array(shape["vertices"])
        assert shape["rounding_radius"] == 0 and 512 <= len(v) <= SHAPE_VERTICES
        a = np.arctan2(v[:, 1], v[:, 0])
        area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
        assert area > 0                                    # counterclockwise
        # the outline the pair model gives a point probe: R (1 - f), never R (1 + f)
        np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]), R * (1 - f_of(a)[0]), rtol=1e-12)
        assert np.hypot(v[:, 0], v[:, 1]).max() == pytest.approx(R * (1 + packing.surface.max_f),
                                                                 rel=1e-3)


def test_fine_roughness_is_a_circle_and_every_model_exports(tmp_path):
    from roughjam.models import MODELS

    for model in (TriangleSurface(n=10000, mu=1.0, eps=0.1), MODELS["coulomb"](mu=0.5)):
        p = jam(model, JamParams(N=16), 1)
        assert p.jammed
        with gsd.hoomd.open(export(p, tmp_path / f"{model.key}.gsd")) as f:
            fr = f[0]
        for shape in fr.particles.type_shapes:
            v = np.array(shape["vertices"])
            np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]), 1.0, rtol=1e-12)
        ct = p.analysis.contacts
        assert fr.bonds.N == len(ct) > 0
        np.testing.assert_array_equal(fr.log["bonds/f_t"], ct.f_t)
        np.testing.assert_allclose(fr.log["bonds/force_ratio"], np.abs(ct.f_t) / (
            p.surface.max_slope * ct.f_n), rtol=1e-15)
        np.testing.assert_array_equal(fr.log["particles/rattler"], p.analysis.rattler)
        a = ase.io.read(export(p, tmp_path / f"{model.key}.xyz"))
        assert a.info["model"] == model.key and a.cell.volume > 0


def test_unknown_extension_is_rejected(packing, tmp_path):
    with pytest.raises(ValueError, match=".gsd or .xyz"):
        export(packing, tmp_path / "p.pdb")
    assert not list(tmp_path.iterdir())


# ---------------------------------------------------------------- OVITO


def test_ovito_reads_both_files(packing, tmp_path):
    io = pytest.importorskip("ovito.io")
    c, L = packing.config, packing.config.box_length
    orders = []
    for name in ("p.gsd", "p.xyz"):
        data = io.import_file(str(export(packing, tmp_path / name))).compute()
        assert data.particles.count == c.N
        np.testing.assert_allclose(np.diag(data.cell[:2, :2]), [L, L], rtol=1e-6)
        np.testing.assert_allclose(data.particles["Radius"], c.radii, rtol=1e-6)
        orders.append([t.name for t in data.particles.particle_types.types])
        names = np.array([data.particles.particle_types.type_by_id(t).name
                          for t in data.particles["Particle Type"]])
        np.testing.assert_array_equal(names, np.where(c.radii > c.radii.min(), "L", "S"))
        print(f"ovito {name}: {data.particles.count} particles, box {L:.6f} x {L:.6f}")
    assert orders == [["L", "S"], ["L", "S"]]                    # one type order
    assert data.particles.bonds is None                          # the .xyz has no bonds
    np.testing.assert_array_equal(data.particles["rattler"], packing.analysis.rattler)
    gsd_data = io.import_file(str(tmp_path / "p.gsd")).compute()
    assert gsd_data.cell.is2D and gsd_data.particles.bonds.count == len(packing.analysis.contacts)


def test_ovito_reads_bond_forces_rattlers_and_shapes(packing, tmp_path):
    io = pytest.importorskip("ovito.io")
    data = io.import_file(str(write_gsd(packing, tmp_path / "p.gsd"))).compute()
    ct, bonds = packing.analysis.contacts, data.particles.bonds
    np.testing.assert_array_equal(bonds["Topology"], np.c_[ct.i, ct.j])
    np.testing.assert_array_equal(bonds["f_n"], ct.f_n)
    np.testing.assert_array_equal(bonds["f_t"], ct.f_t)
    np.testing.assert_allclose(bonds["force_ratio"], np.abs(ct.f_t / ct.f_n), rtol=1e-15)
    np.testing.assert_array_equal(bonds["mobilised"], ct.mobilised)
    np.testing.assert_array_equal(data.particles["rattler"], packing.analysis.rattler)
    for t in data.particles.particle_types.types:
        v = t.mesh.get_vertices()              # the polygon as a mesh, OVITO scales it by Radius
        r = np.hypot(v[:, 0], v[:, 1])
        assert r.max() == pytest.approx(1 + packing.surface.max_f, rel=1e-3)
        assert r.min() < 1                                       # rough, not a disk


def test_ovito_coordination_analysis_accepts_the_xyz_cell(packing, tmp_path):
    io = pytest.importorskip("ovito.io")
    from ovito.modifiers import CoordinationAnalysisModifier

    counts = []
    for name in ("p.xyz", "p.gsd"):
        pipeline = io.import_file(str(export(packing, tmp_path / name)))
        pipeline.modifiers.append(CoordinationAnalysisModifier(cutoff=1.5))
        counts.append(np.asarray(pipeline.compute().particles["Coordination"]))
    np.testing.assert_array_equal(counts[0], counts[1])
    assert counts[0].sum() > 0


# ---------------------------------------------------------------- freud


def test_freud_coordination_from_the_bonds_is_the_packing_s(packing, tmp_path):
    freud = pytest.importorskip("freud")
    with gsd.hoomd.open(write_gsd(packing, tmp_path / "p.gsd")) as f:
        fr = f[0]
    box = freud.box.Box.from_box(fr.configuration.box, dimensions=2)
    assert box.Lx == pytest.approx(packing.config.box_length, rel=1e-7)
    points = fr.particles.position
    g = fr.bonds.group.astype(np.int64)
    q, p = np.r_[g[:, 0], g[:, 1]], np.r_[g[:, 1], g[:, 0]]     # both directions, sorted
    order = np.lexsort((p, q))
    q, p = q[order], p[order]
    nlist = freud.locality.NeighborList.from_arrays(fr.particles.N, fr.particles.N, q, p,
                                                    box.wrap(points[p] - points[q]))
    ct = packing.analysis.contacts
    expect = np.bincount(np.r_[ct.i, ct.j], minlength=packing.config.N)
    np.testing.assert_array_equal(nlist.neighbor_counts, expect)
    # the pairs closer than R_i + R_j are not the contacts of a rough packing
    query = freud.locality.AABBQuery(box, points).query(
        points, dict(r_max=float(fr.particles.diameter.max()), exclude_ii=True))
    d = fr.particles.diameter
    close = {(a, b) for a, b, r in query if a < b and r < 0.5 * (d[a] + d[b])}
    assert close != set(zip(ct.i.tolist(), ct.j.tolist()))


# ---------------------------------------------------------------- trajectories


class Recorder:
    def __init__(self):
        self.events = []

    def __call__(self, event, config, info):
        self.events.append((event, info["step"], info["flips"], config.phi, info["phi"]))


def tee(*observers):
    def observe(event, config, info):
        for o in observers:
            o(event, config, info)
    return observe


@pytest.mark.parametrize("every", [1, 50])
def test_trajectory_frames_as_documented(every, packing, tmp_path):
    rec, traj = Recorder(), GsdTrajectory(tmp_path / "t.gsd", every, SURFACE)
    p = jam(SURFACE, JamParams(N=32), 4, observer=tee(rec, traj))
    np.testing.assert_array_equal(p.config.positions, packing.config.positions)  # unchanged
    kinds = [e[0] for e in rec.events]
    assert kinds[0] == "start" and kinds[-1] == "end" and kinds.count("end") == 1
    assert kinds.count("step") == p.steps and kinds.count("flip") == p.flips
    assert all(np.isclose(e[3], e[4], rtol=1e-12) for e in rec.events)
    flip_steps = {e[1] for e in rec.events if e[0] == "flip"}
    written = {s for s in range(1, p.steps + 1) if s % every == 0} | flip_steps
    with gsd.hoomd.open(tmp_path / "t.gsd") as f:
        assert len(f) == traj.frames == 2 + len(written)
        steps = [int(fr.configuration.step) for fr in f]
        events = [EVENTS[int(fr.log["roughjam/event"][0])] for fr in f]
        last = f[-1]
    assert steps[1:-1] == sorted(written) and steps[-1] == p.steps
    assert events[0] == "start" and events[-1] == "end"
    L = p.config.box_length
    np.testing.assert_allclose(last.particles.position[:, :2] + L / 2, wrapped(p), atol=1e-5 * L)
    assert last.bonds.N == len(p.analysis.contacts)
    assert last.log["roughjam/phi"][0] == pytest.approx(p.config.phi, rel=1e-12)


def test_ovito_reads_every_trajectory_frame(tmp_path):
    io = pytest.importorskip("ovito.io")
    traj = GsdTrajectory(tmp_path / "t.gsd", 500, SURFACE)
    p = jam(SURFACE, JamParams(N=16), 0, observer=traj)
    pipeline = io.import_file(str(tmp_path / "t.gsd"))
    assert pipeline.source.num_frames == traj.frames
    last = pipeline.compute(traj.frames - 1)
    assert last.particles.count == 16 and last.cell.is2D
    assert last.particles.bonds.count == len(p.analysis.contacts)
    assert last.attributes["roughjam/phi"] == pytest.approx(p.config.phi, rel=1e-12)


def test_trajectory_of_an_interrupted_jam_leaves_no_file(tmp_path):
    traj = GsdTrajectory(tmp_path / "t.gsd", 1, SURFACE)

    def observe(event, config, info):
        traj(event, config, info)
        if info["step"] == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        jam(SURFACE, JamParams(N=16), 0, observer=observe)
    traj.abandon()
    assert not list(tmp_path.iterdir())


def test_trajectory_every_must_be_positive(tmp_path):
    for bad in (0, -3, 1.5, True):
        with pytest.raises(ValueError, match="every must be an integer >= 1"):
            GsdTrajectory(tmp_path / "t.gsd", bad)


# ---------------------------------------------------------------- command line


def test_cli_export_file_and_sweep_folder(packing, tmp_path, capsys):
    src = save_packing(tmp_path / "p.h5", packing)
    for ext in ("gsd", "xyz"):
        assert main(["export", str(src), "-o", str(tmp_path / f"p.{ext}")]) == 0
    with gsd.hoomd.open(tmp_path / "p.gsd") as f:
        assert f[0].particles.N == packing.config.N
    sweep = tmp_path / "sweep"
    (sweep / "packings").mkdir(parents=True)
    for name in ("a_seed0", "b_seed1"):
        save_packing(sweep / "packings" / f"{name}.h5", packing)
    out = tmp_path / "out"
    assert main(["export", str(sweep), "-o", str(out), "--format", "xyz"]) == 0
    assert sorted(x.name for x in out.iterdir()) == ["a_seed0.xyz", "b_seed1.xyz"]
    assert len(ase.io.read(out / "a_seed0.xyz")) == packing.config.N
    capsys.readouterr()
    assert main(["export", str(sweep), "-o", str(out), "--format", "xyz"]) == 2   # exist
    assert "--overwrite" in capsys.readouterr().err
    assert main(["export", str(sweep), "-o", str(out), "--format", "xyz", "--overwrite"]) == 0


@pytest.mark.parametrize("case", ["not_packing", "extension", "exists", "not_sweep"])
def test_cli_export_bad_input_one_line_exit_2(case, packing, tmp_path, capsys):
    src = save_packing(tmp_path / "p.h5", packing)
    (tmp_path / "junk.h5").write_text("junk\n")
    (tmp_path / "empty").mkdir()
    out = tmp_path / "out.gsd"
    if case == "exists":
        out.write_bytes(b"old")
    args = {"not_packing": [str(tmp_path / "junk.h5"), "-o", str(out)],
            "extension": [str(src), "-o", str(tmp_path / "out.pdb")],
            "exists": [str(src), "-o", str(out)],
            "not_sweep": [str(tmp_path / "empty"), "-o", str(tmp_path / "o")]}[case]
    capsys.readouterr()
    assert main(["export"] + args) == 2
    err = capsys.readouterr().err
    assert err.startswith("roughjam: error: ") and err.count("\n") == 1
    assert (out.read_bytes() == b"old") if case == "exists" else not out.exists()
    assert not (tmp_path / "out.pdb").exists() and not (tmp_path / "o").exists()


def test_cli_jam_trajectory(tmp_path, capsys):
    traj = tmp_path / "t.gsd"
    assert main(["jam", "--N", "16", "--n", "10", "--mu", "1", "--trajectory", str(traj),
                 "--every", "1000"]) == 0
    with gsd.hoomd.open(traj) as f:
        assert len(f) >= 3 and int(f[-1].log["roughjam/event"][0]) == EVENTS.index("end")
    capsys.readouterr()
    for bad in (["--every", "0"], []):
        assert main(["jam", "--N", "16", "--trajectory", str(traj)] + bad) == 2
        assert capsys.readouterr().err.count("\n") == 1
    assert main(["jam", "--N", "16", "--trajectory", str(tmp_path / "t.xyz")]) == 2
    assert not (tmp_path / "t.xyz").exists()


def test_a_sine_packing_exports_with_its_profile(tmp_path):
    p = jam(SineSurface(n=100, mu=1.0), JamParams(N=16), 0)
    with gsd.hoomd.open(export(p, tmp_path / "s.gsd")) as f:
        log = f[0].log
    assert log["roughjam/model_id"][0] == 1 and "roughjam/eps" not in log
    a = ase.io.read(export(p, tmp_path / "s.xyz"))
    assert a.info["model"] == "sine" and a.info["n"] == 100


def test_every_without_a_trajectory_is_refused(capsys):
    assert main(["jam", "--N", "8", "--mu", "0", "--every", "5"]) == 2
    assert "--every needs --trajectory" in capsys.readouterr().err
