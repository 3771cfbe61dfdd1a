"""3D link law ``paper-3d`` through the whole engine (issue 13): patch test, energy consistency,
long-wave speeds against the lattice theory of docs/theory.md §11.2, stability census.

Tolerances: patch and rigid-motion forces are round-off (1e-10 of the largest force of the
strained state, ~1e3 terms of size 1); energy consistency by central differences, O(h^2)
truncation ~1e-10; wave speeds within 1 % (the ramp of 12 lattice steps leaves a measured
dispersion of 0.4 % in c_P at nu = 0).
"""

import math

import numpy as np
import pytest

from impactdem.analysis import scenes, three_d
from impactdem.models.links.paper3d import shear_ratio


def _sim(nu=0.2, size=(2, 1.5, 2.5)):
    return scenes.make(three_d.box_scene("paper-3d", nu, size, steps_per_mm=4))


def test_patch_test_affine_displacement_leaves_no_interior_force():
    sim = _sim()
    lat = sim.lattice
    rng = np.random.default_rng(0)
    G = rng.standard_normal((3, 3)) * 1e-3
    X = lat.positions
    sim.arrays["x"][:] = X @ (np.eye(3) + G).T + 1e-4
    f = sim.compute_forces()
    interior = np.setdiff1d(np.arange(lat.n_elements), lat.faces["boundary"])
    assert interior.size > 20
    scale = np.abs(f).max()
    assert scale > 0
    assert np.abs(f[interior]).max() <= 1e-10 * scale
    assert np.abs(f.sum(axis=0)).max() <= 1e-10 * np.abs(f).sum()


def test_translation_is_force_free_rotation_is_not():
    """The tangential springs act on the relative displacement: translation costs nothing, a
    rigid rotation loads them (objective = False, as the 2D 'elastic' law)."""
    sim = _sim()
    X = sim.lattice.positions
    sim.arrays["x"][:] = X * 1.001
    f_ref = np.abs(sim.compute_forces()).max()
    sim.arrays["x"][:] = X + np.array([3e-3, -1e-3, 2e-3])
    assert np.abs(sim.compute_forces()).max() <= 1e-10 * f_ref
    t = 1e-3
    Q = np.array([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]])
    sim.arrays["x"][:] = X @ Q.T
    sim.compute_forces()
    assert sim.energies()["elastic"] > 0.0


def test_forces_are_minus_the_energy_gradient():
    sim = _sim(size=(1, 1, 1))
    X = sim.lattice.positions
    rng = np.random.default_rng(1)
    base = X + rng.standard_normal(X.shape) * 1e-4 * sim.lattice.section_radius
    d = rng.standard_normal(X.shape)
    h = 1e-6 * sim.lattice.section_radius
    e = []
    for s in (1.0, -1.0):
        sim.arrays["x"][:] = base + s * h * d
        sim.compute_forces()
        e.append(sim.energies()["elastic"])
    sim.arrays["x"][:] = base
    f = sim.compute_forces()
    assert -(e[0] - e[1]) / (2 * h) == pytest.approx(float(np.sum(f * d)), rel=1e-6)


def _lattice_prediction(nu, pol):
    k = shear_ratio(nu)
    if pol == "P":  # C11 / (lambda + 2 mu), both from the same k_n (theory.md §11.2)
        return math.sqrt(4 * (1 + k) / (4.8 + 3.2 * k)) - 1
    return math.sqrt(2 * (1 + 3 * k) / (1.6 + 2.4 * k)) - 1  # spin-stiffened S / mu


@pytest.mark.parametrize("nu", [0.0, 0.2])
@pytest.mark.parametrize("pol", ["P", "S"])
def test_wave_speeds_along_100_follow_the_lattice_theory(nu, pol):
    """Measured long-wave speeds through Simulation match the cubic-lattice prediction within
    1 %; against the isotropic target only c_P at nu = 0 is within 1 % (validation.md §13.3)."""
    r = three_d.wave_speed("paper-3d", nu, pol)
    pred = _lattice_prediction(nu, pol)
    assert r["error"] == pytest.approx(pred, abs=0.01)
    if pol == "P" and nu == 0.0:
        assert abs(r["error"]) < 0.01
    else:
        assert abs(r["error"]) > 0.05  # the documented failure of pairwise 3D links


def test_stability_census_of_the_free_box():
    """Free 4 x 4 x 4-step box (63 elements): stable with the 3 translation zero modes for
    nu < 1/4, 6 zero modes at nu = 1/4 (k_s = 0: central springs, rotations free), negative
    modes as soon as k_s < 0."""
    rows = {r["nu"]: r for r in three_d.census("paper-3d", (0.0, 0.2, 0.25, 0.3, 0.49),
                                               size=(2, 2, 2), steps_per_mm=2)}
    for nu in (0.0, 0.2):
        assert rows[nu]["negative"] == 0 and rows[nu]["zero"] == 3
    assert rows[0.25]["negative"] == 0 and rows[0.25]["zero"] == 6
    assert rows[0.3]["negative"] > 0 and rows[0.49]["negative"] > rows[0.3]["negative"]
    assert all(r["asymmetry"] < 1e-6 for r in rows.values())


def test_unstable_nu_is_refused_unless_allowed():
    from impactdem.errors import ModelError

    data = three_d.box_scene("paper-3d", 0.3, allow_unstable=False)
    with pytest.raises(ModelError, match="stable for -1.0 < nu <= 0.25"):
        scenes.make(data)
