"""The redesigned engine reproduces the reference jams recorded before it, bit for bit."""
import json

import pytest

import golden
import roughjam as rj

REFERENCE = json.loads(golden.PATH.read_text())


@pytest.mark.parametrize("name", sorted(golden.CASES))
def test_reference_jam_is_reproduced_bit_for_bit(name):
    case = golden.CASES[name]
    p = rj.jam(rj.TriangleSurface(**case["surface"]),
               rj.JamParams(N=golden.N, minimiser=case["minimiser"]), case["seed"])
    got = dict(golden.record(p), iterations=p.fire_steps + p.lbfgs_evaluations)
    assert got == REFERENCE[name]
