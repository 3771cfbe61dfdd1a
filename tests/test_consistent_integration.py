"""Variationally consistent nodal integration: the patch test on perturbed and cracked lattices.

The plain least-squares operator is integration consistent only on the regular lattice (docs/
validation.md §2): on a lattice perturbed by 10 % of R, uniform strain leaves interior forces of
order k_n |u|. ``integration = "consistent"`` (the default ``auto`` switches it on there) makes
the smallest change of the weights that restores consistency while keeping the fit exact.
"""

import numpy as np
import pytest

from impactdem.analysis import scenes
from impactdem.models.strain.operator import interior_elements

MAT = {"model": "elastic", "density": 8000.0, "youngs_modulus": 200e9, "poisson_ratio": 0.3}


def block(space: str, integration: str, perturbation: float = 0.1) -> dict:
    body = {"shape": "cylinder", "radius": 2e-3, "length": 4e-3} if space == "axisymmetric" \
        else {"shape": "rectangle", "width": 2e-3, "height": 4e-3}
    return {"name": "patch", "body": body,
            "lattice": {"elements_across": 10, "perturbation": perturbation, "seed": 7},
            "material": MAT, "link_law": {"model": "mls-stress"},
            "strain_recovery": {"model": "least-squares", "integration": integration},
            "time": {"end": 1e-6}}


def interior_residual(sim, grad_u) -> float:
    """max |f| over elements whose shape function stays off the boundary, / (k_n |u|_max), for
    the linear response (f(+eps) - f(-eps)) / 2 to x = X + eps (grad_u) X."""
    a, lat = sim.arrays, sim.lattice
    X = a["X"]
    G = np.asarray(grad_u, float)

    def forces(eps):
        a["x"][:] = X + eps * X @ G.T
        return sim.compute_forces().copy()

    eps = 1e-6
    f = 0.5 * (forces(eps) - forces(-eps))
    a["x"][:] = X
    inner = interior_elements(lat.n_elements, lat.links,
                              axis=lat.faces["axis"] if lat.axisymmetric else None)
    if lat.axisymmetric:  # the column next to the axis is part of the check
        assert np.isin(lat.faces["axis"], inner).sum() >= 5
    kn = float(a["link_law.table"][:, 0].max()) / 0.03  # the stabilisation is alpha k_n
    u = eps * float(np.abs(X @ G.T).max())
    return float(np.abs(f[inner]).max()) / (kn * u)


@pytest.mark.parametrize("space,grad", [
    ("plane-strain", [[1.0, 0.3], [0.3, -0.5]]),
    ("axisymmetric", [[1.0, 0.0], [0.0, 0.0]]),   # uniform radial expansion
    ("axisymmetric", [[0.0, 0.0], [0.0, 1.0]]),   # uniform axial strain
])
def test_perturbed_lattice_passes_the_patch_test(space, grad):
    """Mode H on a 10 %-perturbed lattice: with the plain operator the interior residual is
    O(1e-2 - 1) (measured), with the consistent one below 1e-8 (lsqr tolerance 1e-12 relative,
    amplified by the lattice's conditioning)."""
    plain = interior_residual(scenes.make(block(space, "nodal")), grad)
    fixed = interior_residual(scenes.make(block(space, "auto")), grad)
    assert plain > 1e-3
    assert fixed < 1e-8


def test_regular_lattice_is_left_alone():
    """auto leaves the regular lattice's operator bit for bit (it is consistent already)."""
    a = scenes.make(block("axisymmetric", "auto", 0.0)).arrays
    b = scenes.make(block("axisymmetric", "nodal", 0.0)).arrays
    np.testing.assert_array_equal(a["strain.grad"], b["strain.grad"])
