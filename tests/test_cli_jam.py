"""``roughjam jam`` on the command line."""
import json
import subprocess
import sys

import pytest

from roughjam.cli import main
from roughjam.storage import load_packing


def test_cli_jam_json_and_file(tmp_path, capsys):
    out = tmp_path / "p.h5"
    assert main(["jam", "--N", "16", "--mu", "0", "--seed", "1", "-o", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["status"] == "jammed" and 0.7 < s["phi_J"] < 0.9
    assert load_packing(out).analysis.measurements.z_J == s["z_J"]


def test_cli_text_summary_shows_roughness_warning(capsys):
    main(["jam", "--N", "16", "--n", "10", "--mu", "2", "--eps", "0.1"])
    assert "warning: roughness amplitude" in capsys.readouterr().out


@pytest.mark.slow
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


@pytest.mark.slow
def test_cli_progress_is_silent_when_stderr_is_not_a_terminal(tmp_path):
    r = subprocess.run([sys.executable, "-m", "roughjam", "jam", "--N", "8", "--mu", "0",
                        "--json"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == ""
    assert json.loads(r.stdout)["status"] == "jammed"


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


def test_cli_jams_a_sine_profile(tmp_path, capsys):
    out = tmp_path / "p.h5"
    assert main(["jam", "--profile", "sine", "--N", "16", "--n", "100", "--mu", "1", "--json",
                 "-o", str(out)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["model"] == "sine" and s["n_mobilised"] == 0 and "eps" not in s
    assert load_packing(out).surface.key == "sine"


@pytest.mark.parametrize("args, word", [
    (["--profile", "square"], "--profile: invalid choice"),
    (["--model", "square"], "--model must be one of triangle, sine, coulomb"),
    (["--model", "sine", "--profile", "triangle"], "name two models"),
    (["--model", "coulomb", "--eps", "0.1"], "--eps is not a parameter of model 'coulomb'"),
    (["--k-t", "2"], "--k-t is not a parameter of model 'triangle'"),
    (["--profile", "sine", "--eps", "0.1"], "--eps is not a parameter of model 'sine'")])
def test_cli_bad_profile_exits_2(args, word, capsys):
    assert main(["jam", "--N", "8", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0]


def test_progress_on_a_terminal_shows_elapsed_time_and_phi_on_its_gauge(monkeypatch, capsys):
    from roughjam.cli.progress import JamProgress, phi_gauge

    assert phi_gauge(0.1, 0.1) == "[................::::]"
    assert phi_gauge(0.86, 0.1) == "[####################]"
    assert phi_gauge(0.95, 0.1).endswith(">")
    progress = JamProgress(0.1)
    progress.on = True
    progress(dict(phi=0.5, energy_per_particle=1e-17, dphi=-5e-5, flips=2))
    err = capsys.readouterr().err
    assert " s  phi 0.500000 [###########" in err and "|dphi| 5.0e-05  flips 2" in err


@pytest.mark.slow
def test_a_reader_that_goes_away_loses_no_packing(tmp_path):
    """``roughjam jam ... | head -1``: the packing is still written, without a traceback."""
    out = tmp_path / "p.h5"
    r = subprocess.run(f"{sys.executable} -m roughjam jam --N 8 --mu 0 -o {out} | head -c 1",
                       shell=True, capture_output=True, text=True, timeout=300)
    assert "Traceback" not in r.stderr and load_packing(out).jammed
