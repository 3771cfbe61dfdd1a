"""Foundation: static patch tests and conservation laws of the elastic link law.

Plane strain, nu = 0.2, where the eq. (1) springs with k_s/k_n = 1 - 4 nu reproduce isotropic
elasticity exactly under an affine (Cauchy-Born) strain (docs/physics.md §1.2). Axisymmetric
rings: uniform radial expansion is force-free off the free surface (§1.5).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from impactdem.config import scene_from_dict
from impactdem.engine import Simulation

E, NU = 200e9, 0.2
LAM = E * NU / ((1 + NU) * (1 - 2 * NU))
MU = E / (2 * (1 + NU))
EPS = 1e-6  # small strain: geometric nonlinearity of |x_j - x_i| enters at O(EPS) ~ 1e-6


@pytest.fixture(scope="module")
def patch(registry, commensurate):
    """~10 x 10 mm free plane-strain block, 10 columns, height a whole number of 2R (regular
    lattice: 95 elements, 60 with all 6 links)."""
    sim = Simulation(scene_from_dict(_rectangle(commensurate(10e-3, 10e-3, 10)), registry))
    deg = np.bincount(sim.arrays["links"].ravel(), minlength=sim.lattice.n_elements)
    return sim, np.flatnonzero(deg == 6)


def _rectangle(height):
    return {"body": {"shape": "rectangle", "width": 10e-3, "height": height},
            "lattice": {"elements_across": 10},
            "material": {"model": "elastic", "density": 8000.0, "youngs_modulus": E,
                         "poisson_ratio": NU},
            "link_law": {"model": "elastic"},  # the paper's eq. (1) springs under test
            "time": {"end": 1e-6}}


def test_patch_lattice_is_regular(patch):
    """Premise of the patch tests: every link has length 2R (to round-off)."""
    sim, _ = patch
    X, links = sim.arrays["X"], sim.arrays["links"]
    L = np.linalg.norm(X[links[:, 1]] - X[links[:, 0]], axis=1)
    np.testing.assert_allclose(L, 2 * sim.lattice.section_radius, rtol=1e-12)


def _impose(sim, grad):
    a = sim.arrays
    a["x"][:] = a["X"] + a["X"] @ np.asarray(grad, float).T
    return sim.compute_forces().copy()


def _interior_stress(sim, inner, grad, link_virial):
    a, lat = sim.arrays, sim.lattice
    _impose(sim, grad)
    cell = 2.0 * math.sqrt(3.0) * lat.section_radius ** 2 * lat.thickness
    loop, names = sim.link_loop()
    assert names == ["x", "f", "links", "link_law.table"]

    def kernel(x, X, f, links, table):
        loop(x, f, links, table)

    return link_virial(kernel, a["x"], a["X"], a["links"], a["link_law.table"], inner, cell)


def moduli_from_patch(sim, inner, link_virial, eps=EPS):
    """(E, nu) of the lattice from uniaxial strain (lambda + 2 mu, lambda) and pure shear (mu)."""
    s_uni = _interior_stress(sim, inner, [[eps, 0.0], [0.0, 0.0]], link_virial)
    s_shear = _interior_stress(sim, inner, [[0.0, eps], [eps, 0.0]], link_virial)
    c11, c12, mu = s_uni[0, 0] / eps, s_uni[1, 1] / eps, s_shear[0, 1] / (2.0 * eps)
    lam = c12
    return mu * (3 * lam + 2 * mu) / (lam + mu), lam / (2 * (lam + mu)), c11, lam, mu


def test_patch_recovers_E_and_nu(patch, link_virial):
    """Uniaxial strain and pure shear on the interior recover E and nu (spec: within 1 %).

    Measured: |dE/E| ~ 1e-6, |dnu| ~ 1e-6 (the O(EPS) geometric nonlinearity). The 1e-3
    tolerance used here is 10x inside the 1 % specification and still 1000x above the noise.
    """
    sim, inner = patch
    E_m, nu_m, c11, lam, mu = moduli_from_patch(sim, inner, link_virial)
    assert c11 == pytest.approx(LAM + 2 * MU, rel=1e-3)
    assert lam == pytest.approx(LAM, rel=1e-3)
    assert mu == pytest.approx(MU, rel=1e-3)
    assert E_m == pytest.approx(E, rel=1e-3)
    assert nu_m == pytest.approx(NU, rel=1e-3)
    # isotropy: uniaxial strain along y (the lattice's link direction) gives the same moduli
    s_y = _interior_stress(sim, inner, [[0.0, 0.0], [0.0, EPS]], link_virial)
    assert s_y[1, 1] / EPS == pytest.approx(c11, rel=1e-3)
    assert s_y[0, 0] / EPS == pytest.approx(lam, rel=1e-3)


def test_default_lattice_on_any_height_recovers_E(registry, link_virial):
    """A scene whose height is not a whole number of 2R (10 mm, 10 columns: 8.66 steps) still
    gives E and nu within the 1 % specification: the default lattice is not stretched to fit
    (fit_length = false), so pairwise links stay isotropic (a 0.962 stretch made E 6 % low)."""
    sim = Simulation(scene_from_dict(_rectangle(height=10e-3), registry))
    inner = np.flatnonzero(np.bincount(sim.arrays["links"].ravel()) == 6)
    E_m, nu_m, *_ = moduli_from_patch(sim, inner, link_virial)
    assert E_m == pytest.approx(E, rel=0.01)
    assert nu_m == pytest.approx(NU, rel=0.01)


@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
    lambda g: max(map(abs, g)) > 1e-3))
def test_affine_field_leaves_interior_force_free(patch, g):
    """Any affine displacement (strain + rotation): the opposite links of an interior element
    are deformed identically, so its net force vanishes. Tolerance 1e-8 of k_n |u|: the force
    comes from d - L0 with d ~ 4e-4 m and d - L0 ~ 1e-10 m, i.e. ~1e-16/1e-6 = 1e-10 round-off
    (measured ~2e-10)."""
    sim, inner = patch
    grad = EPS * np.array(g).reshape(2, 2) / max(map(abs, g))  # |grad| = EPS: fixed round-off
    f = _impose(sim, grad)
    u = np.abs(sim.arrays["x"] - sim.arrays["X"]).max()
    kn = sim.arrays["link_law.table"][:, 0].max()
    assert np.abs(f[inner]).max() < 1e-8 * kn * u


@given(st.floats(0.0, 2.0 * math.pi), st.floats(1e-4, 1e-2))
def test_rigid_translation_is_force_free(patch, angle, size):
    """Rigid translation of the whole free block by 0.1-10 mm in any direction: no force
    anywhere, < 1e-12 relative to k_n |u|. The residual is round-off of x_j - x_i, about
    k_n ulp(1e-2 m) ~ k_n 2e-18 m, i.e. < 2e-14 k_n |u| at |u| >= 1e-4 m (measured ~1e-15)."""
    sim, _ = patch
    a = sim.arrays
    u = size * np.array([math.cos(angle), math.sin(angle)])
    a["x"][:] = a["X"] + u
    f = sim.compute_forces()
    kn = a["link_law.table"][:, 0].max()
    assert np.abs(f).max() < 1e-12 * kn * size
    assert sim.energies()["elastic"] < 1e-20 * kn * size ** 2


# White-noise velocities excite the highest lattice modes, whose velocity-Verlet energy error is
# O((omega dt)^2): at the default safety factor 0.5 the full-step energy swings by ~2 %, right at
# the health limit, so the free-flight runs use a smaller step (error ~0.3 %).
FREE_FLIGHT_TIME = {"end": 5e-6, "safety_factor": 0.2}


def _free_flight(sim, seed, components):
    a = sim.arrays
    rng = np.random.default_rng(seed)
    a["v"][:] = 0.0
    a["v"][:, components] = rng.normal(0.0, 1.0, (a["v"].shape[0], len(components)))
    p0 = (a["mass"][:, None] * a["v"]).sum(axis=0)
    scale = (a["mass"][:, None] * np.abs(a["v"])).sum()
    summary = sim.run()
    p1 = (a["mass"][:, None] * a["v"]).sum(axis=0)
    return p0, p1, scale, summary


def test_momentum_conserved_plane_strain(registry, rectangle_scene):
    """Free block with random velocities (both components): total momentum is conserved to
    round-off. Tolerance 1e-12 of sum m|v| (~300 steps x 1e-16 per step ~ 3e-14; measured
    ~1e-15)."""
    sim = Simulation(scene_from_dict(rectangle_scene(time=FREE_FLIGHT_TIME), registry))
    p0, p1, scale, s = _free_flight(sim, 1, [0, 1])
    assert s["steps"] > 100
    assert np.abs(p1 - p0).max() < 1e-12 * scale
    assert abs(s["energy_balance_error"]) < 0.01  # the body deformed, stably


def test_axial_momentum_conserved_axisymmetric(registry, cylinder_scene):
    """Rings with random axial velocities: the axial momentum is conserved to round-off (the
    radial one is not a conserved quantity of rings: hoop forces are external in (r, z)).
    Link forces and the hoop/in-plane coupling each sum to zero in z. Tolerance as above."""
    sim = Simulation(scene_from_dict(cylinder_scene(time=FREE_FLIGHT_TIME), registry))
    p0, p1, scale, s = _free_flight(sim, 2, [1])
    assert s["steps"] > 100
    assert abs(p1[1] - p0[1]) < 1e-12 * scale


@pytest.mark.parametrize("weighting", ["ring", "uniform"])
def test_uniform_radial_expansion_is_force_free(registry, cylinder_scene, weighting):
    """u_r = eps r, u_z = 0 on a 6-column cylinder with ring-weighted least squares.

    Asserted: the linear response (symmetric difference (f(+eps) - f(-eps))/2, which cancels the
    O(eps^2) mismatch between the finite link stretch and the small-strain hoop energy) vanishes
    to < 1e-10 of k_n |u| on every element that is neither on the free surface (outer radius, end
    faces) nor a link neighbour of a surface element -- INCLUDING the column next to the axis.
    Measured: 3.5e-12 (axis column 1.8e-12). Control: the uniformly weighted operator fails this
    at the axis column (3e-3), which is what the ring weight is for (the plain fit is asked for:
    ``integration = "auto"`` would correct the uniform operator too,
    tests/test_consistent_integration.py).

    The layer adjacent to the free surface is excluded: there the coupling term sums the one-sided
    gradient weights of surface neighbours, a smeared discrete boundary traction (measured 4e-2
    next to the outer column), not an interior residual.
    """
    scene = cylinder_scene(across=6, length=8e-3,
                           strain_recovery={"model": "least-squares", "weighting": weighting,
                                            "integration": "nodal"})
    sim = Simulation(scene_from_dict(scene, registry))
    a, lat = sim.arrays, sim.lattice
    X = a["X"]

    def forces(eps):
        a["x"][:] = X
        a["x"][:, 0] = X[:, 0] * (1.0 + eps)
        return sim.compute_forces().copy()

    eps = 1e-5
    f = 0.5 * (forces(eps) - forces(-eps))
    surface = np.zeros(lat.n_elements, bool)
    for face in ("outer", "top", "bottom"):
        surface[lat.faces[face]] = True
    near = surface.copy()
    i, j = a["links"].T
    near[i[surface[j]]] = True
    near[j[surface[i]]] = True
    deep = ~near
    axis_col = np.zeros(lat.n_elements, bool)
    axis_col[lat.faces["axis"]] = True
    assert (deep & axis_col).sum() >= 10  # the axis column is really part of the check
    kn = a["link_law.table"][:, 0].max()
    rel = np.abs(f).max(axis=1) / (kn * eps * X[:, 0].max())
    if weighting == "uniform":  # control: the check does see an inconsistent operator
        assert rel[deep & axis_col].max() > 1e-4
        return
    assert rel[deep].max() < 1e-10
    assert rel[deep & axis_col].max() < 1e-10
    # the check is not vacuous: the surface carries the traction sigma_rr = 2 (lambda + mu) eps
    assert rel[lat.faces["outer"]].min() > 1e-2
