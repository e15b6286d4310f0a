"""The Coulomb model's part of a packing file: the tangential state in the group /tangential.

/tangential/pairs (M x 2 int64, i < j, sorted) and /tangential/xi (M float64) hold the
contacts with xi != 0 (``CoulombConfiguration``); a file without the group has none.
"""
from __future__ import annotations

from ..model import Configuration
from .configuration import CoulombConfiguration


def write_state(f, config: Configuration, dataset) -> None:
    """Write the tangential state of ``config`` (if any) to the group /tangential, each
    array by ``dataset(group, name, data)`` (``storage``'s checksummed datasets)."""
    if not isinstance(config, CoulombConfiguration):
        return
    g = f.create_group("tangential")
    dataset(g, "pairs", config.pairs)
    dataset(g, "xi", config.xi)


def read_state(f, config: Configuration) -> Configuration:
    """``config`` with the tangential state of /tangential, if the file has one."""
    if "tangential" not in f:
        return config
    g = f["tangential"]
    return CoulombConfiguration(config.positions, config.angles, config.radii, config.box_length,
                                g["pairs"][()], g["xi"][()])
