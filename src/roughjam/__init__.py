"""roughjam: jamming of two-dimensional rough disks (Ikeda, Brito, Wyart, Zamponi 2020).

The main path::

    import roughjam as rj
    packing = rj.jam(rj.TriangleSurface(n=10000, mu=1.0, eps=0.1), rj.JamParams(N=128), seed=0)
    rj.save_packing("packing.h5", packing)
"""
__version__ = "0.2.0"

from .analysis import Analysis, Measurements, analyse  # noqa: E402
from .fire import Fire, FireParams  # noqa: E402
from .lbfgs import Lbfgs, LbfgsParams  # noqa: E402
from .minimisers import minimise  # noqa: E402
from .model import Configuration, Contacts, Evaluation, contacts, evaluate  # noqa: E402
from .protocol import JamParams, Packing, jam  # noqa: E402
from .result import MinimiseResult, Status  # noqa: E402
from .storage import load_packing, save_packing  # noqa: E402
from .surfaces import SineSurface, Surface, TriangleSurface, smooth_disks  # noqa: E402
from .sweep import load_results  # noqa: E402
from .system import System  # noqa: E402

__all__ = ["Analysis", "Configuration", "Contacts", "Evaluation", "Fire", "FireParams",
           "JamParams", "Lbfgs", "LbfgsParams", "Measurements", "MinimiseResult", "Packing",
           "SineSurface", "Status", "Surface", "System", "TriangleSurface", "analyse", "contacts",
           "evaluate", "jam", "load_packing", "load_results", "minimise", "save_packing",
           "smooth_disks"]
