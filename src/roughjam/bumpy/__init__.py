"""Bumpy disks: rigid bodies of a core disk and n asperity disks (``docs/bumpy.md``).

``model``: the declarations (``BumpyModel``, key "bumpy"); ``geometry``: the outline and
its match to the paper's (n, mu); ``kernels``: the compiled energy, forces, torques, pair
list and FIRE; ``engine``: the workspace, its minimiser, evaluation and contacts;
``analysis``: contacts of disks and bodies, rattlers, the counting.
"""
from .analysis import BumpyMeasurements, analyse
from .engine import BumpyContacts, BumpyFire, BumpySystem, contacts, engine, evaluate
from .model import BumpyModel

__all__ = ["BumpyContacts", "BumpyFire", "BumpyMeasurements", "BumpyModel", "BumpySystem",
           "analyse", "contacts", "engine", "evaluate"]
