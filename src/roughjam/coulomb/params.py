"""The Coulomb model's parameters: plain data, their checks and the integrator's stable range."""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import ClassVar

import numpy as np

from .. import checks


@dataclass(frozen=True)
class CoulombModel:
    """Linear spring-dashpot disks with a Cundall-Strack tangential spring (2D).

    mu          -- Coulomb friction coefficient, finite >= 0 (0: frictionless harmonic disks)
    k_t         -- tangential stiffness in units of k_n = 1, > 0
    damping     -- b: viscous force -b v_i on the translations, >= 0
    damping_rot -- b_r: torque -b_r R_i^2 omega_i on the rotations, >= 0
    local_damping -- alpha in [0, 1): Cundall's local damping, each force and torque component
                  F -> F - alpha |F| sign(v) (0: none; use with or instead of b, b_r)
    dt          -- MD time step (units: k_n = 1, m_i = pi R_i^2), > 0
    ke_tol      -- a relaxation converges when max_i (m v_i^2 + I omega_i^2) / 2 < ke_tol
    min_md_steps   -- steps of a relaxation before ke_tol is tested (it starts at rest)
    max_md_steps   -- step cap of one relaxation (then status MAX_ITER: a failure)
    skin        -- Verlet skin as a fraction of the smallest radius
    mobilised_tol -- a contact is mobilised when |f_t| >= mu f_n (1 - mobilised_tol)
    """

    mu: float = 1.0
    k_t: float = 1.0
    damping: float = 0.05
    damping_rot: float = 0.05
    local_damping: float = 0.0
    dt: float = 0.1
    ke_tol: float = 1e-20
    min_md_steps: int = 200
    max_md_steps: int = 10_000_000
    skin: float = 0.1
    mobilised_tol: float = 1e-6

    key: ClassVar[str] = "coulomb"
    TITLE: ClassVar[str] = "Coulomb"
    BASELINE: ClassVar[bool] = True          # a contact law: dashed beside the rough curves
    PERTURBATIVE: ClassVar[bool] = False
    RELAXATIONS: ClassVar[tuple] = ("fire",)    # the protocol's choice; it relaxes by damped MD
    CAPABILITIES: ClassVar[frozenset] = frozenset({"export", "trajectory"})
    REQUIRED: ClassVar[tuple] = ("mu",)         # a sweep grid may leave the others at defaults
    HELP: ClassVar[dict] = {
        "mu": "friction coefficient", "k_t": "k_t / k_n",
        "damping": "viscous damping b of the translations",
        "damping_rot": "damping b_r of the rotations (torque -b_r R_i^2 omega_i)",
        "local_damping": "Cundall's local damping alpha in [0, 1)", "dt": "MD time step",
        "ke_tol": "a relaxation converges when max_i of the kinetic energy is below this",
        "min_md_steps": "steps of a relaxation before ke_tol is tested",
        "max_md_steps": "step cap of one relaxation", "skin": "Verlet skin / smallest radius",
        "mobilised_tol": "|f_t| >= mu f_n (1 - mobilised_tol) counts as mobilised"}
    FIELDS: ClassVar[dict] = {"mu": float, "k_t": float, "damping": float, "damping_rot": float,
                              "local_damping": float, "dt": float, "ke_tol": float,
                              "min_md_steps": int, "max_md_steps": int, "skin": float,
                              "mobilised_tol": float}
    CHECKS: ClassVar[dict] = {
        "mu": checks.number(lo=0.0), "k_t": checks.number(lo=0.0, lo_open=True),
        "damping": checks.number(lo=0.0), "damping_rot": checks.number(lo=0.0),
        "local_damping": checks.number(lo=0.0, hi=1.0, hi_open=True),
        "dt": checks.number(lo=0.0, lo_open=True), "ke_tol": checks.number(lo=0.0, lo_open=True),
        "min_md_steps": checks.integer(lo=0), "max_md_steps": checks.integer(lo=1),
        "skin": checks.number(lo=0.0, lo_open=True),
        "mobilised_tol": checks.number(lo=0.0, hi=1.0, hi_open=True)}

    def __post_init__(self):
        checks.validate(self)

    def check_size(self, radius_small: float) -> None:
        """Refuse (ValueError naming the parameter) options beyond the integrator's stable
        range for the lightest disk (``checks.md_step``, with the contact's k = k_t when it
        exceeds k_n = 1)."""
        checks.md_step(self.dt, self.damping, self.damping_rot, radius_small, self.k_t, "k_t")

    @property
    def max_f(self) -> float:
        """0: a Coulomb disk does not reach beyond R_i (pair range R_i + R_j)."""
        return 0.0

    @property
    def smooth(self) -> bool:
        return self.mu == 0.0

    @property
    def max_slope(self) -> float:
        """mu: the largest |f_t / f_n| of a contact."""
        return self.mu

    @property
    def label(self) -> str:
        return rf"Coulomb $\mu = {self.mu:g}$, $k_t = {self.k_t:g}$"

    @property
    def name(self) -> str:
        return (f"coulomb_mu{checks.token(self.mu)}_kt{checks.token(self.k_t)}"
                f"_b{checks.token(self.damping)}")

    def to_attrs(self) -> dict:
        """The model's parameters with ``model = "coulomb"`` (summaries, file attributes)."""
        return dict(model=self.key, **asdict(self))

    @classmethod
    def from_attrs(cls, attrs) -> "CoulombModel":
        """The model of file attributes (a mapping with at least this class's fields)."""
        return cls(**{f.name: _plain(attrs[f.name]) for f in fields(cls)})


def _plain(v):
    """A numpy scalar (as h5py reads attributes) as the Python number it holds."""
    return v.item() if isinstance(v, np.generic) else v
