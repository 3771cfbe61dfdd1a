"""Contracts of the geometry kinds: ``shape`` (what region a body fills) and ``lattice``."""

from __future__ import annotations

from . import simple_contract

#: A shape: ``space`` ("axisymmetric" | "plane-strain"), ``extent`` (across, along) and ``origin``
#: of its bounding box [m]; optionally ``contains(points) -> bool mask`` for non-box shapes.
shape_problems = simple_contract(
    ("space", 'class attribute: "axisymmetric" or "plane-strain"'),
    ("extent", "property: (across, along) size of the bounding box [m]"),
    ("origin", "property: lower corner of the bounding box [m]"),
)

#: A lattice: ``build(shape) -> LatticeData`` (positions, volumes, links, faces; SI units).
lattice_problems = simple_contract(
    ("build", "method build(shape) -> impactdem.interfaces.LatticeData"),
)
