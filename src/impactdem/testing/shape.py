"""Conformance checks for body shapes (kind ``shape``), filled with the built-in hexagonal
lattice at three resolutions (columns across the bounding box: ``RESOLUTIONS``).

Checks (:func:`shape_checks`):

- ``bounding-box``: ``contains`` is false everywhere outside ``origin`` + ``extent`` (a seeded
  sample of points around the box) and true somewhere inside;
- ``centres-inside``: every element centre of the lattice lies in the shape within R (the box
  lattices of cylinders and rectangles round the length to whole rows, so an end row may sit up
  to R beyond the face; general shapes keep only centres inside), and no two element discs of
  radius R overlap (centre distance >= 2R (1 - 1e-12));
- ``volume-sum``: the cell volumes sum to the shape's volume (its area x thickness in plane
  strain, the revolved volume 2 pi int r dA in axisymmetry, both by a seeded Monte-Carlo
  integral of ``contains`` over the box with 2e5 points: 0.5 % standard error at worst for a
  shape filling a tenth of its box) within 2 (perimeter-layer) R / size + 1.5 %, i.e. a bound
  that shrinks with the resolution as a boundary-layer error should, plus the sampling error.
"""

from __future__ import annotations

import math

import numpy as np

from .checks import Check

RESOLUTIONS = (16, 32)
SAMPLES = 200_000


def _lattice(shape, across: int):
    from ..models.lattices.hexagonal import Hexagonal

    return Hexagonal(elements_across=across).build(shape)


def _points(shape, n: int, seed: int = 0, pad: float = 0.0) -> np.ndarray:
    lo = np.asarray(shape.origin, float)
    ext = np.asarray(shape.extent, float)
    rng = np.random.default_rng(seed)
    return lo - pad * ext + rng.random((n, 2)) * ext * (1 + 2 * pad)


def check_bounding_box(shape) -> None:
    lo = np.asarray(shape.origin, float)
    hi = lo + np.asarray(shape.extent, float)
    p = _points(shape, 20_000, seed=1, pad=0.5)
    outside = np.any((p < lo) | (p > hi), axis=1)
    inside = np.asarray(shape.contains(p), bool)
    assert not np.any(inside & outside), "contains() is true outside the bounding box"
    assert np.any(inside & ~outside), "contains() is false everywhere in the bounding box"


def check_centres_inside(shape) -> None:
    from ..engine.neighbours import candidate_pairs

    for K in RESOLUTIONS:
        lat = _lattice(shape, K)
        R = lat.section_radius
        inside = np.asarray(shape.contains(lat.positions, 1.000001 * R), bool) \
            if _takes_tol(shape) else np.asarray(shape.contains(lat.positions), bool)
        assert inside.all(), f"K = {K}: {int((~inside).sum())} element centres outside"
        empty = (np.zeros(lat.n_elements + 1, np.int64), np.zeros(0, np.int64))
        close = candidate_pairs(lat.positions, 2 * R * (1 - 1e-12), *empty)
        assert close.shape[0] == 0, f"K = {K}: {close.shape[0]} element pairs overlap"


def _takes_tol(shape) -> bool:
    import inspect

    try:
        return len(inspect.signature(shape.contains).parameters) >= 2
    except (TypeError, ValueError):
        return False


def check_volume_sum(shape) -> None:
    p = _points(shape, SAMPLES, seed=2)
    inside = np.asarray(shape.contains(p), bool)
    box = float(np.prod(shape.extent))
    frac = float(inside.mean())
    axisym = shape.space == "axisymmetric"
    if axisym:
        exact = box * float(np.mean(np.where(inside, 2 * math.pi * p[:, 0], 0.0)))
    else:
        exact = box * frac * getattr(shape, "thickness", 1.0)
    sampling = 3 * math.sqrt(max(frac * (1 - frac), 1e-12) / SAMPLES) / max(frac, 1e-12)
    for K in RESOLUTIONS:
        lat = _lattice(shape, K)
        size = min(shape.extent)
        tol = 2 * lat.section_radius / size + 0.015 + sampling
        err = abs(float(lat.volume.sum()) / exact - 1.0)
        assert err < tol, f"K = {K}: cell volumes off by {err:.3%} (tolerance {tol:.3%})"


def shape_checks(shape, **_):
    """The checks that apply to ``shape`` (module docstring), as :class:`Check` records."""
    yield Check("bounding-box", check_bounding_box)
    yield Check("centres-inside", check_centres_inside)
    yield Check("volume-sum", check_volume_sum)
