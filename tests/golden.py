"""Reference jams whose results must not change: digests of their arrays and measurements.

``python tests/golden.py`` writes ``tests/data/golden.json``; ``test_golden.py`` jams the
same cases and compares, bit for bit.
"""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

CASES = {
    "frictionless-seed0": dict(surface=dict(n=2, mu=0.0, eps=0.25), seed=0, minimiser="fire"),
    "n1e4-mu1-eps0.1-seed0": dict(surface=dict(n=10000, mu=1.0, eps=0.1), seed=0, minimiser="fire"),
    "n1e4-mu1-eps0.01-seed0": dict(surface=dict(n=10000, mu=1.0, eps=0.01), seed=0,
                                   minimiser="fire"),
    "n10-mu0.5-eps0.1-seed1": dict(surface=dict(n=10, mu=0.5, eps=0.1), seed=1, minimiser="fire"),
    "n1e4-mu1-eps0.1-seed0-lbfgs": dict(surface=dict(n=10000, mu=1.0, eps=0.1), seed=0,
                                        minimiser="lbfgs"),
}
N = 64
PATH = Path(__file__).parent / "data" / "golden.json"
MEASURED = ("phi_J", "z_J", "n_m", "n_rattlers", "n_contacts", "n_mobilised", "pressure",
            "energy_per_particle", "max_residual")


def digest(arrays) -> str:
    """sha256 over the bytes of float64/int64 arrays, in order."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def record(packing) -> dict:
    """What must not change about a packing: its arrays (digest) and its measurements."""
    c, a = packing.config, packing.analysis
    ct = a.contacts
    m = a.measurements
    return dict(
        status=packing.status,
        steps=packing.steps, flips=packing.flips,
        box_length=repr(c.box_length),
        configuration=digest([c.positions, c.angles, c.radii]),
        contacts=digest([ct.i.astype(np.int64), ct.j.astype(np.int64), ct.h, ct.omega, ct.f_n,
                         ct.f_t, ct.mobilised.astype(np.int64), a.rattler.astype(np.int64)]),
        measurements={k: repr(getattr(m, k)) for k in MEASURED},
    )


def main() -> None:
    sys.path.insert(0, str(Path(__file__).parent))
    from roughjam import JamParams, TriangleSurface, jam

    out = {}
    for name, case in CASES.items():
        p = jam(TriangleSurface(**case["surface"]), JamParams(N=N, minimiser=case["minimiser"]),
                case["seed"])
        out[name] = dict(record(p), iterations=p.fire_steps + p.lbfgs_evaluations)
        print(name, out[name]["measurements"]["phi_J"], out[name]["iterations"])
    PATH.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
