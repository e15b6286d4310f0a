"""The interaction models: one table, name -> model, that every path asks.

A model is a frozen dataclass of its parameters that says what it is and what it can do
(``contract.Model``: its key, the word for it on the command line, in sweep files, packing
files and results tables; its fields, relaxations and capabilities).  ``PLUGS`` joins each
class to the code that runs it (``Plug``): its engine, contacts, analysis and any state of
its own in packing files; ``MODELS`` names the classes.  Nothing outside this module and
the models' own modules branches on a model; ``docs/adding-a-model.md`` lists the files a
new model touches.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

from . import bumpy, coulomb
from .analysis import analyse as rough_analyse
from .bumpy import BumpyModel
from .contract import Model  # noqa: F401  (the contract, re-exported with the registry)
from .coulomb import CoulombModel
from .md import MdParams
from .minimisers import make_minimiser
from .model import contacts as rough_contacts
from .surfaces import PROFILES, TriangleSurface
from .system import System

# what a model may declare: files for viewers, trajectories, the Hessian and moduli,
# compression to target pressures (which needs the Hessian's moduli)
CAPABILITY = {"export": "export to GSD and XYZ", "trajectory": "trajectories (--trajectory)",
              "mechanics": "the Hessian, modes and moduli", "pressure": "pressure series"}


@dataclass(frozen=True)
class Plug:
    """The code that runs a model (each called with the model first):

    engine(model, config, params, fire, lbfgs) -> (state, minimiser) for ``protocol.jam``;
        a model whose RELAXATIONS hold "md" takes ``md`` (``md.MdParams``) as a sixth
        argument when ``params.minimiser`` is "md"
    contacts(model, config) -> its contacts (i, j, f_n, f_t, mobilised, ...)
    analyse(model, config, rattler_threshold) -> ``analysis.Analysis``
    write_state(model, f, config, dataset), read_state(model, f, config) -> Configuration:
        what a configuration of the model holds beyond centres, angles and radii (the
        Coulomb model's tangential springs), in and out of a packing file
    """

    engine: Callable
    contacts: Callable
    analyse: Callable
    write_state: Callable
    read_state: Callable


def _system(model, config, params, fire, lbfgs, md=MdParams()):
    """A rough surface's engine: ``params.minimiser`` on a System."""
    return System(config, model, fire.skin), make_minimiser(params.minimiser, fire, lbfgs, md)


ROUGH = Plug(engine=_system,
             contacts=lambda model, config: rough_contacts(config, model),
             analyse=lambda model, config, t: rough_analyse(config, model, t),
             write_state=lambda model, f, config, dataset: None,
             read_state=lambda model, f, config: config)
COULOMB = Plug(engine=coulomb.engine,
               contacts=lambda model, config: coulomb.contacts(config, model),
               analyse=lambda model, config, t: coulomb.analyse(config, model, t),
               write_state=lambda model, f, config, dataset: coulomb.write_state(f, config,
                                                                                 dataset),
               read_state=lambda model, f, config: coulomb.read_state(f, config))
BUMPY = Plug(engine=bumpy.engine,
             contacts=lambda model, config: bumpy.contacts(config, model),
             analyse=lambda model, config, t: bumpy.analyse(config, model, t),
             write_state=lambda model, f, config, dataset: None,
             read_state=lambda model, f, config: config)

# the registry: every rough surface of surfaces.PROFILES, then the other models
PLUGS: dict[type, Plug] = {**{cls: ROUGH for cls in PROFILES.values()}, CoulombModel: COULOMB,
                           BumpyModel: BUMPY}
MODELS: dict[str, type] = {cls.key: cls for cls in PLUGS}
DEFAULT = TriangleSurface.key       # the paper's model, where none is named
LEGACY = "rough"                    # 0.2.0's word for a rough surface (its profile named apart)


def register(cls: type, code: Plug = ROUGH) -> None:
    """Add a model at run time, as a line in ``PLUGS`` (and, for a rough surface, in
    ``surfaces.PROFILES``) does in the source; ValueError if its key is taken."""
    if cls.key in MODELS:
        raise ValueError(f"model {cls.key!r} is registered already")
    PLUGS[cls] = code
    MODELS[cls.key] = cls
    if code is ROUGH:
        PROFILES[cls.key] = cls


def plug(model) -> Plug:
    """The code of ``model`` (an instance of a registered class); TypeError otherwise."""
    try:
        return PLUGS[type(model)]
    except (KeyError, TypeError):
        raise TypeError(f"model must be one of the models {', '.join(MODELS)} "
                        f"(got {type(model).__name__} {model!r})"[:300]) from None


def engine(model, config, params, fire, lbfgs, md=None):
    """(state, minimiser) of a jam of ``model`` (``Plug.engine``); ``md`` (``MdParams``,
    default its defaults) goes to the engine only for ``params.minimiser`` "md"."""
    code = plug(model).engine
    if params.minimiser == "md":
        return code(model, config, params, fire, lbfgs, MdParams() if md is None else md)
    return code(model, config, params, fire, lbfgs)


def contacts(model, config):
    """The contacts of ``config`` under ``model`` (``Plug.contacts``)."""
    return plug(model).contacts(model, config)


def analyse(model, config, rattler_threshold: int = 2):
    """Rattlers removed and the measurements of ``config`` (``Plug.analyse``)."""
    return plug(model).analyse(model, config, rattler_threshold)


class ModelError(ValueError):
    """A model asked for something it cannot do: one line naming the models that can."""


def model_class(name: str) -> type:
    """The model class called ``name``; ValueError naming the allowed ones."""
    if not isinstance(name, str) or name not in MODELS:
        raise ValueError(f"model must be one of {', '.join(map(repr, MODELS))} (got {name!r})")
    return MODELS[name]


def model_id(model) -> int:
    """The model's index in ``MODELS`` (0 triangle, 1 sine, 2 coulomb), for numeric logs."""
    return list(MODELS).index(model.key)


def require(model, capability: str) -> None:
    """Refuse ``model`` (ModelError) unless it declares ``capability``."""
    if capability not in CAPABILITY:
        raise ValueError(f"capability must be one of {', '.join(CAPABILITY)} (got {capability!r})")
    if capability not in model.CAPABILITIES:
        able = [name for name, cls in MODELS.items() if capability in cls.CAPABILITIES]
        raise ModelError(f"the {model.key} model does not support {capability} "
                         f"({CAPABILITY[capability]}); models that do: {', '.join(able) or 'none'}")


def from_attrs(attrs: Mapping[str, Any]):
    """The model stored in file attributes: ``model``, or ``profile`` in files of 0.2.0 and
    before (files without either are triangles)."""
    name = attrs.get("model", attrs.get("profile", "triangle"))
    return model_class(name.decode() if isinstance(name, bytes) else str(name)).from_attrs(attrs)
