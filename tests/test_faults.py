"""Fault drills: full and read-only disks, killed processes, concurrent sweeps, corrupted
files and absurd input.  Each must end in one line (and the right exit status), lose no
finished result, and count every jam once.

The disk drills mount a small tmpfs, which needs root (as in CI); without it they skip.
"""
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest

import roughjam as rj
from helpers import run_cli
from roughjam.storage import PackingFileError, file_digest
from roughjam.sweep import load_sweep


def roughjam(*args, **kw):
    return subprocess.run([sys.executable, "-m", "roughjam", *map(str, args)],
                          capture_output=True, text=True, **kw)


def popen(*args):
    return subprocess.Popen([sys.executable, "-m", "roughjam", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def wait_for(condition, timeout=300.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return False


@pytest.fixture
def disk(tmp_path):
    """A small tmpfs (512 KiB) at tmp_path/disk, and a function to remount it read-only."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    if r.returncode:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.strip()})")

    def read_only():
        subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True)

    yield mnt, read_only
    subprocess.run(["umount", "-l", str(mnt)], check=False)


def fill(folder: Path, leave: int = 0) -> None:
    """Fill the file system of ``folder`` to within ``leave`` bytes."""
    with open(folder / "filler", "wb") as f:
        free = os.statvfs(folder).f_bavail * os.statvfs(folder).f_frsize
        try:
            f.write(b"\0" * max(free - leave, 0))
            f.flush()
        except OSError:
            pass


def cpu_seconds(pid: int) -> float:
    """CPU time used so far by process ``pid``."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def no_part_files(folder: Path) -> bool:
    return not list(folder.rglob("*.part"))


# ------------------------------------------------------------------ one jam


@pytest.mark.slow
def test_jam_on_a_full_disk_prints_its_result_and_one_line(disk):
    mnt, _ = disk
    fill(mnt)
    r = roughjam("jam", "--N", "16", "--mu", "0", "--json", "-o", mnt / "p.h5", timeout=300)
    assert r.returncode == 1
    assert '"status": "jammed"' in r.stdout           # the result is printed before the write
    line = one_line(r.stderr)
    assert "No space left on device" in line and str(mnt / "p.h5") in line
    assert not (mnt / "p.h5").exists() and no_part_files(mnt)


@pytest.mark.slow
def test_jam_into_a_folder_turned_read_only_mid_run(disk):
    mnt, read_only = disk
    p = popen("jam", "--N", "256", "--n", "10000", "--mu", "1", "--eps", "0.01", "-o", mnt / "p.h5")
    assert wait_for(lambda: cpu_seconds(p.pid) > 4.0 or p.poll() is not None)   # well into the jam
    read_only()
    out, err = p.communicate(timeout=300)
    assert p.returncode == 1 and "phi_J" in out
    assert "Read-only file system" in one_line(err)
    assert not (mnt / "p.h5").exists()


@pytest.mark.slow
def test_a_trajectory_that_cannot_be_written_loses_no_result(disk, tmp_path):
    mnt, _ = disk
    fill(mnt)
    r = roughjam("jam", "--N", "16", "--mu", "0", "--trajectory", mnt / "t.gsd", "--every", "1",
                 "-o", tmp_path / "p.h5", timeout=300)
    assert r.returncode == 1 and "phi_J" in r.stdout
    line = one_line(r.stderr)
    assert "No space left on device" in line and "t.gsd" in line
    assert rj.load_packing(tmp_path / "p.h5").jammed and no_part_files(mnt)


def test_an_existing_file_is_never_overwritten_unasked(tmp_path):
    target = tmp_path / "notes.txt"
    target.write_text("someone's data")
    r = run_cli("jam", "--N", "8", "--mu", "0", "-o", target, timeout=300)
    assert r.returncode == 2 and "--overwrite" in one_line(r.stderr)
    assert target.read_text() == "someone's data" and r.stdout == ""
    r = run_cli("jam", "--N", "8", "--mu", "0", "-o", target, "--overwrite", timeout=300)
    assert r.returncode == 0 and rj.load_packing(target).jammed


# ------------------------------------------------------------------ sweeps

SWEEP = """
output = "{out}"
samples = {samples}
[[grid]]
n = 10000
mu = [0.0, 0.5]
eps = 0.1
N = {N}
"""


def sweep_file(tmp_path, out, samples=3, N=16, name="sweep.toml"):
    f = tmp_path / name
    f.write_text(SWEEP.format(out=out, samples=samples, N=N))
    return f


@pytest.mark.slow
def test_sweep_on_a_full_disk_stops_at_the_first_fault_and_keeps_what_is_finished(disk, tmp_path):
    mnt, _ = disk
    f = sweep_file(tmp_path, mnt / "out", samples=6)
    (mnt / "out" / "packings").mkdir(parents=True)
    fill(mnt, leave=3 * 40_000 + 65_536)        # room for about three packings
    r = roughjam("sweep", f, "--workers", "1", timeout=600)
    assert r.returncode == 1
    line = one_line(r.stderr)
    assert "storage fault" in line and "No space left on device" in line
    kept = list((mnt / "out" / "packings").glob("*.h5"))
    assert 1 <= len(kept) < 12 and no_part_files(mnt)
    for path in kept:
        assert rj.load_packing(path).status in ("jammed", "failed")


@pytest.mark.slow
def test_sweep_into_a_folder_turned_read_only_mid_run(disk, tmp_path):
    mnt, read_only = disk
    f = sweep_file(tmp_path, mnt / "out", samples=10, N=32)
    p = popen("sweep", f, "--workers", "1")
    assert wait_for(lambda: list((mnt / "out" / "packings").glob("*.h5")))
    read_only()
    out, err = p.communicate(timeout=600)
    assert p.returncode == 1
    assert "Read-only file system" in one_line(err)
    for path in (mnt / "out" / "packings").glob("*.h5"):
        assert rj.load_packing(path).status in ("jammed", "failed")


def same_packing(a: Path, b: Path) -> None:
    """Every dataset and attribute equal, bit for bit, but the wall time (and the digest,
    which covers it); each file passes its digest."""
    rj.load_packing(a), rj.load_packing(b)
    with h5py.File(a) as fa, h5py.File(b) as fb:
        names = []
        fa.visit(names.append)
        check = []
        fb.visit(check.append)
        assert names == check
        for name in names:
            if isinstance(fa[name], h5py.Dataset):
                assert fa[name].dtype == fb[name].dtype
                assert fa[name][()].tobytes() == fb[name][()].tobytes(), name
        keys = set(fa.attrs) - {"wall_time", "sha256"}
        assert keys == set(fb.attrs) - {"wall_time", "sha256"}
        for k in keys:
            assert np.array_equal(fa.attrs[k], fb.attrs[k]), k


def descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (from /proc), parents before children."""
    children = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(d.name))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(0), []):
            out.append(c)
            todo.append(c)
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted sweep: 2 points x 4 seeds, N = 32."""
    root = tmp_path_factory.mktemp("reference")
    f = sweep_file(root, root / "out", samples=4, N=32)
    r = roughjam("sweep", f, "--workers", "2", timeout=600)
    assert r.returncode == 0, r.stderr
    return root / "out"


@pytest.mark.slow
@pytest.mark.parametrize("victim", ["client", "worker"])
def test_kill_9_mid_sweep_then_restart_gives_the_uninterrupted_files(tmp_path, reference, victim):
    out = tmp_path / "out"
    f = sweep_file(tmp_path, out, samples=4, N=32)
    p = popen("sweep", f, "--workers", "2")
    try:
        assert wait_for(lambda: list((out / "packings").glob("*.h5")))
        if victim == "client":
            os.killpg(p.pid, signal.SIGKILL)
        else:
            workers = [q for q in descendants(p.pid) if b"spawn_main" in
                       Path(f"/proc/{q}/cmdline").read_bytes()]
            assert workers
            os.kill(workers[-1], signal.SIGKILL)
        p.communicate(timeout=600)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    r = roughjam("sweep", f, "--workers", "2", timeout=600)
    assert r.returncode == 0, r.stderr
    files = sorted(x.name for x in (out / "packings").glob("*.h5"))
    assert files == sorted(x.name for x in (reference / "packings").glob("*.h5"))
    assert len(files) == 8
    for name in files:
        same_packing(out / "packings" / name, reference / "packings" / name)
    table = pd.read_csv(out / "results.csv")
    assert len(table) == 8 and not table.duplicated(["mu", "seed"]).any()


@pytest.mark.slow
def test_repeated_points_are_merged_and_near_duplicates_kept_apart(tmp_path):
    text = SWEEP.format(out=tmp_path / "out", samples=1, N=8).replace(
        "mu = [0.0, 0.5]", "mu = [0.1, 0.1, 0.10, 0.1000000000000001]")
    f = tmp_path / "s.toml"
    f.write_text(text)
    sweep = load_sweep(f)
    assert len(sweep.points) == 2 and sweep.duplicates == 2
    assert len({sweep.path(p, 0) for p in sweep.points}) == 2
    r = roughjam("sweep", f, "--workers", "1", timeout=600)
    assert r.returncode == 0, r.stderr
    assert "2 repeated grid point(s) merged" in one_line(r.stderr)
    table = pd.read_csv(tmp_path / "out" / "results.csv")
    assert len(table) == 2 and sorted(table.mu) == [0.1, 0.1000000000000001]
    agg = pd.read_csv(tmp_path / "out" / "aggregate.csv")
    assert len(agg) == 2 and (agg.jammed == 1).all()


def test_file_names_give_back_the_exact_values():
    a = rj.TriangleSurface(10000, 0.1, 0.1)
    b = rj.TriangleSurface(10000, 0.1000001, 0.1)
    c = rj.TriangleSurface(10000, 1e-7, 0.1)
    assert a.name == "n10000_mu0.1_eps0.1" and b.name != a.name and "1e-07" in c.name


@pytest.mark.slow
def test_a_second_sweep_on_the_same_store_is_refused(tmp_path):
    f = sweep_file(tmp_path, tmp_path / "out", samples=10, N=32)
    first = popen("sweep", f, "--workers", "1")
    try:
        lock = tmp_path / "out" / ".lock"
        assert wait_for(lambda: lock.exists() and lock.read_text().strip())
        r = roughjam("sweep", f, "--workers", "1", timeout=120)
        assert r.returncode == 2
        assert f"another sweep (process {first.pid})" in one_line(r.stderr)
    finally:
        os.killpg(first.pid, signal.SIGINT)
        first.communicate(timeout=120)


@pytest.mark.slow
def test_ctrl_c_on_a_large_sweep_exits_within_seconds_with_the_tables(tmp_path):
    f = sweep_file(tmp_path, tmp_path / "out", samples=100_000, N=16)
    p = popen("sweep", f, "--workers", "2")
    assert wait_for(lambda: len(list((tmp_path / "out" / "packings").glob("*.h5"))) >= 2)
    t = time.monotonic()
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert time.monotonic() - t < 15
    assert p.returncode == 130 and "interrupted" in one_line(err)
    table = pd.read_csv(tmp_path / "out" / "results.csv")
    assert len(table) == len(list((tmp_path / "out" / "packings").glob("*.h5")))


# ------------------------------------------------------------------ damaged files


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    root = tmp_path_factory.mktemp("results")
    f = sweep_file(root, root / "out", samples=1, N=16)
    assert roughjam("sweep", f, "--workers", "1", timeout=600).returncode == 0
    return root / "out"


def copy_of(results, tmp_path):
    import shutil

    shutil.copytree(results, tmp_path / "res")
    return tmp_path / "res"


def corrupt_f_n(path: Path) -> None:
    """Overwrite the first f_n inside the file's bytes with 1e-300."""
    with h5py.File(path) as f:
        offset = f["contacts/f_n"].id.get_chunk_info(0).byte_offset
    data = bytearray(path.read_bytes())
    data[offset:offset + 8] = np.float64(1e-300).tobytes()
    path.write_bytes(bytes(data))


def test_a_corrupted_packing_is_refused_naming_the_file(results, tmp_path):
    res = copy_of(results, tmp_path)
    victim = sorted((res / "packings").glob("*mu0.5*.h5"))[0]
    corrupt_f_n(victim)
    with pytest.raises(PackingFileError, match=victim.name):
        rj.load_packing(victim)
    r = run_cli("figures", res, "-o", tmp_path / "figs")
    assert r.returncode == 2 and victim.name in one_line(r.stderr)
    assert not list((tmp_path / "figs").glob("*.png"))


def test_a_truncated_packing_is_refused_naming_the_file(results, tmp_path):
    res = copy_of(results, tmp_path)
    victim = sorted((res / "packings").glob("*mu0.5*.h5"))[0]
    victim.write_bytes(victim.read_bytes()[:5000])
    r = run_cli("figures", res, "-o", tmp_path / "figs")
    assert r.returncode == 2 and victim.name in one_line(r.stderr)
    assert not list((tmp_path / "figs").glob("*"))       # nothing written before the refusal


@pytest.mark.parametrize("text, word", [
    ('a,b\n"unclosed,1\n', "not a readable results table"),
    ("", "not a readable results table"),
    ("status,n\njammed,10\n", "lacks the column"),
    (None, "phi_J = 1e+292 is out of range")])
def test_figures_on_a_malformed_results_table_is_one_line(results, tmp_path, text, word):
    res = copy_of(results, tmp_path)
    if text is None:
        table = pd.read_csv(res / "results.csv")
        table.loc[0, "phi_J"] = 1e292
        table.to_csv(res / "results.csv", index=False)
    else:
        (res / "results.csv").write_text(text)
    r = run_cli("figures", res, "-o", tmp_path / "figs")
    assert r.returncode == 2 and word in one_line(r.stderr)


@pytest.mark.slow
def test_the_aggregate_refuses_an_out_of_range_measurement(results, tmp_path):
    res = copy_of(results, tmp_path)
    victim = sorted((res / "packings").glob("*mu0.5*.h5"))[0]
    with h5py.File(victim, "r+") as f:        # with a digest that matches: an intact file
        f.attrs["z_J"] = float("nan")
        f.attrs["sha256"] = file_digest(f)
    f = tmp_path / "again.toml"
    f.write_text(SWEEP.format(out=res, samples=1, N=16))
    r = roughjam("sweep", f, "--workers", "1", timeout=300)
    assert r.returncode == 2 and victim.name in one_line(r.stderr) and "z_J" in r.stderr


# ------------------------------------------------------------------ absurd input


def closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.mark.parametrize("args, word", [
    (["--n", str(2**64)], "n must be"),
    (["--seed", str(2**64)], "seed must be"),
    (["--mu", "1e300"], "roughness amplitude"),
    (["--n", "10", "--mu", "10", "--N", "2"], "N must be large enough"),
    (["--radius-small", "1e300"], "radius_small must be"),
    (["--N", str(10**20)], "N must be"),
    (["--eps", "1e-320"], "eps must be")])
def test_absurd_jam_parameters_are_one_line_before_any_work(args, word, tmp_path):
    r = run_cli("jam", *args, "-o", tmp_path / "p.h5", timeout=120)
    assert r.returncode == 2 and word in one_line(r.stderr)
    assert not list(tmp_path.iterdir()) and r.stdout == ""


@pytest.mark.parametrize("text, word", [
    (SWEEP.replace("samples = {samples}", "samples = 100000000000000000"), "samples must be"),
    (SWEEP.replace("N = {N}", "N = 100000000000000000000"), "N must be"),
    (SWEEP.replace("mu = [0.0, 0.5]", "mu = 1e300"), "roughness amplitude"),
    (SWEEP.replace("N = {N}", "N = 2") + "[protocol]\nphi_start = 0.5\n", "N must be large enough"),
    (SWEEP.replace("[[grid]]", "[[grid]]\nprofile = [1]"), "profile must be one of"),
    (SWEEP.replace("samples = {samples}", "samples = 600000").replace(
        "mu = [0.0, 0.5]", "mu = [0.0, 0.5]"), "within 1000000 jams")])
def test_absurd_sweeps_are_one_line_before_any_work(tmp_path, text, word):
    f = tmp_path / "s.toml"
    f.write_text(text.format(out=tmp_path / "out", samples=1, N=16))
    r = run_cli("sweep", f, timeout=120)
    assert r.returncode == 2 and word in one_line(r.stderr)
    assert not list((tmp_path / "out").glob("packings/*.h5"))


@pytest.mark.parametrize("option, value, word", [
    ("dt", "5", "dt must be below sqrt(m / max(1, k_t))"),
    ("damping", "1e6", "damping must be below 2 m / dt"),
    ("damping_rot", "100", "damping_rot must be below m / dt")])
def test_coulomb_options_beyond_the_stable_range_are_one_line_in_jam_and_sweep(
        option, value, word, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = run_cli("jam", "--model", "coulomb", f"--{option.replace('_', '-')}", value, "-o", "p.h5")
    assert r.returncode == 2 and r.stdout == "" and word in one_line(r.stderr)
    f = tmp_path / "s.toml"
    f.write_text(f'output = "out"\nsamples = 1\n[[grid]]\nmodel = "coulomb"\nmu = 0.5\n'
                 f'{option} = {value}\nN = 16\n')
    r = run_cli("sweep", f, "--workers", "1")
    assert r.returncode == 2 and r.stdout == "" and word in one_line(r.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_a_sweep_file_that_is_not_utf8_is_one_line(tmp_path):
    f = tmp_path / "s.toml"
    f.write_bytes(SWEEP.format(out=tmp_path / "out", samples=1, N=16).encode() + b"# \xff\xfe\n")
    r = run_cli("sweep", f, timeout=120)
    assert r.returncode == 2 and "not UTF-8" in one_line(r.stderr)


@pytest.mark.slow
def test_an_unreachable_scheduler_is_one_line_after_a_bounded_wait(tmp_path):
    f = sweep_file(tmp_path, tmp_path / "out", samples=1)
    address = f"tcp://127.0.0.1:{closed_port()}"
    t = time.monotonic()
    r = roughjam("sweep", f, "--scheduler", address, "--connect-timeout", "2", timeout=120)
    assert r.returncode == 1 and address in one_line(r.stderr)
    assert time.monotonic() - t < 60


@pytest.mark.slow
def test_a_tls_scheduler_without_certificates_is_one_line(tmp_path):
    f = sweep_file(tmp_path, tmp_path / "out", samples=1)
    r = roughjam("sweep", f, "--scheduler", f"tls://127.0.0.1:{closed_port()}",
                 "--connect-timeout", "2", timeout=120)
    assert r.returncode == 1 and "tls://127.0.0.1" in one_line(r.stderr)


def no_cluster(*_):
    raise AssertionError("a cluster was started")


@pytest.mark.parametrize("workers", ["100000", "0"])
def test_absurd_workers_are_one_line_naming_the_bound_before_any_cluster(tmp_path, monkeypatch,
                                                                         workers):
    import roughjam.sweep

    monkeypatch.setattr(roughjam.sweep, "_connect", no_cluster)
    f = sweep_file(tmp_path, tmp_path / "out", samples=1)
    r = run_cli("sweep", f, "--workers", workers)
    bound = 4 * os.cpu_count()
    assert r.returncode == 2 and r.stdout == ""
    assert f"--workers must be an integer in [1, {bound}]" in one_line(r.stderr)
    assert not (tmp_path / "out").exists()


def test_workers_are_bounded_by_the_memory_too(tmp_path, monkeypatch):
    import roughjam.sweep

    monkeypatch.setattr(roughjam.sweep, "_connect", no_cluster)
    monkeypatch.setattr(roughjam.sweep, "physical_memory", lambda: 2**30)    # 1 GiB: 3 workers
    monkeypatch.setattr(os, "cpu_count", lambda: 64)
    r = run_cli("sweep", sweep_file(tmp_path, tmp_path / "out", samples=1), "--workers", "4")
    assert r.returncode == 2 and "in [1, 3] (1.0 GiB of memory" in one_line(r.stderr)
    sweep = load_sweep(sweep_file(tmp_path, tmp_path / "out", samples=1))
    with pytest.raises(roughjam.sweep.SweepError, match=r"workers must be an integer in \[1, 3\]"):
        roughjam.sweep.execute(sweep, workers=4)
    assert not (tmp_path / "out" / ".lock").exists()


@pytest.mark.parametrize("trajectory", ["same.gsd", "sub/../same.gsd", "link.gsd", "hard.gsd"])
def test_jam_output_and_trajectory_naming_one_file_are_refused_before_the_jam(
        tmp_path, monkeypatch, trajectory):
    import roughjam.protocol

    def no_jam(*_, **__):
        raise AssertionError("the jam ran")

    monkeypatch.setattr(roughjam.protocol, "jam", no_jam)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    (tmp_path / "link.gsd").symlink_to(tmp_path / "same.gsd")      # dangling until written
    if trajectory == "hard.gsd":
        (tmp_path / "same.gsd").write_bytes(b"an older packing")
        os.link(tmp_path / "same.gsd", tmp_path / "hard.gsd")
    before = sorted(tmp_path.rglob("*"))
    r = run_cli("jam", "--N", "16", "-o", "same.gsd", "--overwrite", "--trajectory", trajectory)
    assert r.returncode == 2 and r.stdout == ""
    assert "are the same file" in one_line(r.stderr)
    assert sorted(tmp_path.rglob("*")) == before


def test_draw_refuses_an_absurd_resolution(results, tmp_path):
    packing = sorted((results / "packings").glob("*.h5"))[0]
    r = run_cli("draw", packing, "-o", tmp_path / "p.png", "--dpi", "100000", timeout=120)
    assert r.returncode == 2 and "--dpi must be" in one_line(r.stderr)


SURFACE, PARAMS = rj.TriangleSurface(10000, 0.5, 0.1), rj.JamParams(N=16)


@pytest.mark.parametrize("call, word", [
    (lambda v: rj.jam(v, PARAMS), "surface must be a model of roughjam.models, one of the models triangle, sine"),
    (lambda v: rj.jam(SURFACE, v), "params must be a JamParams"),
    (lambda v: rj.jam(SURFACE, PARAMS, v), "seed must be an integer"),
    (lambda v: rj.jam(SURFACE, PARAMS, 0, v), "fire must be a FireParams"),
    (lambda v: rj.jam(SURFACE, PARAMS, 0, lbfgs=v), "lbfgs must be an LbfgsParams"),
    (lambda v: rj.protocol.check_jam(v, PARAMS, 0), "surface must be a model"),
    (lambda v: rj.protocol.check_jam(SURFACE, v, 0), "params must be a JamParams"),
    (lambda v: rj.minimise(v, SURFACE), "config must be a Configuration"),
    (lambda v: rj.minimise(rj.Configuration(np.zeros((2, 2)) + [[0, 0], [1, 1]], np.zeros(2),
                                            np.full(2, 0.5), 10.0), v),
     "surface must be a rough surface"),
    (lambda v: rj.save_packing("never-written.h5", v), "packing must be a Packing")])
@pytest.mark.parametrize("value", ["triangle", None, {"N": 16}])
def test_arguments_of_the_wrong_kind_are_one_line_type_errors_naming_them(call, word, value,
                                                                         tmp_path, monkeypatch):
    import roughjam.protocol  # noqa: F401  (rj.protocol)

    monkeypatch.chdir(tmp_path)
    with pytest.raises(TypeError) as e:
        call(value)
    assert word in str(e.value) and "\n" not in str(e.value)
    assert type(value).__name__ in str(e.value)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("path", [None, 3.0, {"file": "p.h5"}])
def test_save_packing_to_something_that_is_no_path_is_a_type_error(path):
    with pytest.raises(TypeError, match=r"^path must be a file path \(str or os.PathLike\) "
                                        rf"\(got {type(path).__name__} "):
        rj.save_packing(path, None)


@pytest.mark.parametrize("command, given, word", [
    (["draw", "{}", "-o", "p.png"], "folder", "is a folder, not a packing file"),
    (["pressure", "{}", "--p", "1e-3:1e-2:2", "-o", "out"], "folder",
     "is a folder, not a packing file"),
    (["export", "{}", "-o", "p.gsd"], "fifo", "is not a regular file, not a packing file"),
    (["figures", "{}"], "file", "is a file, not a results folder"),
    (["draw", "{}", "-o", "p.png"], "missing", "packing file {} does not exist"),
    (["figures", "{}"], "missing", "results folder {} does not exist")])
def test_an_input_of_the_wrong_kind_is_one_line_saying_what_it_is(command, given, word,
                                                                 tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    target = tmp_path / "given"
    if given == "folder":
        target.mkdir()
    elif given == "file":
        target.write_bytes(b"a packing, say")
    elif given == "fifo":
        os.mkfifo(target)
    before = sorted(tmp_path.rglob("*"))
    r = run_cli(*(a.format(target) for a in command))
    assert r.returncode == 2 and r.stdout == ""
    assert one_line(r.stderr) == f"roughjam: error: {target} {word}" if "{}" not in word else \
        one_line(r.stderr) == f"roughjam: error: {word.format(target)}"
    assert sorted(tmp_path.rglob("*")) == before


def test_minus_zero_is_zero_in_names():
    assert rj.TriangleSurface(10, -0.0, 0.1).name == rj.TriangleSurface(10, 0.0, 0.1).name


def test_coincident_particles_are_named():
    pos = np.random.default_rng(0).random((16, 2)) * 10
    pos[4], pos[9] = (2.5, 3.0), (12.5, 3.0)       # the same centre, one box apart
    c = rj.Configuration(pos, np.zeros(16), np.full(16, 0.5), 10.0)
    for surface in (rj.smooth_disks(), rj.TriangleSurface(100, 1.0, 0.1)):
        for call in (rj.evaluate, rj.contacts, rj.minimise):
            with pytest.raises(ValueError, match="particles 4 and 9 are at the same centre"):
                call(c, surface)


def test_numpy_scalars_are_accepted_where_python_numbers_are():
    params = rj.JamParams(N=np.int64(16), dphi=np.float64(1e-4), radius_small=np.float32(0.5))
    p = rj.jam(rj.TriangleSurface(np.int64(10000), np.float64(0.5), np.float64(0.1)), params,
               seed=np.int64(3))
    assert p.jammed and p.seed == 3 and type(p.seed) is int
    assert rj.Configuration(np.zeros((2, 2)) + [[0, 0], [1, 1]], np.zeros(2), np.ones(2),
                            np.int64(10)).box_length == 10.0


def test_a_jam_whose_every_particle_is_a_rattler_fails_with_its_reason():
    p = rj.jam(rj.smooth_disks(), rj.JamParams(N=16, rattler_threshold=100), seed=1)
    assert p.status == "failed" and "every particle is a rattler" in p.reason
    assert p.analysis is None


def small_box_numbers(reason: str) -> tuple[str, str]:
    import re

    m = re.fullmatch(r"box_length (\S+) at phi=\S+ is below (\S+), too small for N=\d+", reason)
    assert m, reason
    return m.group(1), m.group(2)


def test_a_jam_whose_box_becomes_too_small_fails_with_two_different_lengths():
    p = rj.jam(rj.smooth_disks(), rj.JamParams(N=4, dphi=1e-2), seed=0)
    assert p.status == "failed" and p.analysis is None
    length, bound = small_box_numbers(p.reason)
    assert float(length) < float(bound) and length != bound


def test_a_box_just_below_its_bound_prints_two_different_numbers():
    from types import SimpleNamespace

    from roughjam.protocol import _outcome
    from roughjam.protocol_loop import RUNNING, SMALL_BOX, ProtocolState

    radii = np.array([0.5, 0.7, 0.5, 0.7])
    bound = 5.005
    phi = np.pi * np.sum(radii**2) / (bound * (1 - 1e-9))**2     # L 5e-9 below the bound
    ps = ProtocolState(phi, 1e-4, 0.0, 10.0, 0.0, 0.0, SMALL_BOX, RUNNING, 0.0, 0.0, 0.0, 0.0)
    status, reason = _outcome(ps, SimpleNamespace(radii=radii, min_box_length=bound),
                              rj.JamParams(N=4), "fire")
    length, shown = small_box_numbers(reason)
    assert status == "failed" and float(length) < float(shown) == bound and length != shown


# ------------------------------------------------------------------ pressure series


@pytest.fixture(scope="module")
def jammed_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("jammed") / "p.h5"
    rj.save_packing(path, rj.jam(rj.smooth_disks(), rj.JamParams(N=32), seed=0))
    return path


@pytest.mark.parametrize("spec, word", [("1e6", "p must be at most 1"),
                                        ("1e-6:1e-2:100000000", "at most 1000 pressures")])
def test_pressures_out_of_bounds_are_one_line_before_any_folder(jammed_file, tmp_path, spec,
                                                                 word):
    r = run_cli("pressure", jammed_file, "--p", spec, "-o", tmp_path / "out")
    assert r.returncode == 2 and word in one_line(r.stderr)
    assert not (tmp_path / "out").exists()


def test_a_sweep_with_too_many_pressures_is_refused(tmp_path):
    f = sweep_file(tmp_path, tmp_path / "out", samples=1)
    f.write_text(f.read_text() + '[pressure]\np = "1e-5:1e-2:5000"\n')
    r = run_cli("sweep", f)
    assert r.returncode == 2 and "at most 1000 pressures" in one_line(r.stderr)


def test_a_pressure_series_into_a_read_only_folder_is_one_line(disk, jammed_file):
    mnt, read_only = disk
    read_only()
    r = run_cli("pressure", jammed_file, "--p", "1e-4:1e-3:2", "-o", mnt / "out")
    assert r.returncode == 1 and "Read-only file system" in one_line(r.stderr)


def test_a_full_disk_keeps_the_states_written_and_lists_only_them(disk, jammed_file):
    import json

    mnt, _ = disk
    fill(mnt, leave=60_000)             # room for the summary and about one state
    r = run_cli("pressure", jammed_file, "--p", "1e-4:1e-2:6", "-o", mnt / "out")
    assert r.returncode == 1 and "No space left on device" in r.stderr
    written = sorted(p.name for p in (mnt / "out").glob("p*.h5"))
    if (mnt / "out" / "pressure.json").exists():
        listed = [s["file"] for s in json.loads((mnt / "out" / "pressure.json").read_text())["states"]]
        assert listed == written
    for name in written:
        assert rj.load_packing(mnt / "out" / name).jammed
    assert no_part_files(mnt)


def test_a_rerun_after_a_stop_does_not_list_old_states_as_its_own(jammed_file, tmp_path):
    out = tmp_path / "out"
    assert run_cli("pressure", jammed_file, "--p", "1e-4", "-o", out).returncode == 0
    (out / "pressure.json").unlink()                    # as if stopped before the summary
    old = (out / "p0.h5").read_bytes()
    r = run_cli("pressure", jammed_file, "--p", "2e-4", "-o", out)    # another target
    assert r.returncode == 2 and "--overwrite" in one_line(r.stderr)
    assert not (out / "pressure.json").exists() and (out / "p0.h5").read_bytes() == old


def test_a_pressure_series_stopped_before_its_end_continues_with_the_same_command(jammed_file,
                                                                                  tmp_path):
    import json

    out = tmp_path / "out"
    args = ("pressure", jammed_file, "--p", "1e-4:4e-4:3", "-o", out)
    assert run_cli(*args).returncode == 0
    first = json.loads((out / "pressure.json").read_text())["states"]
    (out / "pressure.json").unlink()                    # stopped after writing p0 and p1
    (out / "p2.h5").unlink()
    kept = [(out / f"p{k}.h5").read_bytes() for k in (0, 1)]
    r = run_cli(*args)
    assert r.returncode == 0 and "continuing the series" in one_line(r.stderr)
    again = json.loads((out / "pressure.json").read_text())["states"]
    assert [s["file"] for s in again] == ["p0.h5", "p1.h5", "p2.h5"]
    assert again[:2] == first[:2] and [(out / f"p{k}.h5").read_bytes() for k in (0, 1)] == kept
    assert abs(again[2]["pressure"] / 4e-4 - 1) < 2e-3 * 2


def test_a_pressure_folder_of_another_series_is_refused(jammed_file, tmp_path):
    out = tmp_path / "out"
    assert run_cli("pressure", jammed_file, "--p", "1e-4", "-o", out).returncode == 0
    (out / "pressure.json").unlink()
    r = run_cli("pressure", jammed_file, "--p", "3e-4:6e-4:2", "-o", out)
    assert r.returncode == 2 and "is not the state of this series" in one_line(r.stderr)
