"""The bumpy-disk model's declarations (``models.Model``): plain data, below the engine."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import ClassVar

import numpy as np

from .. import checks
from . import geometry


@dataclass(frozen=True)
class BumpyModel:
    """Rigid bodies of a core disk (radius R_i) and n asperity disks; every overlapping
    pair of disks of two bodies repels harmonically, v = delta^2 / 2.

    n    -- asperities per body (the outline's period is 2 pi / n)
    mu   -- the outline's largest slope |r'| / r; with r_b = 0 (the default) the asperities'
            size and place follow from (n, mu) (``geometry.matched``): the comparison with
            the rough surfaces at equal (n, mu).  mu = 0: frictionless harmonic disks
    r_b  -- the plain geometry: asperity radius / R (then mu must be 0; the slope follows
            from the geometry, ``max_slope``)
    d_b  -- the plain geometry: distance of the asperities' centres from the body's / R
    """

    n: int = 10
    mu: float = 1.0
    r_b: float = 0.0
    d_b: float = 0.0

    key: ClassVar[str] = "bumpy"
    TITLE: ClassVar[str] = "bumpy"
    BASELINE: ClassVar[bool] = False
    PERTURBATIVE: ClassVar[bool] = False     # real asperities: no expansion around disks
    RELAXATIONS: ClassVar[tuple] = ("fire",)
    CAPABILITIES: ClassVar[frozenset] = frozenset({"export", "trajectory"})
    FIELDS: ClassVar[dict] = {"n": int, "mu": float, "r_b": float, "d_b": float}
    REQUIRED: ClassVar[tuple] = ("n",)
    HELP: ClassVar[dict] = {
        "n": "asperities per body (outline period 2 pi/n)",
        "mu": "largest slope of the outline (sets r_b, d_b; 0 with the plain geometry)",
        "r_b": "plain geometry: asperity radius / core radius (0: matched to n, mu)",
        "d_b": "plain geometry: asperity centres' distance / core radius"}
    CHECKS: ClassVar[dict] = {"n": checks.integer(lo=0, hi=10_000),
                              "mu": checks.number(lo=0.0, hi=1e3),
                              "r_b": checks.number(lo=0.0, hi=1.0),
                              "d_b": checks.number(lo=0.0, hi=2.0)}

    def __post_init__(self):
        checks.validate(self)
        if self.r_b > 0.0:
            if self.mu != 0.0:
                checks.fail("mu", "0 with the plain geometry r_b > 0 (its slope follows "
                            "from n, r_b, d_b)", self.mu)
            if self.n < 1:
                checks.fail("n", ">= 1 with r_b > 0", self.n)
            if geometry.overhangs(self.r_b, self.d_b):
                checks.fail("d_b", f"below sqrt(1 + r_b^2) = {math.hypot(1.0, self.r_b):.6g} "
                            "(beyond it the asperities overhang the core)", self.d_b)
        elif self.d_b != 0.0:
            checks.fail("d_b", "0 unless r_b > 0 (the matched geometry sets it)", self.d_b)
        elif self.mu > 0.0 and self.n < 2:
            checks.fail("n", ">= 2 with mu > 0", self.n)

    # ------------------------------------------------------------ geometry

    @property
    def asperity(self) -> tuple[float, float]:
        """(b, c): the asperities' radius and centres' distance in units of R (0, 0: none)."""
        if self.r_b > 0.0:
            return self.r_b, self.d_b
        return geometry.matched(self.n, self.mu)

    @property
    def area(self) -> float:
        """A body's area (the union of its disks) in units of R^2 (pi for a disk)."""
        return math.pi if self.smooth else geometry.area(self.n, *self.asperity)

    @property
    def n_asperities(self) -> int:
        """Asperity disks per body: n, or 0 when the model is plain disks."""
        return 0 if self.smooth else self.n

    # ------------------------------------------------------------ the contract

    @property
    def smooth(self) -> bool:
        """Frictionless harmonic disks: no asperity, or asperities inside the core."""
        b, c = self.asperity
        return self.n == 0 or b == 0.0 or b + c <= 1.0

    @property
    def max_f(self) -> float:
        """How far the peaks reach beyond the core, in units of R: c + b - 1 (0 for disks)."""
        if self.smooth:
            return 0.0
        b, c = self.asperity
        return max(0.0, b + c - 1.0)

    @property
    def max_slope(self) -> float:
        """The outline's largest |r'| / r (mu for the matched geometry)."""
        if self.smooth:
            return 0.0
        return self.mu if self.r_b == 0.0 else geometry.slope_of(self.n, *self.asperity)

    def stiffness(self) -> float:
        """A bound on the stiffest mode relative to a normal contact, for FIRE's time step
        (as the surfaces' 1 + mu^2 for their tangential stiffness)."""
        return 1.0 + self.max_slope ** 2

    @property
    def label(self) -> str:
        if self.r_b > 0.0:
            return rf"bumpy $n = {self.n}$, $r_b = {self.r_b:g}$, $d_b = {self.d_b:g}$"
        return rf"bumpy $n = {self.n}$, $\mu = {self.mu:g}$"

    @property
    def name(self) -> str:
        head = f"bumpy_n{self.n}_mu{checks.token(self.mu)}"
        if self.r_b > 0.0:
            head += f"_rb{checks.token(self.r_b)}_db{checks.token(self.d_b)}"
        return head

    def check_size(self, radius_small: float) -> None:
        """No limit tied to the size (FIRE's time step follows ``stiffness``)."""

    def f(self, theta):
        """(f, f', f'') with r(theta) = R (1 - f): the outline as a profile (drawing)."""
        if self.smooth:
            z = np.zeros(np.shape(theta))
            return z, z, z
        r, r1, r2 = geometry.outline(theta, self.n, *self.asperity)
        return 1.0 - r, -r1, -r2

    def mobilised(self, fp):
        """No contact of two disks is mobilised: its force lies along its normal."""
        return np.zeros(np.shape(fp), bool)

    def to_attrs(self) -> dict:
        return dict(model=self.key, **asdict(self))

    @classmethod
    def from_attrs(cls, attrs) -> "BumpyModel":
        def plain(v):
            return v.item() if isinstance(v, np.generic) else v
        return cls(**{k: t(plain(attrs[k])) for k, t in cls.FIELDS.items()})
