"""A command line that helps: help texts, examples, default outputs, -q/-v, --threads."""
import argparse
import json

import pytest

from helpers import run_cli
from roughjam.cli import build_parser
from roughjam.storage import load_packing, save_packing


def subparsers():
    action = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


@pytest.mark.parametrize("command", sorted(subparsers()))
def test_every_subcommand_has_a_description_examples_and_help_for_every_option(command):
    p = subparsers()[command]
    assert p.description and p.epilog.startswith("examples:\n")
    assert len([line for line in p.epilog.splitlines() if "roughjam " in line]) >= 2
    for a in p._actions:
        assert a.help, (command, a.dest)
        shown = not any(a.default is v for v in (None, False, argparse.SUPPRESS)) \
            and a.dest != "verbosity"
        assert not shown or "default" in a.help, (command, a.dest)


def test_jam_help_shows_choices_and_two_metavars_for_n_and_big_n():
    text = subparsers()["jam"].format_help()
    assert "--particles N, --N N" in text and "--asperities n, --n n" in text
    assert "--minimiser {fire,lbfgs,md}" in text and "--model {triangle,sine," in text
    assert "examples:\n  roughjam jam " in text


def test_particles_and_asperities_are_the_old_n_and_big_n():
    a = json.loads(run_cli("jam", "--particles", 16, "--asperities", 10, "--mu", 0.5,
                           "--json").stdout)
    b = json.loads(run_cli("jam", "--N", 16, "--n", 10, "--mu", 0.5, "--json").stdout)
    assert a["N"] == b["N"] == 16 and a["n"] == b["n"] == 10 and a["phi_J"] == b["phi_J"]


def test_jam_without_output_says_nothing_is_saved_and_quiet_prints_the_result_only():
    r = run_cli("jam", "--N", 16, "--mu", 0)
    assert r.returncode == 0
    assert r.stdout.splitlines()[-1] == "  output: none (pass -o FILE.h5 to save the packing)"
    q = run_cli("jam", "--N", 16, "--mu", 0, "-q")
    assert q.returncode == 0 and q.stderr == ""
    assert q.stdout.splitlines() == r.stdout.splitlines()[:4]


def test_verbose_prints_progress_lines_when_stderr_is_not_a_terminal():
    quiet = run_cli("jam", "--N", 16, "--mu", 0)
    assert quiet.stderr == ""
    r = run_cli("jam", "--N", 16, "--mu", 0, "-v", "--json")
    lines = r.stderr.splitlines()
    assert r.returncode == 0 and lines and all(" step " in line and "phi " in line
                                               for line in lines)
    assert json.loads(r.stdout)["status"] == "jammed"
    assert run_cli("jam", "-q", "-v").returncode == 2


def test_the_summary_names_the_trajectory_file(tmp_path):
    pytest.importorskip("gsd")
    traj = tmp_path / "t.gsd"
    r = run_cli("jam", "--N", 16, "--mu", 0, "--trajectory", traj, "-o", tmp_path / "p.h5")
    assert r.returncode == 0
    frames = [line for line in r.stdout.splitlines() if line.startswith("  trajectory: ")]
    assert frames and frames[0].startswith(f"  trajectory: {traj} (") and traj.exists()
    assert f"  output: {tmp_path / 'p.h5'}" in r.stdout


@pytest.fixture(scope="module")
def packing_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("p")
    assert run_cli("jam", "--N", 16, "--mu", 0, "-q", "-o", folder / "p.h5").returncode == 0
    return folder / "p.h5"


def test_draw_and_export_write_beside_the_packing_without_output(packing_file, tmp_path):
    pytest.importorskip("gsd")
    src = tmp_path / "q.h5"
    src.write_bytes(packing_file.read_bytes())
    assert run_cli("draw", src).returncode == 0 and (tmp_path / "q.png").stat().st_size > 0
    r = run_cli("export", src)
    assert r.returncode == 0 and r.stdout.strip() == str(tmp_path / "q.gsd")
    assert (tmp_path / "q.gsd").is_file()
    second = run_cli("draw", src)          # the default is not replaced silently
    assert second.returncode == 2 and "--overwrite" in second.stderr


def test_export_of_a_sweep_folder_refuses_a_target_with_an_extension(packing_file, tmp_path):
    sweep = tmp_path / "sweep"
    (sweep / "packings").mkdir(parents=True)
    save_packing(sweep / "packings" / "a_seed0.h5", load_packing(packing_file))
    r = run_cli("export", sweep, "-o", tmp_path / "x.gsd")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "file extension" in r.stderr
    assert not (tmp_path / "x.gsd").exists()
    r = run_cli("export", sweep)
    assert r.returncode == 2 and "-o OUT_FOLDER" in r.stderr


def test_pressure_targets_as_a_positional_or_as_the_old_option(packing_file, tmp_path):
    r = run_cli("pressure", packing_file, "1e-4", "-o", tmp_path / "a", "-q")
    assert r.returncode == 0 and r.stdout == f"written to {tmp_path / 'a' / 'pressure.json'}\n"
    old = run_cli("pressure", packing_file, "--p", "1e-4", "-o", tmp_path / "b")
    assert old.returncode == 0 and old.stdout.startswith("p = ")
    assert json.loads((tmp_path / "a" / "pressure.json").read_text())["states"][0]["phi"] == \
        json.loads((tmp_path / "b" / "pressure.json").read_text())["states"][0]["phi"]
    for bad, word in (([], "pressures are required"), (["1e-4", "--p", "1e-3"], "differ")):
        r = run_cli("pressure", packing_file, *bad, "-o", tmp_path / "c")
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and word in r.stderr
        assert not (tmp_path / "c").exists()


@pytest.mark.parametrize("threads", [0, -1, 100000])
def test_threads_beyond_the_cores_are_refused_in_one_line(threads, tmp_path):
    r = run_cli("jam", "--N", 16, "--threads", threads, "-o", tmp_path / "p.h5")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--threads must be" in r.stderr
    assert not (tmp_path / "p.h5").exists()


def test_threads_turn_the_parallel_engine_on_and_restore_numba_threads(tmp_path):
    import numba

    from roughjam.cli.jam import PARALLEL_FROM

    before = numba.get_num_threads()
    most = min(2, numba.config.NUMBA_NUM_THREADS)
    numba.set_num_threads(1)
    try:
        r = run_cli("jam", "--N", 16, "--mu", 0, "--threads", most, "-o", tmp_path / "p.h5")
        assert numba.get_num_threads() == 1
    finally:
        numba.set_num_threads(before)
    assert r.returncode == 0 and f"  threads: {most} (" in r.stdout
    expected = PARALLEL_FROM if most > 1 else 0
    assert load_packing(tmp_path / "p.h5").fire.parallel_from == expected
    assert run_cli("jam", "--N", 16, "--mu", 0, "-o", tmp_path / "q.h5").returncode == 0
    assert load_packing(tmp_path / "q.h5").fire.parallel_from == 0
