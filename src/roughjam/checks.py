"""Validators that the parameter dataclasses declare their checks with.

Every check raises ``ValueError("<name> must be <allowed> (got <value>)")``, the one
message format of the project, and returns the value converted to a plain Python
``int``, ``float``, ``bool`` or ``str`` (numpy scalars are accepted as numbers).
A dataclass lists its checks in ``CHECKS = {field: check}`` and calls
``validate(self)`` from ``__post_init__``.
"""
from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any, Callable

Check = Callable[[str, Any], Any]


def fail(name: str, allowed: str, value) -> None:
    """Raise the project's one-line ValueError for ``name``."""
    raise ValueError(f"{name} must be {allowed} (got {value!r})")


def kind(name: str, value, cls, allowed: str):
    """``value`` if it is an instance of ``cls``; else the one-line TypeError
    "<name> must be <allowed> (got <type> <value>)" (a wrong kind of object, not a wrong
    value: the one check here that raises TypeError)."""
    if not isinstance(value, cls):
        fail_kind(name, allowed, value)
    return value


def fail_kind(name: str, allowed: str, value) -> None:
    """Raise the one-line TypeError for ``name``, naming the type it got."""
    raise TypeError(f"{name} must be {allowed} (got {type(value).__name__} {value!r:.200})")


def integer(lo: int | None = None, hi: int | None = None, even: bool = False) -> Check:
    """An integer in [lo, hi] (optionally even); bools are refused."""
    allowed = "an even integer" if even else "an integer"
    if lo is not None and hi is not None:
        allowed += f" in [{lo}, {hi}]"
    elif lo is not None:
        allowed += f" >= {lo}"

    def check(name, v):
        if isinstance(v, bool) or not isinstance(v, Integral):
            fail(name, allowed, v)
        v = int(v)
        if (lo is not None and v < lo) or (hi is not None and v > hi) or (even and v % 2):
            fail(name, allowed, v)
        return v
    return check


def number(lo: float | None = None, hi: float | None = None, lo_open: bool = False,
           hi_open: bool = False, integral: bool = False) -> Check:
    """A finite real number in the interval from lo to hi (open ends where asked)."""
    if lo is not None and hi is not None:
        allowed = f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    elif lo is not None:
        allowed = f"a finite number {'>' if lo_open else '>='} {lo:g}"
    elif hi is not None:
        allowed = f"a finite number {'<' if hi_open else '<='} {hi:g}"
    else:
        allowed = "a finite number"

    def check(name, v):
        if isinstance(v, bool) or not isinstance(v, Real):
            fail(name, allowed, v)
        v = float(v)
        if not math.isfinite(v):
            fail(name, allowed, v)
        if lo is not None and (v < lo or (lo_open and v == lo)):
            fail(name, allowed, v)
        if hi is not None and (v > hi or (hi_open and v == hi)):
            fail(name, allowed, v)
        return v + 0.0          # -0.0 is 0.0: one value, one file name
    return check


def boolean(name, v):
    """True or false."""
    if not isinstance(v, bool):
        fail(name, "true or false", v)
    return v


def choice(*options: str) -> Check:
    """One of the given strings."""
    allowed = " or ".join(repr(o) for o in options)

    def check(name, v):
        if v not in options:
            fail(name, allowed, v)
        return v
    return check


def token(x: float | int) -> str:
    """A file-name token that gives back x exactly: ``f"{x:g}"`` where that round-trips
    (so 0.1 -> "0.1", 1.0 -> "1"), else the shortest exact ``repr`` (0.1000001 ->
    "0.1000001").  float(token(x)) == x, so distinct values never share a token."""
    short = f"{x:g}"
    return short if float(short) == x else repr(float(x))


def validate(obj) -> None:
    """Run ``obj.CHECKS`` on the fields of a frozen dataclass, storing the converted values."""
    for name, check in type(obj).CHECKS.items():
        object.__setattr__(obj, name, check(name, getattr(obj, name)))


def md_step(dt: float, damping: float, damping_rot: float, radius_small: float, k: float,
            k_name: str) -> None:
    """Refuse (``fail``) a damped velocity-Verlet step outside its stable range for the
    lightest disk, m = pi R^2 at R = radius_small, whose stiffest contact mode is k / k_n
    (``k_name``, the name of k in the message):

      dt          dt < sqrt(m / max(1, k))   (omega dt < 2 on one contact's spring)
      damping     b dt / (2 m) < 1           (else the damped half-kick 1 - g dt/2 reverses v)
      damping_rot b_r dt / m < 1             (g = 2 b_r / m on the rotations)
    """
    m = math.pi * radius_small ** 2
    limit = math.sqrt(m / max(1.0, k))
    if not dt < limit:
        fail("dt", f"below sqrt(m / max(1, {k_name})) = {limit:.6g} for {k_name} = {k:.4g} "
             f"and radius_small = {radius_small:g} (the MD step's stability limit)", dt)
    if not damping * dt / (2 * m) < 1:
        fail("damping", f"below 2 m / dt = {2 * m / dt:.6g} for dt = {dt:g} and radius_small "
             f"= {radius_small:g} (the damped MD step's stability limit)", damping)
    if not damping_rot * dt / m < 1:
        fail("damping_rot", f"below m / dt = {m / dt:.6g} for dt = {dt:g} and radius_small = "
             f"{radius_small:g} (the damped MD step's stability limit)", damping_rot)
