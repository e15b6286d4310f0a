"""roughjam: jamming of two-dimensional rough disks (Ikeda, Brito, Wyart, Zamponi 2020)."""
from .lbfgs import LbfgsParams
from .minimiser import FireParams, FireResult, Workspace, minimise
from .model import Configuration, Contacts, Evaluation, Surface, contacts, evaluate
from .profiles import TriangleSurface, smooth_disks

__version__ = "0.1.0"

__all__ = ["Configuration", "Contacts", "Evaluation", "FireParams", "FireResult", "LbfgsParams",
           "Surface",
           "TriangleSurface", "Workspace", "contacts", "evaluate", "minimise", "smooth_disks"]
