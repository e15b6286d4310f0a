"""The contract of every interaction model: what the protocol, packing files, sweeps, the
figures and the command line read of a model (``models`` registers them; ``docs/adding-a-model.md``).

A model is a frozen dataclass of its parameters (plain data, so that it sits below the
engine); ``surfaces.Surface`` adds what a rough surface gives the compiled kernels.
"""
from __future__ import annotations

from typing import ClassVar, Protocol, runtime_checkable


@runtime_checkable
class Model(Protocol):
    """What every model is: its declarations (module docstring) and what the protocol,
    files, sweeps and the command line read of any model."""

    key: ClassVar[str]
    FIELDS: ClassVar[dict]
    REQUIRED: ClassVar[tuple]
    TITLE: ClassVar[str]
    HELP: ClassVar[dict]
    RELAXATIONS: ClassVar[tuple]
    CAPABILITIES: ClassVar[frozenset]
    BASELINE: ClassVar[bool]
    PERTURBATIVE: ClassVar[bool]

    @property
    def max_f(self) -> float:
        """How far beyond R_i + R_j a pair can touch, in units of R_i + R_j (0 for disks)."""

    @property
    def max_slope(self) -> float:
        """The largest |f_t / f_n| of a contact: the effective friction coefficient."""

    @property
    def smooth(self) -> bool:
        """True when the model is exactly frictionless harmonic disks."""

    @property
    def label(self) -> str:
        """A label for plots (matplotlib mathtext)."""

    @property
    def name(self) -> str:
        """A readable token for file names."""

    def check_size(self, radius_small: float) -> None:
        """Refuse (ValueError naming the parameter) particles too small for the model."""

    def to_attrs(self) -> dict:
        """``model`` (the key) and every parameter, as file attributes."""
