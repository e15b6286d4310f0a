"""Figures 2-6 of the paper, drawn from a sweep's results folder.

The folder holds ``results.csv`` (one row per jam) and the packing files that its
``file`` column names (relative to the folder).  Only jammed rows count; every
point is the mean over seeds with its standard error as the error bar.

    fig2  the profile f(theta) (no simulation)
    fig3  z_J(mu), phi_J(mu) at eps = 0.1, one curve per n (and one per n of the
          sine profile, if the sweep has one); the Coulomb baseline as a dashed curve
    fig4  z_J(mu), phi_J(mu) at n = 10^4, one curve per eps, with the theory line
          z_J = 4 - CDF_inf(mu) (paper Eq. 11; CDF_inf from mu = 4, eps = 0.01) and the
          Coulomb baseline
    fig5  CDFs of |f_t/(mu f_n)| at n = 10^4 for eps = 0.25, 0.1, 0.01, and of
          |f_t/f_n| at eps = 0.01, one curve per mu (the Coulomb baseline's dashed in (d))
    fig6  n_m against z_J at n = 10^4, one marker set per eps, with n_m = z_J - 3
    packing_<surface name>  pictures of example packings (``draw.example_points``: on
          the paper's grid n = 10^4 at mu = 0.01, 1, 10 and n = 10 at mu = 1)

A figure whose data are missing is not drawn; a message says which sweep points
it needs.  Points at mu = 0 do not appear on the log mu axes.  Figures are
``matplotlib.figure.Figure`` objects (no pyplot state), saved with Agg (PNG)
and the PDF backend.  No command-line code here (``cli.figures``).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.colors import ListedColormap, LogNorm
from matplotlib.figure import Figure

from .analysis import measurement_error
from .draw import draw_packing, example_figures, example_rows  # noqa: F401  (re-exported)
from .files import atomic_write
from .models import DEFAULT, MODELS
from .surfaces import TriangleSurface
from .sweep import point_keys

N_ROUGH = 10000             # n of Figs. 4-6
EPS_FIG3 = 0.1
EPS_FIG5 = (0.25, 0.1, 0.01)
THEORY_MU, THEORY_EPS = 4.0, 0.01
MARKERS = "osD^vp<>h*"


# ---------------------------------------------------------------- data


REQUIRED = ("status", "n", "mu", "eps", "phi_J", "z_J", "n_m", "file")
MAX_FORCE_RATIO = 10.0          # |f_t/f_n| <= MAX_FORCE_RATIO max(mu, 1): R |f'|/r, r ~ R


class PlotError(ValueError):
    """A results folder the figures cannot be drawn from: one line naming the file or row."""


def jammed_rows(results_dir: str | os.PathLike) -> pd.DataFrame:
    """The jammed rows of ``results_dir/results.csv`` (a table of 0.2.0 names the model
    in its ``profile`` column; one without either, from before the sine profile, holds
    triangles).

    Raises PlotError naming the file, or the row, if the table cannot be parsed, lacks a
    column the figures need, or holds a measurement out of range.
    """
    path = Path(results_dir) / "results.csv"
    try:
        df = pd.read_csv(path)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as e:
        raise PlotError(f"{path} is not a readable results table "
                        f"({str(e).splitlines()[0][:160]})") from None
    missing = [c for c in REQUIRED if c not in df]
    if missing:
        raise PlotError(f"{path} lacks the column {missing[0]!r} (needs {', '.join(REQUIRED)})")
    if "model" not in df:
        df.insert(0, "model", df.pop("profile") if "profile" in df else DEFAULT)
    df = df[df["status"] == "jammed"].reset_index(drop=True)
    for k, row in df.iterrows():
        try:
            why = measurement_error(row.to_dict(), int(row["N"]) if "N" in df else None)
        except (TypeError, ValueError):
            why = "a measurement is not a number"
        if why:
            raise PlotError(f"{path}, row of {row['file']}: {why}")
    return df


def union_rows(results_dirs) -> pd.DataFrame:
    """The jammed rows of several results folders (``jammed_rows``) in one table, each
    ``file`` made a path that names its folder.  Raises PlotError if two folders hold the
    same jam (the same parameter point and seed), which would be counted twice.  The paths
    are absolute, so that they name their files from any folder."""
    tables = [jammed_rows(d).assign(file=lambda t, d=d: [str(Path(d).resolve() / f)
                                                         for f in t["file"]])
              for d in results_dirs]
    df = pd.concat(tables, ignore_index=True)
    keys = [k for k in (*point_keys(df["model"]), "minimiser", "seed") if k in df]
    twice = df[df.duplicated(keys, keep=False)]
    if len(twice):
        raise PlotError(f"{twice['file'].iloc[0]} and {twice['file'].iloc[1]} are the same jam "
                        f"(the same parameter point and seed): give each folder once")
    return df


def triangles(df: pd.DataFrame) -> pd.DataFrame:
    """The rows of the paper's model (``models.DEFAULT``, the triangle profile)."""
    return df[df["model"] == DEFAULT]


def is_baseline(df: pd.DataFrame) -> pd.Series:
    """Which rows are of a baseline model (``BASELINE``: a contact law, not a surface)."""
    return df["model"].map(lambda key: MODELS[key].BASELINE).astype(bool)


def baseline_rows(df: pd.DataFrame) -> pd.DataFrame:
    """The rows of the baseline models (the Coulomb-friction one), mu > 0."""
    return df[is_baseline(df) & (df["mu"] > 0)]


def _baseline_curve(axes, df: pd.DataFrame) -> None:
    """Each baseline model's z_J(mu) and phi_J(mu) on axes[0] and axes[1], dashed."""
    for key, rows in baseline_rows(df).groupby("model"):
        means = point_means(rows, ["mu"]).sort_values("mu")
        for ax, col in zip(axes, ("z_J", "phi_J")):
            _errorbars(ax, means["mu"], means[col], MODELS[key].TITLE, "x",
                       yerr=means[f"{col}_err"], color="k", ls="--")
            ax.legend(fontsize="small")


def select(df: pd.DataFrame, **values) -> pd.DataFrame:
    """Rows whose columns equal ``values`` (floats compared with np.isclose)."""
    keep = np.ones(len(df), dtype=bool)
    for column, value in values.items():
        keep &= np.isclose(df[column].to_numpy(dtype=float), value, rtol=1e-9, atol=0.0)
    return df[keep]


def point_means(rows: pd.DataFrame, keys: list[str],
                columns=("z_J", "phi_J", "n_m")) -> pd.DataFrame:
    """Mean and standard error over seeds per parameter point (columns c and c_err).

    The rows of one point must agree in every other parameter of their model
    (``sweep.point_keys``): PlotError names the first that differs, which would otherwise
    be averaged over silently."""
    others = [k for k in point_keys(rows["model"]) if k in rows and k not in keys]
    for k in others:
        spread = rows.groupby(keys, dropna=False)[k].nunique(dropna=False)
        if (spread > 1).any():
            at = spread.index[spread > 1][0]
            at = ", ".join(f"{a} = {b}" for a, b in zip(keys, at if len(keys) > 1 else [at]))
            raise PlotError(f"the rows at {at} differ in {k} "
                            f"({', '.join(map(str, sorted(rows[k].dropna().unique())))}): "
                            "a figure would average them into one point; draw them from "
                            "separate folders")
    g = rows.groupby(keys)[list(columns)]
    return g.mean().join(g.sem().fillna(0.0).add_suffix("_err")).reset_index()


def force_ratios(results_dir: str | os.PathLike, rows: pd.DataFrame) -> np.ndarray:
    """|f_t/f_n| over the contacts between non-rattlers of the packings in ``rows``.

    Raises PlotError naming the file if it cannot be read (checksums included) or holds
    forces that no packing has (f_n <= 0, non-finite, |f_t/f_n| > 10 max(mu, 1)).
    """
    from .storage import PackingFileError, open_verified

    parts = [np.empty(0)]
    for name, mu in zip(rows["file"], rows["mu"]):
        path = Path(results_dir) / name
        try:
            with open_verified(path) as f:
                rattler = f["rattler"][()]
                c = {k: f["contacts"][k][()] for k in ("i", "j", "f_n", "f_t")}
        except PackingFileError as e:
            raise PlotError(str(e).splitlines()[0][:300]) from None
        kept = ~(rattler[c["i"]] | rattler[c["j"]])
        f_n, f_t = c["f_n"][kept], c["f_t"][kept]
        ratio = np.abs(f_t / np.where(f_n > 0, f_n, np.nan))
        if not np.all(np.isfinite(ratio) & (ratio <= MAX_FORCE_RATIO * max(float(mu), 1.0))):
            raise PlotError(f"{path} holds contact forces out of range (f_n <= 0 or "
                            f"|f_t/f_n| > {MAX_FORCE_RATIO:g} max(mu, 1))")
        parts.append(ratio)
    return np.concatenate(parts)


def missing_files(results_dir: str | os.PathLike, rows: pd.DataFrame) -> list[str]:
    """The packing files named in ``rows`` that are not in the folder."""
    return [str(n) for n in rows["file"]
            if not isinstance(n, str) or not (Path(results_dir) / n).is_file()]


def _not_found(files: list[str]) -> str:
    return f"{len(files)} packing file(s) listed in results.csv not found, e.g. {files[0]}"


def ecdf(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Empirical CDF: sorted values x and the fraction of values <= x."""
    x = np.sort(values)
    return x, np.arange(1, x.size + 1) / x.size


# ---------------------------------------------------------------- drawing helpers


def _errorbars(ax, x, y, label, marker, **kw):
    """Markers joined by thin lines, with error bars (xerr=, yerr= in ``kw``)."""
    ax.errorbar(x, y, marker=marker, ms=4, capsize=2, lw=1, label=label, **kw)


def _vs_mu(axes, means: pd.DataFrame, by: str, label) -> None:
    """z_J(mu) on axes[0] and phi_J(mu) on axes[1], one curve per value of ``by``."""
    means = means[means["mu"] > 0]
    for k, (value, sub) in enumerate(means.groupby(by, sort=False)):
        sub = sub.sort_values("mu")
        for ax, col in zip(axes, ("z_J", "phi_J")):
            _errorbars(ax, sub["mu"], sub[col], label(value), MARKERS[k % len(MARKERS)],
                       yerr=sub[f"{col}_err"])
    for ax, ylabel, tag in zip(axes, (r"$z_J$", r"$\varphi_J$"), "ab"):
        ax.set_xscale("log")
        ax.set_xlabel(r"$\mu$")
        ax.set_ylabel(ylabel)
        ax.set_title(f"({tag})", loc="left")
        ax.legend(fontsize="small")


def _cdf_panel(ax, curves: dict[float, np.ndarray], colours: dict, xlabel: str,
               title: str) -> None:
    """One CDF per mu (``curves`` maps mu to its force ratios, ``colours`` mu to a colour;
    the figure's colour bar keys mu)."""
    for mu, values in sorted(curves.items()):
        x, y = ecdf(values)
        ax.step(x, y, where="post", color=colours[mu], lw=1.2)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("CDF")
    ax.set_ylim(0, 1.02)
    ax.set_title(title, loc="left", fontsize="medium")


def _pi_ticks(ax) -> None:
    ax.set_xticks(np.pi * np.array([0, 0.25, 0.5, 0.75, 1]),
                  ["0", r"$\pi/4$", r"$\pi/2$", r"$3\pi/4$", r"$\pi$"])
    ax.set_xlabel(r"$\theta$")


def save(fig: Figure, out_dir: str | os.PathLike, name: str) -> list[Path]:
    """Write ``name.png`` and ``name.pdf`` to ``out_dir``."""
    paths = [Path(out_dir) / f"{name}.{ext}" for ext in ("png", "pdf")]
    for path in paths:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=150, format=path.suffix[1:]))
    return paths


# ---------------------------------------------------------------- figures


def figure2() -> Figure:
    """(a) f(theta)/mu at eps = 0.1 for n = 2, 4, 8; (b) f(theta) at n = 2, mu = 1."""
    fig = Figure(figsize=(8, 3.2), layout="constrained")
    a, b = fig.subplots(1, 2)
    theta = np.linspace(0, np.pi, 1001)
    for n in (2, 4, 8):
        a.plot(theta, TriangleSurface(n=n, mu=1.0, eps=0.1).f(theta)[0], label=f"$n = {n}$")
    for eps in (0.25, 0.1, 0.01):
        b.plot(theta, TriangleSurface(n=2, mu=1.0, eps=eps).f(theta)[0],
               label=rf"$\varepsilon = {eps:g}$")
    a.set_ylabel(r"$f(\theta)/\mu$")
    a.set_title(r"(a) $\varepsilon = 0.1$", loc="left", fontsize="medium")
    b.set_ylabel(r"$f(\theta)$")
    b.set_title(r"(b) $n = 2$, $\mu = 1$", loc="left", fontsize="medium")
    for ax in (a, b):
        _pi_ticks(ax)
        ax.legend(fontsize="small")
    return fig


def figure3(df: pd.DataFrame) -> tuple[Figure | None, list[str]]:
    """z_J(mu) and phi_J(mu) at eps = 0.1, one curve per n; sine profiles as curves of their own."""
    rows = select(triangles(df), eps=EPS_FIG3)
    if rows.empty:
        return None, [f"fig3: needs eps={EPS_FIG3:g} at several mu and n (found none)"]
    others = df[(df["model"] != DEFAULT) & ~is_baseline(df)]     # the other profiles
    rows = pd.concat([rows, others])
    rows = rows.assign(curve=[f"$n = {n:g}$" if p == DEFAULT else f"{MODELS[p].TITLE}, $n = {n:g}$"
                              for p, n in zip(rows["model"], rows["n"])])
    fig = Figure(figsize=(8, 3.2), layout="constrained")
    axes = fig.subplots(1, 2)
    _vs_mu(axes, point_means(rows, ["model", "n", "curve", "mu"]), "curve", lambda c: c)
    _baseline_curve(axes, df)
    fig.suptitle(rf"$\varepsilon = {EPS_FIG3:g}$", fontsize="medium")
    return fig, []


def figure4(df: pd.DataFrame, results_dir) -> tuple[Figure | None, list[str]]:
    """z_J(mu) and phi_J(mu) at n = 10^4 per eps, with z_J = 4 - CDF_inf(mu)."""
    rows = select(triangles(df), n=N_ROUGH)
    if rows.empty:
        return None, [f"fig4: needs n={N_ROUGH} at several eps (found none)"]
    fig = Figure(figsize=(8, 3.2), layout="constrained")
    axes = fig.subplots(1, 2)
    _vs_mu(axes, point_means(rows, ["eps", "mu"]), "eps", lambda e: rf"$\varepsilon = {e:g}$")
    _baseline_curve(axes, df)
    theory = select(rows, mu=THEORY_MU, eps=THEORY_EPS)
    lost = missing_files(results_dir, theory)
    ratios = force_ratios(results_dir, theory) if not lost else np.empty(0)
    if ratios.size == 0:
        why = _not_found(lost) if lost else "found none"
        return fig, [f"fig4: the theory line needs n={N_ROUGH}, mu={THEORY_MU:g}, "
                     f"eps={THEORY_EPS:g} ({why}); drawn without it"]
    x = np.sort(ratios)
    mu = rows["mu"][rows["mu"] > 0]
    grid = np.geomspace(mu.min(), mu.max(), 400)
    z = 4.0 - np.searchsorted(x, grid, side="right") / x.size
    axes[0].plot(grid, z, color="C3", ls=":", lw=1.8, label=r"$4 - \mathrm{CDF}_\infty(\mu)$")
    axes[0].legend(fontsize="small")
    return fig, []


def figure5(df: pd.DataFrame, results_dir) -> tuple[Figure | None, list[str]]:
    """CDFs of |f_t/(mu f_n)| for eps = 0.25, 0.1, 0.01 and of |f_t/f_n| at eps = 0.01."""
    rows = select(triangles(df), n=N_ROUGH)
    rows = rows[rows["mu"] > 0]
    lost = missing_files(results_dir, rows)
    messages = [f"fig5: {_not_found(lost)}, skipped"] if lost else []
    rows = rows[~rows["file"].astype(str).isin(lost)]
    curves = {eps: {mu: force_ratios(results_dir, sub)
                    for mu, sub in select(rows, eps=eps).groupby("mu")} for eps in EPS_FIG5}
    if not any(curves.values()):
        eps = ", ".join(f"{e:g}" for e in EPS_FIG5)
        return None, messages + [f"fig5: needs n={N_ROUGH} at eps={eps} with several mu "
                                 "(found none)"]
    fig = Figure(figsize=(14, 3.4), layout="constrained")
    axes = fig.subplots(1, 4)
    mus = sorted(rows["mu"].unique())
    cmap = ListedColormap(colormaps["viridis"](np.linspace(0, 0.9, 256)))
    norm = LogNorm(min(mus), max(mus)) if len(mus) > 1 else LogNorm(mus[0] / 2, mus[0] * 2)
    colours = {mu: cmap(norm(mu)) for mu in mus}
    panels = [(eps, {mu: r / mu for mu, r in curves[eps].items()}, r"$|f_t/(\mu f_n)|$")
              for eps in EPS_FIG5] + [(EPS_FIG5[-1], curves[EPS_FIG5[-1]], r"$|f_t/f_n|$")]
    for ax, tag, (eps, data, xlabel) in zip(axes, "abcd", panels):
        title = rf"({tag}) $n = 10^4$, $\varepsilon = {eps:g}$"
        if data:
            _cdf_panel(ax, data, colours, xlabel, title)
        else:
            ax.set_title(title, loc="left", fontsize="medium")
            ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
            messages.append(f"fig5: panel ({tag}) needs n={N_ROUGH}, eps={eps:g} at several mu "
                            "(found none)")
    _baseline_cdfs(axes[3], df, results_dir, colours)
    axes[3].set_xscale("log")
    _crop(axes[3])
    fig.colorbar(ScalarMappable(norm, cmap), ax=list(axes), label=r"$\mu$", pad=0.01,
                 fraction=0.02)
    return fig, messages


def _crop(ax) -> None:
    """Limit a log axis to the data of its curves (no empty decades)."""
    xs = np.concatenate([line.get_xdata() for line in ax.get_lines()] or [np.empty(0)])
    xs = xs[np.isfinite(xs) & (xs > 0)]
    if xs.size:
        ax.set_xlim(np.percentile(xs, 0.5) / 1.5, xs.max() * 1.5)


def _baseline_cdfs(ax, df: pd.DataFrame, results_dir, colours: dict) -> None:
    """Dashed CDFs of |f_t/f_n| of the baseline models, per mu, on Fig. 5(d)."""
    rows = baseline_rows(df)
    rows = rows[~rows["file"].astype(str).isin(missing_files(results_dir, rows))]
    for (key, mu), sub in rows.groupby(["model", "mu"]):
        x, y = ecdf(force_ratios(results_dir, sub))
        ax.step(x, y, where="post", color=colours.get(mu, "0.4"), lw=1.0, ls="--",
                label=rf"{MODELS[key].TITLE} $\mu = {mu:g}$")
    if not rows.empty:      # one entry per model: the colours give mu, as in (a)-(c)
        from matplotlib.lines import Line2D

        titles = [MODELS[k].TITLE for k in dict.fromkeys(rows["model"])]
        styles = [Line2D([], [], color="0.3", ls=ls, lw=1.0) for ls in ("-", "--")]
        ax.legend(styles, ["rough", *titles][:2], fontsize="small", loc="upper left")


def figure6(df: pd.DataFrame) -> tuple[Figure | None, list[str]]:
    """n_m against z_J at n = 10^4, one marker set per eps, with n_m = z_J - 3."""
    rows = select(triangles(df), n=N_ROUGH)
    if rows.empty:
        return None, [f"fig6: needs n={N_ROUGH} at several mu and eps (found none)"]
    fig = Figure(figsize=(4.5, 3.6), layout="constrained")
    ax = fig.subplots()
    means = point_means(rows, ["eps", "mu"])
    for k, (eps, sub) in enumerate(means.groupby("eps")):
        _errorbars(ax, sub["z_J"], sub["n_m"], rf"$\varepsilon = {eps:g}$",
                   MARKERS[k % len(MARKERS)], xerr=sub["z_J_err"], yerr=sub["n_m_err"], ls="none")
    z = np.linspace(min(3.0, means["z_J"].min()), max(4.0, means["z_J"].max()), 2)
    ax.plot(z, z - 3, "k-", lw=1, label=r"$n_m = z_J - 3$")
    ax.set_xlabel(r"$z_J$")
    ax.set_ylabel(r"$n_m$")
    ax.set_title(r"$n = 10^4$", fontsize="medium")
    ax.legend(fontsize="small")
    return fig, []


FIGURES = ("fig2", "fig3", "fig4", "fig5", "fig6")


def existing_figures(out_dir: str | os.PathLike) -> list[Path]:
    """The figure files that ``write_figures`` would replace in ``out_dir``."""
    out = Path(out_dir)
    named = [p for name in FIGURES for p in (out / f"{name}.png", out / f"{name}.pdf")]
    return [p for p in named if p.exists()] + sorted(out.glob("packing_*.p[nd][gf]"))


def example_packings(results_dir, rows: pd.DataFrame) -> list:
    """The packings of ``draw.example_rows``, loaded (PlotError naming a file that fails)."""
    from .storage import PackingFileError, load_packing

    try:
        return [load_packing(Path(results_dir) / r["file"]) for r in example_rows(rows, results_dir)]
    except PackingFileError as e:
        raise PlotError(str(e)) from None


def write_figures(results_dir, out_dir: str | os.PathLike) -> tuple[list[Path], list[str]]:
    """Draw every figure that has data from one results folder, or the union of several
    (a list: ``union_rows``); return the files written and the messages.

    Raises PlotError (see ``jammed_rows``, ``union_rows``, ``force_ratios``) before any file
    is written.
    """
    if isinstance(results_dir, (list, tuple)):
        df, results_dir = union_rows(results_dir), results_dir[0]
    else:
        df = jammed_rows(results_dir)
    drawn = [("fig2", (figure2(), [])), ("fig3", figure3(df)),
             ("fig4", figure4(df, results_dir)), ("fig5", figure5(df, results_dir)),
             ("fig6", figure6(df))]
    examples = example_packings(results_dir, triangles(df))
    files, messages = [], []
    for name, (fig, notes) in drawn:
        messages += notes
        if fig is not None:
            files += save(fig, out_dir, name)
    return files + example_figures(examples, out_dir), messages


def make_figures(results_dir: str | os.PathLike, out_dir: str | os.PathLike) -> list[str]:
    """Write fig2..fig6 (PNG and PDF) to ``out_dir``; return the missing-data messages."""
    return write_figures(results_dir, out_dir)[1]
