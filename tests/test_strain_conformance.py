"""Every built-in strain recovery passes the public conformance kit (impactdem.testing.strain),
one test id per (model, check).

Checks and tolerances (stated in the kit): affine (and, for quadratic bases, quadratic) fields
reproduced to 1e-10 relative at interior elements, free edges, corners and next to the axis, on
regular and randomly perturbed lattices (axisymmetry-admissible fields where mirror ghosts are
used); rigid rotation by any angle gives Green-Lagrange and Hencky strain < 1e-12; F independent
of the link order and of the CSR entry order (1e-12); uniform radial expansion gives
eps_rr = eps_tt exactly incl. the axis column; too-few-neighbour regions are flagged.
"""

import itertools

from impactdem.models.strain.least_squares import LeastSquares
from impactdem.models.strain.mls import MLS
from impactdem.testing import parametrize_with_checks

MODELS = [LeastSquares(), LeastSquares(weighting="uniform"), LeastSquares(weighting="ring")]
MODELS += [MLS(basis=b, weight=w, derivatives=d) for b, w, d in itertools.product(
    ("linear", "quadratic"), ("cubic-spline", "quartic-spline", "gaussian"), ("full", "diffuse"))]
MODELS += [MLS(basis=b, axis=a, ring_weight=r) for b, a, r in itertools.product(
    ("linear", "quadratic"), ("mirror", "none"), ("mean", "node"))]
MODELS += [MLS(axis="none"), MLS(basis="quadratic", axis="none", derivatives="diffuse"),
           MLS(edge_support=1.5), MLS(basis="quadratic", edge_support=1.25, support=2.5),
           MLS(support=1.5)]


@parametrize_with_checks(MODELS, max_examples=25)
def test_conformance(model, check):
    check(model)
