import numpy as np
import pytest
import scipy.linalg

from roughjam import Configuration, SineSurface, TriangleSurface, evaluate
from roughjam.analysis import analyse
from roughjam.mechanics import hessian, mechanical_coordinates, moduli, moduli_of, modes
from roughjam.model import contacts
from roughjam.pressure import compress
from roughjam.protocol import JamParams, jam

from helpers import random_configuration
from strain_reference import finite_strain_moduli

SURFACES = [(2, 0.0, 0.25), (2, 0.5, 0.25), (10, 1.0, 0.1), (100, 2.0, 0.01),
            (10000, 1.0, 0.01), (10000, 0.1, 0.1)]


def generalised_force(config, surface, q):
    c = Configuration(q[:, :2], q[:, 2] / config.radii, config.radii, config.box_length)
    e = evaluate(c, surface)
    return np.column_stack([e.forces, e.torques / config.radii]).ravel()


def finite_difference_hessian(config, surface, step):
    """-dF/dq by central differences of the exact forces and torques."""
    q0 = np.column_stack([config.positions, config.radii * config.angles])
    H = np.zeros((q0.size, q0.size))
    for k in range(q0.size):
        qp, qm = q0.copy(), q0.copy()
        qp.flat[k] += step
        qm.flat[k] -= step
        H[:, k] = -(generalised_force(config, surface, qp)
                    - generalised_force(config, surface, qm)) / (2 * step)
    return H


@pytest.mark.parametrize("n, mu, eps", SURFACES)
def test_hessian_is_the_derivative_of_the_exact_forces(n, mu, eps):
    s = TriangleSurface(n=n, mu=mu, eps=eps)
    c = random_configuration(N=16, phi=0.85, seed=n)
    H = hessian(c, s).toarray()
    step = min(1e-6, 0.01 * 2 * np.pi * eps / n)    # well inside a rounded corner
    Hf = finite_difference_hessian(c, s, step)
    assert np.linalg.norm(H) > 1
    assert np.linalg.norm(H - Hf) <= 1e-6 * np.linalg.norm(H)
    assert np.abs(H - H.T).max() <= 1e-12 * np.abs(H).max()


@pytest.mark.parametrize("s", [SineSurface(n=10, mu=1.0), SineSurface(n=10000, mu=1.0)], ids=str)
def test_hessian_of_the_sine_profile_is_the_derivative_of_its_forces(s):
    c = random_configuration(N=16, phi=0.85, seed=s.n)
    H = hessian(c, s).toarray()
    Hf = finite_difference_hessian(c, s, min(1e-6, 1e-4 / s.n))
    assert np.linalg.norm(H - Hf) <= 1e-6 * np.linalg.norm(H)
    assert np.abs(H - H.T).max() <= 1e-12 * np.abs(H).max()


def test_hessian_has_zero_arc_rows_on_smooth_disks_and_annihilates_translations():
    c = random_configuration(N=40, phi=0.9, seed=3)
    H = hessian(c, TriangleSurface(n=2, mu=0.0, eps=0.25)).toarray()
    assert not H[2::3].any() and not H[:, 2::3].any()
    for s in (TriangleSurface(n=2, mu=0.0, eps=0.25), TriangleSurface(n=10000, mu=1.0, eps=0.01)):
        H = hessian(c, s)
        for a in range(2):
            t = np.zeros(3 * c.N)
            t[a::3] = 1.0
            assert np.abs(H @ t).max() <= 1e-10 * abs(H).max()


@pytest.fixture(scope="module")
def frictionless():
    return jam(TriangleSurface(n=2, mu=0.0, eps=0.25), JamParams(N=64), seed=0)


@pytest.fixture(scope="module")
def rough():
    return jam(TriangleSurface(n=10000, mu=1.0, eps=0.01), JamParams(N=64), seed=0)


def test_frictionless_jammed_packing_has_only_the_translations_as_zero_modes(frictionless):
    m = modes(frictionless.config, frictionless.surface, frictionless.analysis)
    n_prime = frictionless.config.N - frictionless.analysis.rattler.sum()
    assert len(m.eigenvalues) == 2 * n_prime
    assert m.n_zero == 2 and m.n_translation == 2
    assert m.self_stress == 1 and m.counting == 0
    assert m.eigenvalues[2] > 1e3 * np.abs(m.eigenvalues[:2]).max()


def overlap(config, surface, a, b):
    """h of the pair (a, b), or None if they do not touch."""
    ct = contacts(config, surface)
    sel = ((ct.i == a) & (ct.j == b)) | ((ct.i == b) & (ct.j == a))
    return ct.h[sel][0] if sel.any() else None


def touching_rattler(config, surface, h=-1e-9):
    """The configuration with one rattler moved (the network unchanged) so that it overlaps
    one network particle by h and nothing else: (config, rattler, partner)."""
    a0 = analyse(config, surface)
    pos, L = np.array(config.positions), config.box_length
    for r in np.flatnonzero(a0.rattler):
        for j in np.flatnonzero(~a0.rattler):
            for theta in np.linspace(0, 2 * np.pi, 12, endpoint=False):
                n = np.array([np.cos(theta), np.sin(theta)])

                def at(dist):       # x_j - x_r = dist n, so h is linear in dist (slope 1)
                    q = pos.copy()
                    q[r] = (pos[j] - dist * n) % L
                    return Configuration(q, config.angles, config.radii, L)
                R = config.radii[r] + config.radii[j]
                lo, hi = 0.8 * R, 1.2 * R
                if overlap(at(lo), surface, r, j) is None:
                    continue
                for _ in range(60):     # hi -> the distance where h = 0
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if overlap(at(mid), surface, r, j) is not None else (lo, mid)
                c = at(hi + h)
                ct = contacts(c, surface)
                if (((ct.i == r) | (ct.j == r)).sum() == 1
                        and np.array_equal(analyse(c, surface).rattler, a0.rattler)):
                    assert abs(overlap(c, surface, r, j) / h - 1) < 1e-4
                    return c, r, j
    raise AssertionError("no rattler can touch the network alone")


def without_rattlers(config, rattler):
    k = ~np.asarray(rattler)
    return Configuration(config.positions[k], config.angles[k], config.radii[k],
                         config.box_length)


@pytest.mark.parametrize("which", ["frictionless", "rough"])
def test_rattlers_carry_only_zero_modes(which, request):
    """Full Hessian of the network (rattlers' contacts left out), with a rattler that keeps
    an overlap h = -1e-9 with the network: the zero modes are the translations, every
    rattler coordinate and (mu = 0) every s."""
    p = request.getfixturevalue(which)
    c, _, _ = touching_rattler(p.config, p.surface)
    rattler = p.analysis.rattler
    assert rattler.any()
    H = hessian(c, p.surface, rattler).toarray()
    w, v = scipy.linalg.eigh(H)
    zero = np.abs(w) < 1e-9 * np.abs(w).max()
    on_rattlers = np.repeat(rattler, 3)
    assert np.abs(v[on_rattlers][:, ~zero]).max() < 1e-10
    m = modes(c, p.surface)
    assert m.n_zero == m.n_translation == 2 and m.n_floppy == m.counting == 0
    per = 2 if p.surface.smooth else 3
    assert zero.sum() == 2 + 3 * rattler.sum() + (3 - per) * (p.config.N - rattler.sum())


@pytest.mark.parametrize("which", ["frictionless", "rough"])
def test_a_rattler_touching_the_network_changes_no_mode_and_no_modulus(which, request):
    """Modes and moduli with a rattler overlapping the network by h = -1e-9 are those of the
    configuration with its rattlers deleted."""
    p = request.getfixturevalue(which)
    c, r, j = touching_rattler(p.config, p.surface)
    a = analyse(c, p.surface)
    d = without_rattlers(c, a.rattler)
    ad = analyse(d, p.surface)
    assert not ad.rattler.any()
    ours, ref = modes(c, p.surface, a), modes(d, p.surface, ad)
    assert ours.n_zero == ref.n_zero == 2 and ours.n_translation == 2
    assert np.allclose(ours.eigenvalues, ref.eigenvalues, rtol=1e-10,
                       atol=1e-12 * ref.eigenvalues.max())
    mo, mref = moduli_of(c, p.surface, a), moduli_of(d, p.surface, ad)
    for f in ("bulk", "shear_simple", "shear_pure", "bulk_affine", "pressure"):
        assert getattr(mo, f) == pytest.approx(getattr(mref, f), rel=1e-9), f


def test_moduli_with_a_touching_rattler_equal_finite_strain_moduli():
    """A compressed frictionless state, a rattler moved to overlap the network by 1e-9: the
    moduli equal those of a finite strain of the box with the rattlers deleted."""
    s = TriangleSurface(n=2, mu=0.0, eps=0.25)
    state = compress(jam(s, JamParams(N=32), seed=0), [1e-3])[0]
    assert state.analysis.rattler.any()
    c, _, _ = touching_rattler(state.config, s)
    a = analyse(c, s)
    m = moduli_of(c, s, a)
    B, G_simple, G_pure, residual = finite_strain_moduli(c, s, a.rattler, delta=1e-9)
    assert residual < 1e-13
    for ours, ref in ((m.bulk, B), (m.shear_simple, G_simple), (m.shear_pure, G_pure)):
        assert abs(ours - ref) <= 0.01 * abs(ref)


def test_zero_modes_match_the_counting_argument_on_a_rough_packing(rough):
    m = modes(rough.config, rough.surface, rough.analysis)
    assert m.n_translation == 2
    assert m.n_floppy == m.counting


def test_sparse_lowest_modes_match_dense(frictionless):
    import roughjam.mechanics as mech
    dense = modes(frictionless.config, frictionless.surface, frictionless.analysis)
    limit = mech.DENSE_LIMIT
    mech.DENSE_LIMIT = 10
    try:
        sparse = modes(frictionless.config, frictionless.surface, frictionless.analysis, k=8)
    finally:
        mech.DENSE_LIMIT = limit
    assert np.allclose(sparse.eigenvalues[2:], dense.eigenvalues[2:8], rtol=1e-8)
    assert sparse.n_zero == 2


@pytest.mark.parametrize("which", ["frictionless", "rough"])
def test_sparse_rank_of_the_equilibrium_matrix_equals_the_dense_rank(which, request):
    """The Gram-matrix rank (used above DENSE_RANK_LIMIT) on the jammed packing, and on the
    same packing with one contact's columns repeated (one more state of self-stress) and
    with the contacts of one particle removed (its coordinates floppy)."""
    import roughjam.mechanics as mech
    from roughjam.analysis import equilibrium_matrix
    p = request.getfixturevalue(which)
    A, _ = equilibrium_matrix(p.config, p.surface, p.analysis, sparse=True)
    dense = np.asarray(A.toarray())
    assert np.array_equal(dense, equilibrium_matrix(p.config, p.surface, p.analysis)[0])
    i0 = int(np.flatnonzero(np.abs(dense).sum(axis=1))[3]) // 3
    cut = np.abs(dense[3 * i0:3 * i0 + 3]).sum(axis=0) == 0
    cases = [A, scipy.sparse.hstack([A, A[:, :2]]), A[:, np.flatnonzero(cut)]]
    limit = mech.DENSE_RANK_LIMIT
    mech.DENSE_RANK_LIMIT = 10
    try:
        sparse = [mech.rank(M) for M in cases]
    finally:
        mech.DENSE_RANK_LIMIT = limit
    assert sparse == [np.linalg.matrix_rank(M.toarray()) for M in cases]
    assert sparse[1] == sparse[0] and sparse[2] < sparse[0]


@pytest.mark.parametrize("n, mu, eps, p", [(2, 0.0, 0.25, 1e-3), (10000, 1.0, 0.01, 1e-5),
                                           (100, 1.0, 0.1, 1e-3)])
def test_moduli_equal_finite_strain_moduli(n, mu, eps, p):
    s = TriangleSurface(n=n, mu=mu, eps=eps)
    state = compress(jam(s, JamParams(N=32), seed=1), [p])[0]
    assert abs(state.analysis.measurements.pressure / p - 1) < 0.01
    m = state.moduli
    B, G_simple, G_pure, residual = finite_strain_moduli(state.config, s, state.analysis.rattler,
                                                         delta=1e-9)
    assert residual < 1e-13
    for ours, ref in ((m.bulk, B), (m.shear_simple, G_simple), (m.shear_pure, G_pure)):
        assert abs(ours - ref) <= 0.01 * abs(ref)
    assert m.bulk < m.bulk_affine and m.shear_simple < m.shear_simple_affine


def test_moduli_of_a_packing_and_of_its_parts_agree(frictionless):
    assert moduli(frictionless) == moduli_of(frictionless.config, frictionless.surface,
                                             frictionless.analysis)


def test_frictionless_shear_modulus_vanishes_relative_to_bulk_at_jamming():
    """Small version of the scaling check (the full one: studies/mechanics.py)."""
    s = TriangleSurface(n=2, mu=0.0, eps=0.25)
    ps = [1e-5, 1e-2]
    ratio = np.zeros((3, 2))
    for seed in range(3):
        states = compress(jam(s, JamParams(N=64), seed=seed), ps)
        ratio[seed] = [st.moduli.shear / st.moduli.bulk for st in states]
    mean = ratio.mean(axis=0)
    assert mean[0] < 0.5 * mean[1]
    assert np.all(ratio[:, 1] > 0)


def test_frictionless_shear_modulus_grows_as_the_square_root_of_pressure():
    """d log G / d log p = 1/2 (O'Hern et al. 2003) where it holds at N = 128: p N^2 >> 1
    (Goodrich, Liu, Nagel 2012; here p N^2 = 16 .. 1600).  Below p N^2 ~ 1 G is set by N,
    not p (docs/mechanics.md).  Medians over 16 seeds: single packings near a rearrangement
    have large, even negative, G."""
    s = TriangleSurface(n=2, mu=0.0, eps=0.25)
    ps = [1e-3, 1e-2, 1e-1]
    G = [[st.moduli.shear for st in compress(jam(s, JamParams(N=128), seed=seed), ps)]
         for seed in range(16)]
    slope = np.polyfit(np.log(ps), np.log(np.median(G, axis=0)), 1)[0]
    assert 0.4 < slope < 0.6


def test_mechanical_coordinates():
    r = np.array([False, True, False])
    assert list(mechanical_coordinates(TriangleSurface(n=2, mu=0.0, eps=0.25), r)) == [0, 1, 6, 7]
    assert list(mechanical_coordinates(TriangleSurface(), r)) == [0, 1, 2, 6, 7, 8]


def run_cli(argv, capsys):
    from roughjam.cli import main
    code = main(argv)
    return code, capsys.readouterr()


@pytest.fixture(scope="module")
def packing_files(tmp_path_factory, frictionless):
    import dataclasses
    from roughjam.storage import save_packing
    d = tmp_path_factory.mktemp("packings")
    failed = dataclasses.replace(frictionless, status="failed", reason="test", analysis=None)
    return save_packing(d / "jammed.h5", frictionless), save_packing(d / "failed.h5", failed)


@pytest.mark.parametrize("case", ["failed", "below", "syntax", "missing"])
def test_pressure_command_rejects_bad_input(case, packing_files, tmp_path, capsys):
    jammed, failed = packing_files
    argv = {"failed": [str(failed), "--p", "1e-5"],
            "below": [str(jammed), "--p", "1e-12:1e-4:3"],
            "syntax": [str(jammed), "--p", "1e-5:1e-4"],
            "missing": [str(tmp_path / "none.h5"), "--p", "1e-5"]}[case]
    code, out = run_cli(["pressure", *argv, "-o", str(tmp_path / "out")], capsys)
    assert code == 2
    assert out.err.startswith("roughjam: error: ") and out.err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_pressure_command_writes_states(packing_files, tmp_path, capsys):
    import json
    from roughjam.storage import load_packing
    jammed, _ = packing_files
    out = tmp_path / "out"
    code, _ = run_cli(["pressure", str(jammed), "--p", "1e-5:1e-3:3", "-o", str(out)], capsys)
    assert code == 0
    states = json.loads((out / "pressure.json").read_text())["states"]
    assert [round(s["target_pressure"], 9) for s in states] == [1e-5, 1e-4, 1e-3]
    for s in states:
        assert abs(s["pressure"] / s["target_pressure"] - 1) < 2e-3 and s["converged"]
        p = load_packing(out / s["file"])
        assert abs(p.analysis.measurements.pressure - s["pressure"]) < 1e-12
    assert states[0]["phi"] < states[1]["phi"] < states[2]["phi"]
    code, err = run_cli(["pressure", str(jammed), "--p", "1e-5", "-o", str(out)], capsys)
    assert code == 2 and "--overwrite" in err.err


def test_compress_rejects_bad_targets(frictionless):
    from roughjam.pressure import PressureParams
    with pytest.raises(ValueError, match="strictly increasing"):
        compress(frictionless, [1e-4, 1e-5])
    with pytest.raises(ValueError, match="exceed the packing's own p"):
        compress(frictionless, [1e-12])
    with pytest.raises(ValueError, match="growth must be > 1"):
        PressureParams(growth=1.0)


def test_compressed_states_are_force_balanced_and_denser(rough):
    states = compress(rough, [1e-7, 1e-6])
    for st in states:
        m = st.analysis.measurements
        assert st.converged and m.max_residual < 1e-24
        assert abs(m.pressure / st.target - 1) < 2e-3
        assert st.n_zero_modes >= 2 and np.all(st.lowest_modes > 0)
    assert rough.config.phi < states[0].config.phi < states[1].config.phi


def test_a_state_that_is_not_a_minimum_has_no_moduli_and_is_flagged(packing_files, tmp_path,
                                                                      capsys, monkeypatch):
    """A minimisation that stops short: no moduli and no modes in the API, the file and the
    line, and a warning."""
    import json
    import roughjam.pressure as P
    relax = P.Compressor.relax_at
    monkeypatch.setattr(P.Compressor, "relax_at", lambda self, phi: (relax(self, phi)[0], False))
    jammed, _ = packing_files
    out = tmp_path / "out"
    code, printed = run_cli(["pressure", str(jammed), "--p", "1e-5", "-o", str(out)], capsys)
    assert code == 0
    data = json.loads((out / "pressure.json").read_text())
    (state,) = data["states"]
    assert not state["converged"] and data["not_converged"] == 1
    assert all(state[k] is None for k in ("B", "G_simple", "G_pure", "G", "n_zero_modes"))
    assert state["lowest_modes"] == [] and state["unstable"] == ""
    assert "NOT CONVERGED" in printed.out and "B =" not in printed.out
    assert "1 of 1 states are not converged" in printed.err
    from roughjam.storage import load_packing
    st = compress(load_packing(jammed), [1e-5])[0]
    assert st.moduli is None and st.n_zero_modes is None and len(st.lowest_modes) == 0


def test_a_negative_modulus_of_a_converged_state_is_flagged(packing_files, tmp_path, capsys,
                                                            monkeypatch):
    import dataclasses
    import json
    import roughjam.pressure as P
    real = P.moduli_of
    monkeypatch.setattr(P, "moduli_of", lambda *a: dataclasses.replace(
        real(*a), shear_simple=-1e-3, shear_pure=2e-3))
    jammed, _ = packing_files
    out = tmp_path / "out"
    code, printed = run_cli(["pressure", str(jammed), "--p", "1e-5", "-o", str(out)], capsys)
    assert code == 0
    data = json.loads((out / "pressure.json").read_text())
    (state,) = data["states"]
    assert state["converged"] and state["unstable"] == "G_simple" and data["unstable"] == 1
    assert "UNSTABLE (G_simple < 0)" in printed.out


def test_rough_compression_converges_where_contacts_on_corners_are_stiff():
    """n = 10^4, mu = 1, eps = 0.01, N = 128: at p = 1e-4 the overlaps exceed FIRE's h_ref
    of the jams, and a time step set for h_ref oscillated on contacts on rounded corners
    (stiffness |h| f''/R) up to the step cap; set for the state's overlaps it converges."""
    s = TriangleSurface(n=10000, mu=1.0, eps=0.01)
    for st in compress(jam(s, JamParams(N=128), seed=0), [1e-4]):
        assert st.converged and st.analysis.measurements.max_residual < 1e-25
        assert st.moduli is not None
