"""roughjam: jamming of two-dimensional rough disks (Ikeda, Brito, Wyart, Zamponi 2020).

The main path::

    import roughjam as rj
    packing = rj.jam(rj.TriangleSurface(n=10000, mu=1.0, eps=0.1), rj.JamParams(N=128), seed=0)
    rj.save_packing("packing.h5", packing)

The names below are imported on first use (PEP 562), so that ``import roughjam`` and the
command line start without loading numba, h5py, pandas or Dask.
"""
from importlib import import_module

__version__ = "0.2.0"

_HOMES = {
    "analysis": ("Analysis", "Measurements", "analyse"),
    "fire": ("Fire", "FireParams"),
    "lbfgs": ("Lbfgs", "LbfgsParams"),
    "md": ("DampedMd", "MdParams"),
    "minimisers": ("minimise",),
    "model": ("Configuration", "Contacts", "Evaluation", "contacts", "evaluate"),
    "protocol": ("JamParams", "Packing", "jam"),
    "result": ("MinimiseResult", "Status"),
    "storage": ("load_packing", "save_packing"),
    "surfaces": ("SineSurface", "Surface", "TriangleSurface", "smooth_disks"),
    "sweep": ("load_results",),
    "system": ("System",),
}
_WHERE = {name: module for module, names in _HOMES.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module 'roughjam' has no attribute {name!r}")
    value = getattr(import_module(f".{_WHERE[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(list(globals()) + __all__)
