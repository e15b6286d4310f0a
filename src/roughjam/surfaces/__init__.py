"""Surface models: the ``Surface`` contract and its implementations.

``PROFILES`` maps each model's stable name to its class; files, sweep files and the
command line name a surface by it.
"""
from __future__ import annotations

from typing import Any, Mapping

from .base import RoughModel, Surface, n_coordinates
from .sine import SineSurface
from .triangle import TriangleSurface

PROFILES: dict[str, type] = {cls.key: cls for cls in (TriangleSurface, SineSurface)}


def surface_class(profile: str) -> type:
    """The surface class named ``profile``; ValueError naming the allowed ones."""
    if not isinstance(profile, str) or profile not in PROFILES:
        raise ValueError(f"profile must be one of {', '.join(map(repr, PROFILES))} "
                         f"(got {profile!r})")
    return PROFILES[profile]


def from_attrs(attrs: Mapping[str, Any]) -> Surface:
    """The surface stored in file attributes (files without ``profile`` are triangles)."""
    profile = attrs.get("model", attrs.get("profile", "triangle"))
    profile = profile.decode() if isinstance(profile, bytes) else str(profile)
    return surface_class(profile).from_attrs(attrs)


def smooth_disks() -> TriangleSurface:
    """Frictionless harmonic disks (mu = 0; the profile's other parameters are irrelevant)."""
    return TriangleSurface(n=2, mu=0.0, eps=0.25)


__all__ = ["PROFILES", "RoughModel", "SineSurface", "Surface", "TriangleSurface", "from_attrs",
           "n_coordinates", "smooth_disks", "surface_class"]
