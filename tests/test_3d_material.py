"""3D element stress of ``mls-stress-3d`` and the 3D material updates (issue 13).

Tolerances: closed-form stresses are compared to 1e-12 relative (round-off of a handful of
products and one log); the scene-level stretch to 1e-10 (the recovered F is exact for affine
fields to ~1e-13, docs/theory.md §11.5).
"""

import math

import numpy as np
import pytest

from impactdem.analysis import scenes, three_d
from impactdem.models.links.mls_stress3d import MLSStress3D, neo_hookean_stress

VOIGT = ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))


def _neo(F, lam=60e9, mu=40e9):
    n = F.shape[0]
    P, sigma = np.zeros((n, 3, 3)), np.zeros((n, 6))
    e = neo_hookean_stress(F, np.ones(n), np.zeros(n, np.int64), P, sigma, np.array([lam, mu]))
    return P, sigma, e


def test_neo_hookean_cauchy_stress_in_uniaxial_stretch_is_the_closed_form():
    """F = diag(s, 1, 1): sigma_xx = (mu (s^2 - 1) + lambda ln s) / s,
    sigma_yy = sigma_zz = lambda ln s / s, no shear."""
    lam, mu = 60e9, 40e9
    s = np.array([0.9, 1.0, 1.002, 1.3])
    F = np.tile(np.eye(3), (len(s), 1, 1))
    F[:, 0, 0] = s
    _, sigma, _ = _neo(F, lam, mu)
    xx = (mu * (s ** 2 - 1) + lam * np.log(s)) / s
    yy = lam * np.log(s) / s
    scale = np.abs(xx).max()
    assert np.abs(sigma[:, 0] - xx).max() <= 1e-12 * scale
    assert np.abs(sigma[:, 1] - yy).max() <= 1e-12 * scale
    assert np.abs(sigma[:, 2] - yy).max() <= 1e-12 * scale
    assert np.abs(sigma[:, 3:]).max() <= 1e-12 * scale


def test_neo_hookean_cauchy_stress_is_p_ft_over_j_for_a_general_f():
    F = np.eye(3) + np.random.default_rng(3).standard_normal((5, 3, 3)) * 0.1
    P, sigma, _ = _neo(F)
    J = np.linalg.det(F)
    full = np.einsum("nab,ncb->nac", P, F) / J[:, None, None]
    assert np.abs(full - full.transpose(0, 2, 1)).max() <= 1e-12 * np.abs(full).max()
    for c, (a, b) in enumerate(VOIGT):
        assert np.abs(sigma[:, c] - full[:, a, b]).max() <= 1e-12 * np.abs(full).max()


def test_elements_without_a_strain_fit_carry_no_stress():
    F = np.tile(np.eye(3) * 1.01, (2, 1, 1))
    P, sigma = np.ones((2, 3, 3)), np.ones((2, 6))
    neo_hookean_stress(F, np.ones(2), np.array([0, 2]), P, sigma, np.array([1e9, 1e9]))
    assert np.all(P[1] == 0.0) and np.all(sigma[1] == 0.0) and sigma[0, 0] > 0.0


def test_scene_stretch_writes_the_stress_output_and_array():
    """A box stretched by F = diag(1.001, 1, 1) through the engine: every element with a fit
    has the closed-form sigma in ``link_law.sigma``, which is also the ``stress`` output."""
    sim = scenes.make(three_d.box_scene("mls-stress-3d", 0.3, size=(1.5, 1.5, 1.5)))
    mat = sim.scene.material
    lam, mu = mat.lame_lambda, mat.shear_modulus
    s = 1.001
    sim.arrays["x"][:] = sim.arrays["X"] * np.array([s, 1.0, 1.0])
    sim.compute_forces()
    sigma = sim.arrays[MLSStress3D.stress_array]
    fit = sim.arrays["strain.flag"] < 2
    assert fit.sum() > 10
    xx = (mu * (s ** 2 - 1) + lam * math.log(s)) / s
    assert np.abs(sigma[fit, 0] - xx).max() <= 1e-10 * xx
    assert np.abs(sigma[fit, 1] - lam * math.log(s) / s).max() <= 1e-10 * xx
    assert np.abs(sigma[fit, 3:]).max() <= 1e-10 * xx
    assert sim.outputs["stress"][0] == MLSStress3D.stress_array


def test_stress_attributes_match_the_2d_stress_law():
    law = MLSStress3D()
    assert law.stress_based and not law.needs_stress
    assert law.stress_array == "link_law.sigma"


@pytest.mark.parametrize("material", ["elastic", "j2"])
def test_both_paths_declare_the_stress_output(material):
    mat = dict(scenes.ELASTIC)
    if material == "j2":
        mat.update(model="j2-linear-hardening", yield_stress=200e6)
    sim = scenes.make(three_d.box_scene("mls-stress-3d", 0.3, size=(1, 1, 1), material=mat))
    assert sim.outputs["stress"][0] == "link_law.sigma"
    assert sim.arrays["link_law.sigma"].shape == (sim.lattice.n_elements, 6)
