"""Ctrl-C and SIGTERM while a compiled loop runs: the jam ends at the loop's next return,
as a KeyboardInterrupt from the API and one line with exit 130 from the command line."""
import os
import signal
import subprocess
import sys
import time

import pytest

from roughjam.interrupts import deferred

# the jam announces its first progress call (the compiled loop is then running, batch
# after batch) and sleeps nothing: the parent's signal lands inside a compiled loop
SCRIPT = """
import sys, roughjam as rj
from roughjam.bumpy import BumpyModel
from roughjam.coulomb import CoulombModel
surfaces = {"triangle": rj.TriangleSurface(n=10000, mu=1.0, eps=0.1),
            "frictionless": rj.smooth_disks(), "sine": rj.SineSurface(n=100, mu=1.0),
            "coulomb": CoulombModel(mu=1.0), "bumpy": BumpyModel(n=10, mu=1.0)}
name, how = sys.argv[1], sys.argv[2]
minimiser = "fire" if how == "observed" else how
said = []
def progress(state):
    if not said:
        said.append(print("running", flush=True))
def observer(event, config, info):
    progress(info)
try:
    rj.jam(surfaces[name], rj.JamParams(N=1024, minimiser=minimiser), seed=0,
           progress=progress, observer=observer if how == "observed" else None)
except KeyboardInterrupt:
    print("KeyboardInterrupt", flush=True)
    sys.exit(7)
print("finished")
"""


def interrupted(args, signum, delay=0.3):
    """Run ``args``, send ``signum`` ``delay`` s after it prints its first line."""
    p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    first = p.stdout.readline()
    time.sleep(delay)
    p.send_signal(signum)
    out, err = p.communicate(timeout=300)
    return p.returncode, first + out, err


@pytest.mark.slow
@pytest.mark.parametrize("name, minimiser", [("triangle", "fire"), ("frictionless", "fire"),
                                             ("triangle", "lbfgs"), ("sine", "fire"),
                                             ("triangle", "observed"), ("coulomb", "fire"),
                                             ("bumpy", "fire"), ("triangle", "md")])
def test_ctrl_c_in_a_compiled_loop_raises_keyboard_interrupt(name, minimiser):
    rc, out, err = interrupted([sys.executable, "-c", SCRIPT, name, minimiser], signal.SIGINT)
    assert rc == 7 and "KeyboardInterrupt" in out, (rc, out, err)


@pytest.mark.slow
@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("trajectory", [False, True], ids=["", "trajectory"])
def test_the_command_line_ends_a_jam_in_one_line(tmp_path, signum, code, trajectory):
    out = tmp_path / "p.h5"
    extra = ["--trajectory", str(tmp_path / "t.gsd"), "--every", "1"] if trajectory else []
    rc, stdout, err = interrupted([sys.executable, "-c", "import sys; print('go', flush=True); "
                                   "from roughjam.cli import main; sys.exit(main())",
                                   "jam", "--N", "1024", "-o", str(out), *extra], signum,
                                  delay=4.0)
    assert rc == code, (rc, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert not list(tmp_path.iterdir())


def test_a_signal_in_a_deferred_block_is_delivered_when_it_ends():
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    hits = []
    try:
        with pytest.raises(KeyboardInterrupt):
            with deferred():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.01)
                hits.append("block ended")
        assert hits == ["block ended"]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, before)
