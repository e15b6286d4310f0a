"""The contract every surface model implements.

A surface is a frozen dataclass of its parameters.  The pair kernels see it only
through ``params``, a namedtuple of float64 whose *type* selects the compiled
profile (``kernels.profile``, the one dispatch); everything else in the package
(the minimisers, analysis, storage, sweeps, the command line, plots) uses only the
members below.  ``docs/adding-a-model.md`` says how to add one.
"""
from __future__ import annotations

from typing import ClassVar, NamedTuple, Protocol, runtime_checkable

import numpy as np

from ..contract import Model

MAX_F = 2.0     # the largest roughness amplitude max |f| the model is run with


def check_amplitude(surface, parameter: str = "mu") -> None:
    """Refuse a surface whose amplitude max f reaches ``MAX_F``, naming ``parameter``.

    The paper's grids reach max f = 1.54 (n = 10, mu = 10, eps = 0.01), far outside the
    perturbative range (max f << 1, for which the model warns beyond 0.1); a pair of
    such particles interacts out to (R_i + R_j)(1 + max f), which MAX_F keeps finite.
    """
    if not surface.max_f < MAX_F:
        raise ValueError(f"{parameter} must give a roughness amplitude max f < {MAX_F} "
                         f"(got {parameter} = {getattr(surface, parameter)!r}, "
                         f"max f = {surface.max_f:.3g})")


class RoughModel:
    """What a rough surface declares as an interaction model (``models``): relaxed by FIRE,
    L-BFGS or damped MD (``md``), drawn as the figures' own curves, with every capability."""

    RELAXATIONS: ClassVar[tuple] = ("fire", "lbfgs", "md")
    BASELINE: ClassVar[bool] = False        # a surface model: the figures' own curves
    PERTURBATIVE: ClassVar[bool] = True     # the one-contact expansion around disks
    CAPABILITIES: ClassVar[frozenset] = frozenset({"export", "trajectory", "mechanics",
                                                   "pressure"})

    def check_size(self, radius_small: float) -> None:
        """A rough surface has no limit tied to the particles' size (FIRE's time step
        follows the stiffness, ``stiffness``)."""

    @classmethod
    def from_attrs(cls, attrs):
        """The surface of file attributes (a mapping with at least its ``FIELDS``)."""
        return cls(**{k: t(attrs[k].item() if hasattr(attrs[k], "item") else attrs[k])
                      for k, t in cls.FIELDS.items()})


def n_coordinates(surface) -> int:
    """The coordinates a particle moves in on ``surface``: x, y and, unless the surface
    is smooth (mu = 0, harmonic disks, whose angles do not enter h), s = R u."""
    return 2 if surface.smooth else 3


@runtime_checkable
class Surface(Model, Protocol):
    """A rough surface: a profile f(theta) (period pi) in the pair overlap
    h_ij = r_ij - (R_i + R_j)(1 - f(omega_ij)).

    f > 0 lets the centres come closer before they touch, so the outline that a point
    probe (R_j -> 0) touches is r(theta) = R (1 - f(theta)) (``draw.body_outline``).

    Beyond the members of every model (``contract.Model``: for a surface max_f = max |f|,
    max_slope = max |f'| = mu, smooth when f = 0), it gives the compiled kernels ``params``
    and its profile.
    """

    PARAMS: ClassVar[type]  # the namedtuple type of ``params``: it selects KERNEL
    KERNEL: ClassVar        # the compiled profile (omega, params) -> (f, f', f'')

    @property
    def params(self) -> NamedTuple:
        """Parameters of the compiled profile; their namedtuple type selects the kernel."""

    def f(self, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """f(theta), f'(theta), f''(theta), vectorised (for plots and tests)."""

    def mobilised(self, fp: np.ndarray) -> np.ndarray:
        """Boolean mask of fully mobilised contacts given f'(omega) per contact."""

    def stiffness(self, h_ref: float, r_min: float) -> float:
        """Bound on the stiffest contact mode relative to a normal contact, k / k_0.

        Used for FIRE's time step; ``h_ref`` is the overlap at which the profile's
        curvature is estimated and ``r_min`` the smallest radius.
        """


