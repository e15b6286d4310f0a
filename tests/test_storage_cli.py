import json
import subprocess
import sys

import h5py
import numpy as np
import pytest

from roughjam import LbfgsParams, Surface
from roughjam.cli import main
from roughjam.protocol import JamParams, jam
from roughjam.storage import load_packing, save_packing, stored_measurements


@pytest.fixture(scope="module")
def packing():
    return jam(Surface(n=100, mu=0.5, eps=0.1), JamParams(N=16), seed=3)


def test_save_load_reevaluate_gives_identical_measurements(packing, tmp_path):
    path = save_packing(tmp_path / "p.h5", packing)
    loaded = load_packing(path)
    assert loaded.analysis.measurements == packing.analysis.measurements
    assert stored_measurements(path) == packing.analysis.measurements
    assert np.array_equal(loaded.config.positions, packing.config.positions)
    assert np.array_equal(loaded.analysis.rattler, packing.analysis.rattler)
    assert loaded.params == packing.params and loaded.surface == packing.surface
    assert loaded.fire == packing.fire and loaded.seed == 3 and loaded.status == "jammed"
    assert loaded.lbfgs == packing.lbfgs


def test_file_is_self_describing_float64(packing, tmp_path):
    path = save_packing(tmp_path / "p.h5", packing)
    with h5py.File(path) as f:
        for name in ("positions", "angles", "radii", "contacts/f_n", "contacts/f_t"):
            assert f[name].dtype == np.float64
        assert f["rattler"].dtype == bool and f["contacts/mobilised"].dtype == bool
        for key in ("box_length", "n", "mu", "eps", "seed", "N", "status", "dphi",
                    "roughjam_version", "phi_J", "z_J", "n_m", "n_rattlers",
                    "energy_per_particle", "max_residual", "pressure"):
            assert key in f.attrs
    assert not list(tmp_path.glob("*.part"))


def test_interrupted_write_leaves_no_file(packing, tmp_path, monkeypatch):
    import roughjam.storage as st

    def boom(f, p):
        f.create_dataset("positions", data=p.config.positions)
        raise KeyboardInterrupt

    monkeypatch.setattr(st, "_write", boom)
    with pytest.raises(KeyboardInterrupt):
        save_packing(tmp_path / "p.h5", packing)
    assert list(tmp_path.iterdir()) == []


def test_cli_jam_json_and_file(tmp_path, capsys):
    out = tmp_path / "p.h5"
    assert main(["jam", "--N", "16", "--mu", "0", "--seed", "1", "-o", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["status"] == "jammed" and 0.7 < s["phi_J"] < 0.9
    assert load_packing(out).analysis.measurements.z_J == s["z_J"]


def test_cli_text_summary_shows_roughness_warning(capsys):
    main(["jam", "--N", "16", "--n", "10", "--mu", "2", "--eps", "0.1"])
    assert "warning: roughness amplitude" in capsys.readouterr().out


@pytest.mark.parametrize("args, word", [
    (["--n", "3"], "n must be"), (["--n", "0"], "n must be"), (["--eps", "0"], "eps must be"),
    (["--eps", "0.3"], "eps must be"), (["--mu", "-1"], "mu must be"),
    (["--mu", "nan"], "mu must be"), (["--N", "1"], "N must be"), (["--N", "x"], "--N"),
    (["--seed", "-1"], "seed must be"), (["--dphi", "0"], "dphi must be"),
    (["--radius-small", "-0.5"], "radius_small must be"), (["--bogus"], "unrecognized"),
    (["-o", "/nonexistent/p.h5"], "--output must be"), (["--minimiser", "cg"], "minimiser must be")])
def test_cli_bad_parameters_exit_2_without_file(args, word, tmp_path):
    out = tmp_path / "p.h5"
    extra = [] if "-o" in args else ["-o", str(out)]
    r = subprocess.run([sys.executable, "-m", "roughjam", "jam", *args, *extra],
                       capture_output=True, text=True)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0] and "Traceback" not in r.stderr
    assert not out.exists() and r.stdout == ""


def test_cli_progress_is_silent_when_stderr_is_not_a_terminal(tmp_path):
    r = subprocess.run([sys.executable, "-m", "roughjam", "jam", "--N", "8", "--mu", "0",
                        "--json"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == ""
    assert json.loads(r.stdout)["status"] == "jammed"


def test_files_without_later_fields_load_with_their_old_values(packing, tmp_path):
    path = save_packing(tmp_path / "p.h5", packing)
    with h5py.File(path, "r+") as f:
        for name in [k for k in f.attrs if k.startswith("lbfgs_")] + ["stop_below_window",
                                                                      "minimiser"]:
            del f.attrs[name]
    loaded = load_packing(path)
    assert loaded.params.stop_below_window is False and loaded.params.minimiser == "fire"
    assert loaded.lbfgs == LbfgsParams()


def test_cli_minimise_fully_is_recorded(tmp_path, capsys):
    out = tmp_path / "p.h5"
    assert main(["jam", "--N", "16", "--mu", "0", "--minimise-fully", "-o", str(out)]) == 0
    assert load_packing(out).params.stop_below_window is False


def test_cli_minimiser_is_recorded(tmp_path, capsys):
    out = tmp_path / "p.h5"
    assert main(["jam", "--N", "16", "--mu", "1", "--eps", "0.1", "--minimiser", "lbfgs",
                 "--json", "-o", str(out)]) == 0
    assert json.loads(capsys.readouterr().out)["minimiser"] == "lbfgs"
    assert load_packing(out).params.minimiser == "lbfgs"
