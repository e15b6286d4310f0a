"""The interaction models: one table, name -> class, that every path asks.

A model is a frozen dataclass of its parameters that also says what it is and what it
can do; nothing outside the models branches on a model's name:

    profile       -- its stable name ("triangle", "sine", "coulomb"): the word for the model
                     on the command line, in sweep files, packing files and results tables
    FIELDS        -- its parameters and their types; REQUIRED those without a default
    RELAXATIONS   -- the ``JamParams.minimiser`` values it accepts
    CAPABILITIES  -- what else it supports, of ``CAPABILITY``
    engine(config, params, fire, lbfgs) -> (state, minimiser) for ``protocol.jam``
    contacts(config), analyse(config, rattler_threshold)
    to_attrs(), from_attrs(attrs)

``docs/adding-a-model.md`` lists the files a new model touches.
"""
from __future__ import annotations

from typing import Any, Mapping

from .coulomb import CoulombModel
from .surfaces import SineSurface, TriangleSurface

# what a model may declare: files for viewers, trajectories, the Hessian and moduli,
# compression to target pressures (which needs the Hessian's moduli)
CAPABILITY = {"export": "export to GSD and XYZ", "trajectory": "trajectories (--trajectory)",
              "mechanics": "the Hessian, modes and moduli", "pressure": "pressure series"}

MODELS: dict[str, type] = {cls.profile: cls for cls in (TriangleSurface, SineSurface,
                                                        CoulombModel)}


class ModelError(ValueError):
    """A model asked for something it cannot do: one line naming the models that can."""


def model_class(name: str) -> type:
    """The model class called ``name``; ValueError naming the allowed ones."""
    if not isinstance(name, str) or name not in MODELS:
        raise ValueError(f"model must be one of {', '.join(map(repr, MODELS))} (got {name!r})")
    return MODELS[name]


def model_id(model) -> int:
    """The model's index in ``MODELS`` (0 triangle, 1 sine, 2 coulomb), for numeric logs."""
    return list(MODELS).index(model.profile)


def require(model, capability: str) -> None:
    """Refuse ``model`` (ModelError) unless it declares ``capability``."""
    if capability not in CAPABILITY:
        raise ValueError(f"capability must be one of {', '.join(CAPABILITY)} (got {capability!r})")
    if capability not in model.CAPABILITIES:
        able = [name for name, cls in MODELS.items() if capability in cls.CAPABILITIES]
        raise ModelError(f"the {model.profile} model does not support {capability} "
                         f"({CAPABILITY[capability]}); models that do: {', '.join(able) or 'none'}")


def from_attrs(attrs: Mapping[str, Any]):
    """The model stored in file attributes (files without ``profile`` are triangles)."""
    name = attrs.get("profile", "triangle")
    return model_class(name.decode() if isinstance(name, bytes) else str(name)).from_attrs(attrs)
