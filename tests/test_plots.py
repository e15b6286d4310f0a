"""Figures from a results folder built from real (tiny) jams."""
import shutil

import numpy as np
import pandas as pd
import pytest

from roughjam import SineSurface, TriangleSurface
from roughjam.cli import main
from roughjam.plots import (figure3, figure4, figure5, force_ratios, jammed_rows, make_figures,
                            point_means, write_figures)
from roughjam.protocol import JamParams, jam
from roughjam.storage import save_packing

# (n, mu, eps, seeds): every point of Figs. 3-6 at least once, in miniature
POINTS = [(10000, mu, eps, (0, 1)) for eps in (0.25, 0.1, 0.01) for mu in (0.1, 1.0)]
POINTS += [(10000, 4.0, 0.01, (0, 1)), (10, 0.1, 0.1, (0,)), (10, 1.0, 0.1, (0,))]
FIGURES = ("fig2", "fig3", "fig4", "fig5", "fig6")
# example packings: at n = 10^4 the smallest, middle and largest mu; at n = 10 mu closest to 1
PICTURES = ("packing_n10000_mu0.1_eps0.1", "packing_n10000_mu1_eps0.1",
            "packing_n10000_mu4_eps0.01", "packing_n10_mu1_eps0.1")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A results folder: results.csv plus packings/, with one failed row added."""
    root = tmp_path_factory.mktemp("results")
    (root / "packings").mkdir()
    rows, packings = [], {}
    for n, mu, eps, seeds in POINTS:
        for seed in seeds:
            p = jam(TriangleSurface(n=n, mu=mu, eps=eps), JamParams(N=16), seed)
            assert p.jammed, p.reason
            name = f"packings/n{n}_mu{mu:g}_eps{eps:g}_N16_seed{seed}.h5"
            save_packing(root / name, p)
            rows.append(dict(p.summary(), file=name))
            packings[name] = p
    rows.append(dict(status="failed", reason="test", n=10000, mu=1.0, eps=0.1, N=16, seed=9,
                     phi_J=np.nan, z_J=np.nan, n_m=np.nan, file=np.nan))
    table = pd.DataFrame(rows)
    table.to_csv(root / "results.csv", index=False)
    return root, table, packings


def subset(sweep, tmp_path, keep):
    """A results folder with the rows of ``sweep`` for which keep(row) holds."""
    root, table, _ = sweep
    rows = table[table.apply(keep, axis=1)] if len(table) else table
    (tmp_path / "packings").mkdir(parents=True)
    for name in rows["file"].dropna():
        shutil.copy(root / name, tmp_path / name)
    rows.to_csv(tmp_path / "results.csv", index=False)
    return tmp_path


def check_files(folder, names):
    for name in names:
        png, pdf = folder / f"{name}.png", folder / f"{name}.pdf"
        assert png.read_bytes().startswith(b"\x89PNG\r\n\x1a\n") and png.stat().st_size > 1000
        assert pdf.read_bytes().startswith(b"%PDF") and pdf.stat().st_size > 1000


def test_full_sweep_draws_every_figure(sweep, tmp_path):
    files, messages = write_figures(sweep[0], tmp_path)
    assert messages == []
    assert [f.name for f in files] == [f"{n}.{e}" for n in FIGURES + PICTURES
                                       for e in ("png", "pdf")]
    check_files(tmp_path, FIGURES + PICTURES)


def test_folder_without_n10000_reports_missing_figures(sweep, tmp_path):
    folder = subset(sweep, tmp_path / "res", lambda r: r["n"] == 10)
    out = tmp_path / "fig"
    out.mkdir()
    messages = make_figures(folder, out)
    for name in ("fig4", "fig5", "fig6"):
        assert any(m.startswith(f"{name}: needs n=10000") for m in messages), messages
        assert not list(out.glob(f"{name}.*"))
    check_files(out, ("fig2", "fig3"))


def test_empty_results_still_give_fig2(sweep, tmp_path):
    folder = subset(sweep, tmp_path / "res", lambda r: False)
    messages = make_figures(folder, tmp_path)
    assert [m.split(":")[0] for m in messages] == ["fig3", "fig4", "fig5", "fig6"]
    check_files(tmp_path, ("fig2",))
    assert sorted(p.name for p in tmp_path.glob("fig*")) == ["fig2.pdf", "fig2.png"]


def test_fig4_without_theory_packings_is_drawn_without_the_line(sweep, tmp_path):
    folder = subset(sweep, tmp_path / "res", lambda r: r["mu"] != 4.0)
    out = tmp_path / "fig"
    out.mkdir()
    messages = make_figures(folder, out)
    assert messages == ["fig4: the theory line needs n=10000, mu=4, eps=0.01 (found none); "
                        "drawn without it"]
    check_files(out, FIGURES)


def test_fig5_names_its_missing_panel(sweep, tmp_path):
    folder = subset(sweep, tmp_path / "res", lambda r: r["eps"] != 0.25)
    messages = make_figures(folder, tmp_path)
    assert messages == ["fig5: panel (a) needs n=10000, eps=0.25 at several mu (found none)"]
    check_files(tmp_path, FIGURES)


def test_missing_packing_files_are_reported_not_fatal(sweep, tmp_path):
    folder = subset(sweep, tmp_path / "res", lambda r: True)
    lost = sorted((folder / "packings").glob("n10000_mu4_*"))
    for path in lost:
        path.unlink()
    messages = make_figures(folder, tmp_path)
    assert len(messages) == 2 and all("packing file(s) listed in results.csv not found" in m
                                      for m in messages)
    assert messages[0].startswith("fig4: the theory line needs n=10000, mu=4, eps=0.01")
    check_files(tmp_path, FIGURES)


def test_failed_rows_are_left_out_and_means_are_over_seeds(sweep):
    root, table, _ = sweep
    jammed = jammed_rows(root)
    assert len(jammed) == len(table) - 1 and (jammed["status"] == "jammed").all()
    m = point_means(jammed, ["n", "eps", "mu"]).set_index(["n", "eps", "mu"])
    z = jammed[(jammed.n == 10000) & (jammed.eps == 0.1) & (jammed.mu == 1.0)]["z_J"]
    assert m.loc[(10000, 0.1, 1.0), "z_J"] == pytest.approx(z.mean())
    assert m.loc[(10000, 0.1, 1.0), "z_J_err"] == pytest.approx(z.std(ddof=1) / np.sqrt(2))
    assert m.loc[(10, 0.1, 1.0), "z_J_err"] == 0.0     # one seed: no error bar


def test_force_ratios_match_the_analysis(sweep):
    root, table, packings = sweep
    for name, p in list(packings.items())[:3]:
        ratios = force_ratios(root, table[table.file == name])
        assert np.array_equal(ratios, p.analysis.force_ratio())


def test_cli_figures(sweep, tmp_path, capsys):
    out = tmp_path / "new" / "figs"
    assert main(["figures", str(sweep[0]), "-o", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(out / f"{n}.{e}") for n in FIGURES + PICTURES for e in ("png", "pdf")]
    assert main(["figures", str(sweep[0]), "-o", str(out)]) == 2       # never overwritten unasked
    assert "--overwrite" in capsys.readouterr().err
    assert main(["figures", str(sweep[0]), "-o", str(out), "--overwrite"]) == 0
    capsys.readouterr()
    assert main(["figures", str(tmp_path / "nowhere")]) == 2
    assert "nowhere" in capsys.readouterr().err
    assert main(["figures", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(tmp_path) in err[0] and "results.csv" in err[0]


def test_sine_points_get_curves_of_their_own_in_fig3(sweep):
    _, table, _ = sweep
    p = jam(SineSurface(n=100, mu=1.0), JamParams(N=16), 0)
    rows = pd.concat([table.assign(model="triangle"), pd.DataFrame([dict(p.summary())])])
    fig, _ = figure3(rows[rows.status == "jammed"])
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert "sine, $n = 100$" in labels and "$n = 10$" in labels and "$n = 10000$" in labels


def test_a_results_table_without_a_model_column_is_read_as_triangles(sweep, tmp_path):
    table = sweep[1].drop(columns=["model"])
    table.to_csv(tmp_path / "results.csv", index=False)
    rows = jammed_rows(tmp_path)
    assert len(rows) == len(table) - 1 and (rows.model == "triangle").all()


def test_the_coulomb_baseline_joins_figs_3_4_and_5d(sweep, tmp_path):
    from roughjam.coulomb import CoulombModel

    root, table, _ = sweep
    res = subset(sweep, tmp_path / "res", lambda r: True)
    rows = [table]
    for seed in (0, 1):
        p = jam(CoulombModel(mu=1.0), JamParams(N=16), seed)
        assert p.jammed, p.reason
        name = f"packings/coulomb_mu1_seed{seed}.h5"
        save_packing(res / name, p)
        rows.append(pd.DataFrame([dict(p.summary(), file=name)]))
    pd.concat(rows).to_csv(res / "results.csv", index=False)
    df = jammed_rows(res)
    fig3, fig4 = figure3(df), figure4(df, res)[0]
    for fig in (fig3[0], fig4):
        labels = fig.axes[0].get_legend_handles_labels()[1]
        assert "Coulomb" in labels
    fig5, _ = figure5(df, res)
    assert r"Coulomb $\mu = 1$" in fig5.axes[3].get_legend_handles_labels()[1]


def test_figures_from_several_folders_unite_their_rows(sweep, tmp_path, capsys, monkeypatch):
    from roughjam.coulomb import CoulombModel

    res = subset(sweep, tmp_path / "rough", lambda r: True)
    coulomb = tmp_path / "coulomb"
    (coulomb / "packings").mkdir(parents=True)
    p = jam(CoulombModel(mu=1.0), JamParams(N=16), 0)
    save_packing(coulomb / "packings/c.h5", p)
    row = dict(p.summary(), n=np.nan, eps=np.nan, file="packings/c.h5")   # as a sweep writes it
    pd.DataFrame([row]).to_csv(coulomb / "results.csv", index=False)
    from roughjam.plots import union_rows
    df = union_rows([res, coulomb])
    assert len(df) == len(jammed_rows(res)) + 1
    assert (coulomb / "packings/c.h5").samefile(df[df.model == "coulomb"].file.iloc[0])
    monkeypatch.chdir(tmp_path)                 # folders given as relative paths
    assert main(["figures", "rough", "coulomb", "-o", "figs"]) == 0
    printed = capsys.readouterr()
    assert "not found" not in printed.out + printed.err
    assert main(["figures", str(res), str(res), "-o", str(tmp_path / "twice")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the same jam" in err[0]
    assert not (tmp_path / "twice").exists() or not list((tmp_path / "twice").iterdir())
