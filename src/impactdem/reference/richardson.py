"""Richardson extrapolation of a discretisation sequence to zero element size.

A quantity computed at element sizes h_1 > h_2 > h_3 (any ratios) is modelled as
f(h) = f_0 + C h^p. Three levels fix (f_0, C, p): the observed order p solves

    (f_1 - f_2) / (f_2 - f_3) = (h_1^p - h_2^p) / (h_2^p - h_3^p),

then f_0 = f_3 - C h_3^p with C = (f_2 - f_3) / (h_2^p - h_3^p). With four or more levels the
estimate uses the three finest; its error estimate is how far the extrapolated value moves when
the next-coarser triple is used instead, and never less than a quarter of the correction from the
finest level (so a lucky agreement of two triples is not reported as exact). With three levels only
the error estimate is the whole correction |f_0 - f_3|. Units are those of the inputs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import attrs
import numpy as np
from scipy.optimize import brentq

__all__ = ["Extrapolation", "observed_order", "richardson"]

_P_MIN, _P_MAX = 0.05, 8.0


@attrs.frozen
class Extrapolation:
    """Richardson estimate of a quantity at h -> 0 (units of the input values)."""

    value: float  #: extrapolated f_0
    order: float  #: observed order p of the finest triple
    error: float  #: estimated error of ``value`` (see the module docstring)
    finest: float  #: the value at the smallest h

    @property
    def relative_error(self) -> float:
        """error / |value|."""
        return self.error / abs(self.value)


def observed_order(h: Sequence[float], f: Sequence[float]) -> float:
    """Order p of f(h) = f_0 + C h^p through three points (h decreasing). Raises ValueError when
    the differences change sign (not in the asymptotic range) or p is outside [0.05, 8]."""
    (h1, h2, h3), (f1, f2, f3) = _three(h, f)
    d12, d23 = f1 - f2, f2 - f3
    if d23 == 0.0 or d12 == 0.0 or (d12 > 0) != (d23 > 0):
        raise ValueError(f"not monotone in h: f = {f1!r}, {f2!r}, {f3!r} (no Richardson order)")
    ratio = d12 / d23

    def g(p):
        return (h1**p - h2**p) / (h2**p - h3**p) - ratio

    if g(_P_MIN) * g(_P_MAX) > 0:
        raise ValueError(f"observed order outside [{_P_MIN}, {_P_MAX}] (ratio {ratio:.4g})")
    return float(brentq(g, _P_MIN, _P_MAX, xtol=1e-12))


def _extrapolate(h, f) -> tuple[float, float]:
    p = observed_order(h, f)
    (_, h2, h3), (_, f2, f3) = _three(h, f)
    c = (f2 - f3) / (h2**p - h3**p)
    return f3 - c * h3**p, p


def richardson(h: Sequence[float], f: Sequence[float]) -> Extrapolation:
    """Extrapolate values ``f`` at element sizes ``h`` (at least three, any order) to h -> 0."""
    h = np.asarray(h, dtype=float)
    f = np.asarray(f, dtype=float)
    if h.shape != f.shape or h.size < 3:
        raise ValueError(f"need at least three (h, f) pairs of equal length, got {h.size}")
    order = np.argsort(-h)
    h, f = h[order], f[order]
    if np.any(np.diff(h) >= 0):
        raise ValueError("element sizes must be distinct")
    f0, p = _extrapolate(h[-3:], f[-3:])
    correction = abs(f0 - f[-1])
    if h.size >= 4:
        try:
            f0c, _ = _extrapolate(h[-4:-1], f[-4:-1])
            err = max(abs(f0 - f0c), 0.25 * correction)
        except ValueError:
            err = correction
    else:
        err = correction
    return Extrapolation(value=float(f0), order=p, error=float(err), finest=float(f[-1]))


def _three(h, f):
    if len(h) != 3 or len(f) != 3:
        raise ValueError("three levels expected")
    if not all(math.isfinite(x) for x in (*h, *f)):
        raise ValueError("non-finite input")
    return tuple(float(x) for x in h), tuple(float(x) for x in f)
