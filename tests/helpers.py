"""Shared test helpers."""
import numpy as np

from roughjam import Configuration


def random_configuration(N=32, phi=0.9, seed=0, spread_angles=3.0):
    """Random bidisperse (R = 0.5, 0.7) disks at packing fraction phi (overlapping)."""
    rng = np.random.default_rng(seed)
    rad = np.where(np.arange(N) % 2 == 0, 0.5, 0.7)
    L = float(np.sqrt(np.pi * np.sum(rad**2) / phi))
    return Configuration(rng.random((N, 2)) * L, rng.normal(scale=spread_angles, size=N), rad, L)


def run_cli(*args, **_):
    """The ``roughjam`` command run in this process (as ``subprocess.run`` would report
    it, without the seconds of a new interpreter): returncode, stdout, stderr.  An
    exception escaping ``main`` fails the test, as a traceback would."""
    import io
    import subprocess
    from contextlib import redirect_stderr, redirect_stdout

    from roughjam.cli import main

    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main([str(a) for a in args])
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())
