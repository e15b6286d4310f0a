"""Sweeps: validation, a real Dask scheduler, kill-and-restart, resumption."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from helpers import run_cli
from roughjam.protocol import jam
from roughjam.sweep import SweepError, load_sweep

TINY = """
output = "{out}"
samples = {samples}
[[grid]]
n = [10000]
mu = [0.0, 0.5]
eps = 0.1
N = {N}
"""


def write(tmp_path, text, name="sweep.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def roughjam(*args, **kw):
    return subprocess.run([sys.executable, "-m", "roughjam", *map(str, args)],
                          capture_output=True, text=True, **kw)


@pytest.mark.slow
def test_sweep_on_a_real_dask_scheduler_matches_direct_jams(tmp_path):
    sched_file = tmp_path / "scheduler.json"
    env = dict(os.environ, DASK_DISTRIBUTED__WORKER__DAEMON="False")
    dask = Path(sys.executable).with_name("dask")
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", sched_file],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    try:
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        procs += [subprocess.Popen([dask, "worker", "--scheduler-file", sched_file,
                                    "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
                  for _ in range(2)]
        from dask.distributed import Client
        with Client(scheduler_file=str(sched_file), timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
            address = c.scheduler.address
        f = write(tmp_path, TINY.format(out=tmp_path / "out", samples=2, N=16))
        r = roughjam("sweep", f, "--scheduler", address, timeout=600)
        assert r.returncode == 0, r.stderr
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    sweep = load_sweep(f)
    table = pd.read_csv(tmp_path / "out" / "results.csv")
    assert len(table) == 4 and set(table.seed) == {0, 1}
    for _, row in table.iterrows():
        point = next(p for p in sweep.points if p.surface.mu == row.mu)
        direct = jam(point.surface, sweep.params(point), int(row.seed)).summary()
        for key in ("status", "phi_J", "z_J", "n_m", "n_rattlers", "pressure", "fire_steps"):
            assert row[key] == direct[key], key
    agg = pd.read_csv(tmp_path / "out" / "aggregate.csv")
    assert len(agg) == 2 and (agg.jammed == 2).all()


@pytest.mark.slow
def test_killed_sweep_restarts_and_finishes_each_jam_once(tmp_path):
    out = tmp_path / "out"
    f = write(tmp_path, TINY.format(out=out, samples=6, N=32))
    cmd = [sys.executable, "-m", "roughjam", "sweep", str(f), "--workers", "2"]
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
    try:
        deadline = time.time() + 300
        while time.time() < deadline and len(list((out / "packings").glob("*.h5"))) < 2:
            time.sleep(0.05)
    finally:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()
    done_before = {x.name for x in (out / "packings").glob("*.h5")}
    assert 2 <= len(done_before) < 12, "kill must land mid-sweep"
    (out / "packings" / ".stale.h5.part").write_bytes(b"half a file")
    mtimes = {x.name: x.stat().st_mtime_ns for x in (out / "packings").glob("*.h5")}
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert f"{len(done_before)} already done" in r.stdout
    files = sorted(x.name for x in (out / "packings").glob("*.h5"))
    assert len(files) == 12
    for name, t in mtimes.items():       # finished jams were not run again
        assert (out / "packings" / name).stat().st_mtime_ns == t
    table = pd.read_csv(out / "results.csv")
    assert len(table) == 12 and not table.duplicated(["mu", "seed"]).any()
    assert (table.status == "jammed").all()


@pytest.mark.slow
def test_added_points_run_alone(tmp_path):
    out = tmp_path / "out"
    f = write(tmp_path, TINY.format(out=out, samples=1, N=16))
    assert roughjam("sweep", f, "--workers", "1", timeout=600).returncode == 0
    f.write_text(f.read_text().replace("mu = [0.0, 0.5]", "mu = [0.0, 0.5, 1.0]"))
    r = roughjam("sweep", f, "--workers", "1", timeout=600)
    assert r.returncode == 0 and "1 jammed, 0 failed, 0 raised, 2 already done" in r.stdout
    assert len(pd.read_csv(out / "results.csv")) == 3


BAD = [
    ("bogus = 1\n" + TINY, "unknown key bogus"),
    (TINY + "foo = 2\n", "unknown key grid[0].foo"),
    (TINY + 'profile = "square"\n', "grid[0].profile must be one of 'triangle', 'sine'"),
    (TINY + 'profile = "sine"\n', "unknown key grid[0].eps for model 'sine'"),
    (TINY + 'model = "sine"\n', "unknown key grid[0].eps for model 'sine'"),
    (TINY + 'model = "square"\n', "grid[0].model must be one of 'triangle', 'sine', 'coulomb'"),
    (TINY + 'model = "sine"\nprofile = "triangle"\n', "name two models"),
    (TINY.replace("mu = [0.0, 0.5]", 'mu = "high"'), "grid[0].mu must be a number"),
    (TINY.replace("n = [10000]", "n = [11]"), "n must be an even integer"),
    (TINY.replace("mu = [0.0, 0.5]", "mu = [-0.5]"), "mu must be"),
    (TINY.replace("eps = 0.1", "eps = 0.0"), "eps must be"),
    (TINY.replace("N = {N}", "N = 1.5"), "grid[0].N must be an integer"),
    (TINY.replace("samples = {samples}", "samples = 0"), "samples must be"),
    (TINY + "[protocol]\ndphi = -1.0\n", "dphi must be"),
    (TINY + "[protocol]\nnot_a_field = 1\n", "unknown key protocol.not_a_field"),
    (TINY + '[protocol]\nminimiser = "cg"\n', "minimiser must be"),
    ("samples = 1\n", "grid must be"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_bad_sweep_files_fail_before_any_jam(tmp_path, text, message):
    out = tmp_path / "out"
    f = write(tmp_path, text.format(out=out, samples=2, N=16))
    r = run_cli("sweep", f, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in r.stderr
    assert not list(out.glob("packings/*.h5"))


def test_unwritable_output_folder_fails(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    f = write(tmp_path, TINY.format(out=blocker / "sub", samples=1, N=16))
    r = run_cli("sweep", f, timeout=120)
    assert r.returncode == 2 and "output folder" in r.stderr


def test_load_sweep_unites_grids_and_applies_max_f(tmp_path):
    text = TINY.format(out=tmp_path / "o", samples=1, N=16) + """
[[grid]]
n = 10
mu = [0.5, 1.0, 2.0]
eps = 0.1
N = 16
max_f = 0.1
"""
    s = load_sweep(write(tmp_path, text))
    assert [(p.surface.n, p.surface.mu) for p in s.points] == [(10000, 0.0), (10000, 0.5),
                                                               (10, 0.5)]
    with pytest.raises(SweepError):
        load_sweep(write(tmp_path, "samples = 1\n[[grid]]\nn = 2\n"))


@pytest.mark.slow
def test_ctrl_c_stops_cleanly_and_keeps_finished_jams(tmp_path):
    out = tmp_path / "out"
    # enough work (24 jams of about a second) that the sweep cannot end before the signal
    f = write(tmp_path, TINY.format(out=out, samples=12, N=64))
    p = subprocess.Popen([sys.executable, "-m", "roughjam", "sweep", str(f), "--workers", "2"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True,
                         # SIGINT as in a terminal, also when the tests run in the background
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 300
    while time.time() < deadline and not list((out / "packings").glob("*.h5")):
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)          # what a terminal's Ctrl-C sends
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130
    assert "interrupted" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    table = pd.read_csv(out / "results.csv")
    assert len(table) == len(list((out / "packings").glob("*.h5"))) >= 1


def _interrupt_a_call_not_yet_started(caplog) -> list:
    """Ctrl-C while ``distributed.utils.sync`` waits on a call that its event loop, busy,
    has not started: the records the loop's "tornado.application" logger lets through."""
    import asyncio
    import logging
    import threading

    from distributed.utils import sync
    from tornado.ioloop import IOLoop

    ready, held = threading.Event(), {}

    def run():
        asyncio.set_event_loop(asyncio.new_event_loop())
        held["loop"] = IOLoop.current()
        ready.set()
        held["loop"].start()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    ready.wait()
    loop = held["loop"]
    caplog.clear()
    with caplog.at_level(logging.ERROR, logger="tornado.application"):
        loop.add_callback(time.sleep, 2.0)          # the loop is busy: sync's call waits
        threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
        with pytest.raises(KeyboardInterrupt):
            sync(loop, asyncio.sleep, 0.01)
        done = threading.Event()
        loop.add_callback(done.set)                          # after the scheduled cancel
        done.wait(10)
    loop.add_callback(loop.stop)
    thread.join(10)
    return [r for r in caplog.records if r.name == "tornado.application"]


def test_ctrl_c_while_dask_waits_logs_nothing(caplog):
    """The one line of a sweep's Ctrl-C stays one line when the interrupt lands before
    the call distributed waits on has started (its cancel then fails and the event loop
    logs a traceback; seen in tests/test_faults.py's Ctrl-C test)."""
    from roughjam.sweep import quiet_after_interrupt

    # as in a terminal, also when the tests run in the background (SIGINT ignored)
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        if not _interrupt_a_call_not_yet_started(caplog):
            pytest.skip("this distributed cancels a call that has not started without an error")
        with quiet_after_interrupt():
            assert _interrupt_a_call_not_yet_started(caplog) == []
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, inherited)


@pytest.mark.slow
def test_a_store_made_with_another_protocol_is_refused(tmp_path):
    out = tmp_path / "out"
    f = write(tmp_path, TINY.format(out=out, samples=1, N=16))
    assert roughjam("sweep", f, "--workers", "1", timeout=600).returncode == 0
    before = sorted(x.stat().st_mtime_ns for x in (out / "packings").glob("*.h5"))
    f.write_text(f.read_text().replace("samples = 1", "samples = 2") + "[protocol]\ndphi = 2e-4\n")
    r = roughjam("sweep", f, "--workers", "1", timeout=600)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert "was made with dphi = 0.0001, this sweep has 0.0002" in r.stderr
    assert "set protocol.dphi = 0.0001" in r.stderr
    assert sorted(x.stat().st_mtime_ns for x in (out / "packings").glob("*.h5")) == before
    f.write_text(f.read_text().replace("dphi = 2e-4", "dphi = 0.0001"))
    r = roughjam("sweep", f, "--workers", "1", timeout=600)
    assert r.returncode == 0 and "2 jammed, 0 failed, 0 raised, 2 already done" in r.stdout


@pytest.mark.slow
def test_an_unreadable_packing_file_in_the_store_is_set_aside_and_run_again(tmp_path):
    out = tmp_path / "out"
    f = write(tmp_path, TINY.format(out=out, samples=1, N=16))
    sweep = load_sweep(f)
    victim = sweep.path(sweep.points[0], 0)
    victim.write_bytes(b"not an HDF5 file")
    r = roughjam("sweep", f, "--workers", "1", timeout=600)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert "is not a readable packing file" in r.stderr and victim.name in r.stderr
    assert "2 jammed, 0 failed, 0 raised, 0 already done, 1 damaged and run again" in r.stdout
    assert victim.with_name(victim.name + ".damaged").read_bytes() == b"not an HDF5 file"


SINE = """
output = "{out}"
samples = 1
[[grid]]
n = 10000
mu = 0.5
eps = 0.1
N = 16
[[grid]]
profile = "sine"
n = [100]
mu = [0.5, 1.0]
N = 16
"""


@pytest.mark.slow
def test_a_sweep_mixes_profiles_in_one_store(tmp_path):
    import roughjam as rj

    f = write(tmp_path, SINE.format(out=tmp_path / "out"))
    sweep = load_sweep(f)
    assert [p.surface.key for p in sweep.points] == ["triangle", "sine", "sine"]
    assert len({sweep.path(p, 0) for p in sweep.points}) == 3
    r = roughjam("sweep", f, "--workers", "1", timeout=600)
    assert r.returncode == 0, r.stderr
    results, agg = rj.load_results(tmp_path / "out")
    assert sorted(results.model) == ["sine", "sine", "triangle"]
    assert results[results.model == "sine"].eps.isna().all()
    assert (results[results.model == "sine"].n_mobilised == 0).all()
    assert len(agg) == 3 and (agg.jammed == 1).all()
    assert set(results.minimiser) == {"fire"} and (results.fire_steps > 0).all()


COULOMB = """
output = "{out}"
samples = 1
[[grid]]
model = "coulomb"
mu = [0.0, 1.0]
N = 16
[[grid]]
n = 10000
mu = 1.0
eps = 0.1
N = 16
"""


@pytest.mark.slow
def test_a_sweep_runs_the_coulomb_baseline_beside_rough_disks(tmp_path):
    import roughjam as rj
    from roughjam.coulomb import CoulombModel

    f = write(tmp_path, COULOMB.format(out=tmp_path / "out"))
    sweep = load_sweep(f)
    assert [p.surface for p in sweep.points][:2] == [CoulombModel(mu=0.0), CoulombModel(mu=1.0)]
    r = roughjam("sweep", f, "--workers", "1", timeout=600)
    assert r.returncode == 0, r.stderr
    results, agg = rj.load_results(tmp_path / "out")
    coulomb = results[results.model == "coulomb"]
    assert len(coulomb) == 2 and (coulomb.md_steps > 0).all() and (coulomb.fire_steps == 0).all()
    assert (coulomb.k_t == 1.0).all() and coulomb.eps.isna().all()
    assert len(agg) == 3 and (agg.jammed == 1).all()


@pytest.mark.slow
@pytest.mark.parametrize("extra, message", [
    ('model = "granular"\n', "grid[0].model must be one of 'triangle', 'sine', 'coulomb'"),
    ('eps = 0.1\n', "unknown key grid[0].eps for model 'coulomb'")])
def test_bad_coulomb_grids_are_one_line(tmp_path, extra, message):
    text = COULOMB.format(out=tmp_path / "out").replace('model = "coulomb"\n',
                                                        'model = "coulomb"\n' + extra, 1)
    if "granular" in extra:
        text = text.replace('model = "coulomb"\n', "", 1)
    f = write(tmp_path, text)
    r = roughjam("sweep", f, timeout=120)
    assert r.returncode == 2 and message in r.stderr, r.stderr


PRESSURE = TINY + """
[pressure]
p = [1e-4, 1e-3]
"""


@pytest.mark.slow
def test_a_sweep_writes_pressure_series_equal_to_compress_and_resumes_them(tmp_path):
    from roughjam.pressure import compress
    from roughjam.surfaces import TriangleSurface

    out = tmp_path / "out"
    f = write(tmp_path, PRESSURE.format(out=out, samples=1, N=16))
    assert roughjam("sweep", f, "--workers", "1", timeout=600).returncode == 0
    table = pd.read_csv(out / "pressure.csv")
    assert len(table) == 4 and table.stopped.isna().all()
    for mu in (0.0, 0.5):
        states = compress(jam(TriangleSurface(n=10000, mu=mu, eps=0.1),
                              load_sweep(f).params(load_sweep(f).points[0]), 0), [1e-4, 1e-3])
        rows = table[table.mu == mu]
        assert list(rows.pressure) == [st.record()["pressure"] for st in states]
        assert list(rows.G) == [st.moduli.shear for st in states]
    series = sorted((out / "pressure").glob("*.json"))
    packing = out / "packings" / series[1].name.replace(".json", ".h5")
    before, t = series[1].read_bytes(), packing.stat().st_mtime_ns
    series[1].unlink()
    r = roughjam("sweep", f, "--workers", "1", timeout=600)
    assert r.returncode == 0 and "1 already done" in r.stdout, r.stdout
    assert series[1].read_bytes() == before and packing.stat().st_mtime_ns == t
    assert len(pd.read_csv(out / "pressure.csv")) == 4


@pytest.mark.slow
@pytest.mark.parametrize("extra, message", [
    ("rtol = 0.01\n", "pressure.p is required"),
    ('p = "1e-3:1e-5"\n', "pressure.p must be"),
    ("p = [1e-3, 1e-4]\n", "pressure.p must give increasing pressures"),
    ("p = 1e-3\nfoo = 1\n", "unknown key pressure.foo"),
    ('p = 1e-3\nrtol = "tight"\n', "pressure.rtol must be a number"),
    ("p = 1e-3\nmax_steps = 2.5\n", "pressure.max_steps must be an integer")])
def test_bad_pressure_tables_are_one_line(tmp_path, extra, message):
    f = write(tmp_path, TINY.format(out=tmp_path / "out", samples=1, N=16)
              + "[pressure]\n" + extra)
    r = roughjam("sweep", f, timeout=120)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and message in r.stderr, r.stderr


def test_pressure_series_of_coulomb_points_are_refused(tmp_path):
    f = write(tmp_path, COULOMB.format(out=tmp_path / "out") + "[pressure]\np = 1e-3\n")
    with pytest.raises(SweepError, match="the coulomb model does not support pressure"):
        load_sweep(f)


@pytest.mark.parametrize("path", sorted((Path(__file__).parents[1] / "examples").glob("*.toml")),
                         ids=lambda p: p.name)
def test_every_example_sweep_file_is_valid(path):
    sweep = load_sweep(path, create=False)
    assert sweep.n_jobs >= len(sweep.points) >= 1


# ------------------------------------------------------------------ the results store, in process

STORE = """
output = "out"
samples = 2
[[grid]]
model = "coulomb"
mu = 0.5
N = 16
[[grid]]
n = 10000
mu = 0.5
eps = 0.1
N = 16
"""


def run_pending(sweep):
    """Every pending jam of ``sweep``, in this process (what a worker does)."""
    from roughjam.sweep import run_one

    for p, s in list(sweep.pending()):
        run_one(p, s, sweep.path(p, s), sweep.params(p))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    from roughjam.sweep import collect

    root = tmp_path_factory.mktemp("store")
    sweep = load_sweep(write(root, STORE))
    run_pending(sweep)
    collect(sweep)
    return root


@pytest.fixture
def store(built, tmp_path):
    import shutil

    shutil.copytree(built, tmp_path / "s")
    return load_sweep(tmp_path / "s" / "sweep.toml")


def test_a_damaged_finished_packing_is_reported_and_run_again_never_counted(store):
    import h5py

    from roughjam.sweep import collect

    p = store.points[1]
    victim = store.path(p, 1)
    with h5py.File(victim, "r+") as f:
        f.attrs["phi_J"] = 7.0
    messages = store.check_store()
    assert len(messages) == 1 and victim.name in messages[0] and "digest" in messages[0]
    assert not victim.exists() and victim.with_name(victim.name + ".damaged").exists()
    assert list(store.pending()) == [(p, 1)]
    table = collect(store)
    assert len(table) == 3 and (table.phi_J < 1).all()
    run_pending(store)
    assert len(collect(store)) == 4


@pytest.mark.parametrize("edit", ["cut", "cut both", "phi_J", "aggregate", "packing"])
def test_load_results_refuses_a_table_that_does_not_match_the_store(store, edit):
    import h5py

    import roughjam as rj

    out = store.output
    table = pd.read_csv(out / "results.csv")
    if edit.startswith("cut"):
        table.iloc[:2].to_csv(out / "results.csv", index=False)
        if edit == "cut both":          # and an aggregate that matches the cut table
            from roughjam.sweep import aggregate
            aggregate(table.iloc[:2]).to_csv(out / "aggregate.csv", index=False)
    elif edit == "phi_J":
        table.loc[1, "phi_J"] = 7.0
        table.to_csv(out / "results.csv", index=False)
    elif edit == "aggregate":
        agg = pd.read_csv(out / "aggregate.csv")
        agg.loc[0, "jammed"] = 1
        agg.to_csv(out / "aggregate.csv", index=False)
    else:
        with h5py.File(out / table.file[0], "r+") as f:
            f.attrs["phi_J"] = 0.8
    with pytest.raises(SweepError, match="does not match"):
        rj.load_results(out)


def test_load_results_of_a_sound_store(store):
    import roughjam as rj

    results, agg = rj.load_results(store.output)
    assert len(results) == 4 and len(agg) == 2 and (agg.jammed == 2).all()


def test_a_sweep_never_replaces_tables_it_did_not_write(store):
    from roughjam.sweep import collect

    mine = store.output / "aggregate.csv"
    mine.write_text("my own numbers\n")
    for call in (store.check_tables, lambda: collect(store)):
        with pytest.raises(SweepError, match="aggregate.csv in .* not written by a sweep"):
            call()
    assert mine.read_text() == "my own numbers\n"


def test_coulomb_grids_may_list_every_option_and_each_is_its_own_point(tmp_path):
    text = STORE.replace("mu = 0.5\nN = 16", "mu = 0.5\ndamping_rot = [0.05, 0.5]\n"
                         "local_damping = [0.0, 0.2]\ndt = [0.1, 0.05]\nN = 16", 1)
    sweep = load_sweep(write(tmp_path, text))
    assert len(sweep.points) == 9 and len({p.name for p in sweep.points}) == 9


def test_an_added_option_value_is_a_new_point_not_already_done(store):
    from roughjam.coulomb import CoulombModel

    text = (store.output.parent / "sweep.toml").read_text()
    f = write(store.output.parent, text.replace("mu = 0.5\nN = 16", "mu = 0.5\n"
                                                "damping_rot = [0.05, 0.5]\nN = 16", 1))
    sweep = load_sweep(f)
    pending = list(sweep.pending())
    assert [p.surface for p, s in pending] == [CoulombModel(mu=0.5, damping_rot=0.5)] * 2


def test_a_store_of_version_0_2_0_keeps_resuming(store):
    """Files under 0.2.0's names (no key, no digest), tables without a manifest: counted,
    and only where their model is the point's (a Coulomb file of 0.2.0 named like two
    points counts for the one it was made with)."""
    import h5py

    from roughjam.sweep import MANIFEST, collect

    out = store.output
    for p, s in store.jobs():
        old = store.legacy_path(p, s)
        store.path(p, s).rename(old)
        with h5py.File(old, "r+") as f:            # 0.2.0: no digest, the model as profile
            del f.attrs["sha256"]
            f.attrs["profile"] = f.attrs["model"]
            del f.attrs["model"]
    (out / MANIFEST).unlink()
    table = pd.read_csv(out / "results.csv")
    table["file"] = [f.replace(f"_{p}_seed", "_seed") for f, p in
                     zip(table.file, [store.points[0].key, store.points[1].key] * 2)]
    legacy = {"model": "profile"}                                               # 0.2.0's columns
    table.drop(columns=["md_steps"]).rename(columns=legacy).to_csv(out / "results.csv", index=False)
    aggregate = pd.read_csv(out / "aggregate.csv").rename(columns=legacy)
    aggregate.to_csv(out / "aggregate.csv", index=False)
    assert list(store.pending()) == [] and store.check_store() == []
    store.check_tables()
    assert len(collect(store)) == 4 and (out / MANIFEST).exists()
    text = (out.parent / "sweep.toml").read_text()
    wider = load_sweep(write(out.parent, text.replace("mu = 0.5\nN = 16", "mu = 0.5\n"
                                                      "damping_rot = [0.05, 0.5]\nN = 16", 1)))
    assert [p.surface.damping_rot for p, s in wider.pending()] == [0.5, 0.5]
    assert len(list(wider.finished())) == 4
