"""Compile every kernel variant into numba's on-disk cache ahead of use.

    roughjam compile [--jobs J] [--force]

The compiled loops are specialised per model (frictionless disks, the triangle and the sine
profiles, the Coulomb model, bumpy disks), per minimiser (FIRE, L-BFGS, damped MD), per
engine (serial, parallel) and per path (the compiled protocol, the Python steps of an
observer).  Each variant
compiles on its first call and is cached beside the sources (``cache=True``), so a fresh
installation pays the compilation once: in the first jam of each kind, or here, in ``J``
processes at once (default: the cores).  Run it before a test suite or before starting
many sweep workers on a shared installation, so that none of them compiles the same code.
``docs/performance.md`` gives the time it takes.
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

# groups of variants, each compiled in one process; "parallel" alone is about half the work
GROUPS = ("parallel", "serial")


def _surfaces():
    from .surfaces import SineSurface, TriangleSurface, smooth_disks

    return [smooth_disks(), TriangleSurface(n=10000, mu=1.0, eps=0.1), SineSurface(n=10, mu=0.5)]


def _random_start(N: int, phi: float):
    from .protocol import JamParams, random_start

    return random_start(JamParams(N=N, phi_start=phi), 0)


def compile_group(group: str) -> None:
    """Call every variant of ``group`` once on a small system (seconds when cached)."""
    from .fire import FireParams
    from .minimisers import minimise
    from .protocol import JamParams, jam

    def observer(event, config, info):
        return None

    if group == "parallel":
        for surface in _surfaces():
            minimise(_random_start(128, 0.8), surface,
                     fire=FireParams(parallel_from=64, max_iter=50))
        rough = _surfaces()[1]
        for watch in (None, observer):
            jam(rough, JamParams(N=24), 0, fire=FireParams(parallel_from=16), observer=watch)
        return
    if group != "serial":
        raise ValueError(f"group must be one of {', '.join(GROUPS)} (got {group!r})")
    from .bumpy import BumpyModel
    from .coulomb import CoulombModel
    from .mechanics import moduli, modes

    for surface in _surfaces():
        for minimiser in ("fire", "lbfgs"):
            for watch in (None, observer):
                p = jam(surface, JamParams(N=16, minimiser=minimiser), 0, observer=watch)
        moduli(p)
        modes(p.config, surface)
    for mu in (0.0, 0.5):
        jam(CoulombModel(mu=mu), JamParams(N=16), 0)
    jam(BumpyModel(n=10, mu=0.5), JamParams(N=16), 0)
    from .md import MdParams
    for surface in _surfaces():                     # damped MD (the jam's steps are Python's)
        minimise(_random_start(16, 0.8), surface, minimiser="md", md=MdParams(max_md_steps=50))


def stamp() -> Path:
    """The file that marks a finished warm-up of these sources with this numba and Python
    (in the package's ``__pycache__``, beside numba's cache): a digest of the modules that
    compile code, so that an edit elsewhere (the command line, plots) keeps it."""
    import numba

    package = Path(__file__).parent
    digest = hashlib.sha256(f"{numba.__version__} {sys.version}".encode())
    for path in sorted(package.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" in text:
            digest.update(path.relative_to(package).as_posix().encode() + text)
    return package / "__pycache__" / f"warmup-{digest.hexdigest()[:16]}.stamp"


def warm_up(jobs: int | None = None, force: bool = False) -> float | None:
    """Compile every group, ``jobs`` processes at a time; returns the wall time in s, or
    None if these sources were warmed up before (unless ``force``)."""
    done = stamp()
    if done.exists() and not force:
        return None
    jobs = max(1, min(len(GROUPS), jobs or os.cpu_count() or 1))
    t0 = time.perf_counter()

    def run(group):
        return subprocess.run([sys.executable, "-c", "import sys; from roughjam.warmup import "
                               "compile_group; compile_group(sys.argv[1])", group],
                              capture_output=True, text=True)

    with ThreadPoolExecutor(jobs) as pool:
        for group, r in zip(GROUPS, pool.map(run, GROUPS)):
            if r.returncode:
                raise RuntimeError(f"compiling the {group} variants failed:\n{r.stderr}")
    try:
        done.parent.mkdir(exist_ok=True)
        for old in done.parent.glob("warmup-*.stamp"):
            old.unlink()
        done.touch()
    except OSError:                 # a read-only installation: numba caches elsewhere
        pass
    return time.perf_counter() - t0
