"""Bumpy disks: the rigid body (a core and n asperities) and its match to the paper's profile.

Lengths are in units of the core radius R.  A body is a core disk of radius 1 and n
asperity disks of radius b centred at distance c from the body's centre, at angles
2 pi k / n + u.  Its outline (the boundary of the union of its disks) is r(theta), of
period 2 pi / n.  The slope of the outline at a point is tan psi = |r'(theta)| / r, psi the
angle between the outward normal and the radial direction: the ratio |f_t / f_n| of a
frictionless force at that point relative to the body's radius there (the paper's f' for a
particle r = R (1 - f)).

On the asperity centred at angle 0, the triangle (body centre O, asperity centre C, point
P of the outline at angle theta) has |OC| = c, |CP| = b and the angle psi at P, so that
(law of sines) sin psi = c sin theta / b: psi grows from 0 at the asperity's top to its
largest value where the asperity's arc ends.

**The match** (``matched``): the arcs of neighbouring asperities meet on the core's circle,
at theta = alpha = pi / n (the outline is continuous, its valleys touch the core), with the
largest slope mu there.  The triangle O, C, P then has the angle alpha at O, psi =
atan(mu) at P and pi - alpha - psi at C, and the law of sines gives

    c = sin(psi) / sin(alpha + psi),      b = sin(alpha) / sin(alpha + psi),

the peak at r = c + b = 1 + alpha psi / 2 + O(3): a depth about pi mu / (2 n), half the
triangle wave's pi mu / n at the same slope and period (the arc is near a parabola).

**The plain geometry** (``slope_of``): any b (``r_b``), c (``d_b``).  The arc ends at a
cusp with its neighbour on the bisector theta = alpha when the two meet outside the core
(b > c sin alpha and r_cusp = c cos alpha + sqrt(b^2 - c^2 sin^2 alpha) >= 1):
sin psi_max = c sin alpha / b; otherwise where it meets the core, at cos theta_1 = (c^2 + 1 -
b^2) / (2 c): sin psi_max = c sin theta_1 / b.  Asperities inside the core (c + b <= 1)
leave a disk (slope 0); an outline that overhangs (c^2 >= 1 + b^2: the arc's outer branch
does not reach the core) has no finite slope and is refused.
"""
from __future__ import annotations

import math

import numpy as np


def matched(n: int, mu: float) -> tuple[float, float]:
    """(b, c): asperity radius and centre distance (units of R) whose outline has period
    2 pi / n, valleys on the core's circle and largest slope mu (module docstring)."""
    if mu == 0.0:
        return 0.0, 0.0
    alpha, psi = math.pi / n, math.atan(mu)
    s = math.sin(alpha + psi)
    return math.sin(alpha) / s, math.sin(psi) / s


def overhangs(b: float, c: float) -> bool:
    """True if the outline is not a single-valued r(theta) (c^2 >= 1 + b^2, asperities
    sticking out of the core)."""
    return c + b > 1.0 and c * c >= 1.0 + b * b


def slope_of(n: int, b: float, c: float) -> float:
    """max |r'| / r over the outline of n asperities (b, c); 0 if they lie in the core."""
    if n == 0 or b == 0.0 or c + b <= 1.0:
        return 0.0
    if overhangs(b, c):
        return math.inf
    alpha = math.pi / n
    if b > c * math.sin(alpha) and c * math.cos(alpha) + math.sqrt(
            b * b - (c * math.sin(alpha)) ** 2) >= 1.0 and n >= 2:
        sin_psi = c * math.sin(alpha) / b
    else:
        cos1 = (c * c + 1.0 - b * b) / (2.0 * c)
        sin_psi = c * math.sqrt(max(0.0, 1.0 - cos1 * cos1)) / b
    sin_psi = min(sin_psi, 1.0)
    return sin_psi / math.sqrt(max(1.0 - sin_psi * sin_psi, 0.0)) if sin_psi < 1.0 else math.inf


def outline(theta, n: int, b: float, c: float):
    """(r, r', r'') of the outline at angles ``theta`` of a body at u = 0 (units of R):
    the outer branch of the nearest asperity, c cos t + sqrt(b^2 - c^2 sin^2 t) with t
    theta's distance to the asperity's angle, or the core (r = 1) where that is larger."""
    theta = np.asarray(theta, dtype=np.float64)
    one = np.ones_like(theta)
    if n == 0 or b == 0.0:
        return one, 0.0 * one, 0.0 * one
    period = 2.0 * np.pi / n
    t = theta - period * np.round(theta / period)
    q = b * b - (c * np.sin(t)) ** 2
    ok = q > 0.0
    s = np.sqrt(np.where(ok, q, 1.0))
    r = np.where(ok, c * np.cos(t) + s, -np.inf)
    sn, cs = np.sin(t), np.cos(t)
    r1 = -c * sn - c * c * sn * cs / s
    r2 = -c * cs - c * c * np.cos(2 * t) / s - c**4 * sn**2 * cs**2 / s**3
    bump = r > 1.0
    return np.where(bump, r, 1.0), np.where(bump, r1, 0.0), np.where(bump, r2, 0.0)


def area(n: int, b: float, c: float, samples: int = 20_001) -> float:
    """The body's area in units of R^2, n times the integral of r^2 / 2 over one period
    (Simpson's rule; pi for a disk)."""
    if n == 0 or b == 0.0 or c + b <= 1.0:
        return math.pi
    alpha = math.pi / n
    theta = np.linspace(-alpha, alpha, samples | 1)
    y = 0.5 * outline(theta, n, b, c)[0] ** 2
    h = theta[1] - theta[0]
    return float(n * h / 3 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum()))


def asperity_angles(n: int) -> np.ndarray:
    """The asperities' angles in the body's frame, 2 pi k / n."""
    return 2.0 * np.pi * np.arange(n) / n if n else np.zeros(0)
