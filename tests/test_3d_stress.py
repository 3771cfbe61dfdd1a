"""3D stress-based formulation (issue 13, item 4): strain recovery ``least-squares-3d`` and
link law ``mls-stress-3d`` (Mode H in 3D, neo-Hookean) through the whole engine.

Tolerances: patch and rigid-motion forces are round-off (1e-10 of the largest force of the
strained state); energy consistency O(h^2) ~ 1e-10 by central differences; long-wave (modal)
speeds within 1 % as the issue asks (measured within 0.02 %, the O((kh)^2) dispersion of the
strip's fundamental mode); pulse arrival speeds within 1.5 % (they carry the dispersion at the
pulse scale, measured up to 1.06 % at nu = 0.49).
"""

import math

import numpy as np
import pytest

from impactdem.analysis import scenes, three_d
from impactdem.errors import ModelError
from impactdem.models.strain.least_squares3d import (
    consistency_residual3,
    least_squares_operator3,
)


def _sim(nu=0.3, size=(2, 1.5, 2.5), **extra):
    return scenes.make(three_d.box_scene("mls-stress-3d", nu, size, steps_per_mm=4, **extra))


def _strain_rows(lat):
    return np.bincount(lat.links.ravel(), minlength=lat.n_elements) == 12


def test_operator_is_exact_for_affine_fields_and_corrected_at_box_edges():
    sim = _sim()
    lat = sim.lattice
    G = np.random.default_rng(2).standard_normal((3, 3)) * 1e-3
    sim.arrays["x"][:] = lat.positions @ (np.eye(3) + G).T + 2e-4
    sim.compute_forces()
    assert np.abs(sim.arrays["F"] - (np.eye(3) + G)).max() <= 1e-13
    # the plain fit is not integration consistent next to the box's edges; the corrected one is
    ptr, idx, grad, _, _ = least_squares_operator3(lat.positions, lat.links)
    full = _strain_rows(lat)
    scale = lat.volume.max() / lat.section_radius
    plain = np.abs(consistency_residual3(ptr, idx, grad, lat.volume)[full]).max() / scale
    used = consistency_residual3(sim.arrays["strain.ptr"], sim.arrays["strain.idx"],
                                 sim.arrays["strain.grad"], lat.volume)
    assert plain > 1e-3
    assert np.abs(used[full]).max() / scale <= 1e-12


def test_patch_test_no_force_at_any_element_with_its_full_star():
    sim = _sim()
    lat = sim.lattice
    G = np.random.default_rng(0).standard_normal((3, 3)) * 1e-3
    sim.arrays["x"][:] = lat.positions @ (np.eye(3) + G).T
    f = sim.compute_forces()
    full = _strain_rows(lat)
    assert full.sum() > 50
    assert np.abs(f[full]).max() <= 1e-10 * np.abs(f).max()
    assert np.abs(f.sum(axis=0)).max() <= 1e-10 * np.abs(f).sum()


@pytest.mark.parametrize("angle", [0.3, 2.0])
def test_rigid_rotation_is_force_free(angle):
    sim = _sim()
    X = sim.lattice.positions
    sim.arrays["x"][:] = X * 1.001
    f_ref = np.abs(sim.compute_forces()).max()
    axis = np.array([1.0, 2.0, -0.5]) / math.sqrt(5.25)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    Q = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
    sim.arrays["x"][:] = X @ Q.T + 1e-3
    assert np.abs(sim.compute_forces()).max() <= 1e-8 * f_ref


def test_forces_are_minus_the_energy_gradient():
    sim = _sim(size=(1, 1, 1))
    X = sim.lattice.positions
    rng = np.random.default_rng(1)
    base = X @ (np.eye(3) + rng.standard_normal((3, 3)) * 1e-3).T \
        + rng.standard_normal(X.shape) * 1e-3 * sim.lattice.section_radius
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


@pytest.mark.parametrize("nu", [0.0, 0.35, 0.49])
@pytest.mark.parametrize("pol", ["P", "S"])
def test_long_wave_speeds_within_one_percent(nu, pol):
    modal = three_d.modal_speed("mls-stress-3d", nu, pol)
    assert abs(modal["error"]) < 0.01
    assert abs(modal["error"]) < 5e-4  # measured 1.8e-4 at 96 steps: O((kh)^2)
    pulse = three_d.wave_speed("mls-stress-3d", nu, pol)
    assert abs(pulse["error"]) < 0.015


def test_stability_census_stays_positive_to_nu_049():
    """Free 4 x 4 x 4-step box: no negative eigenvalue and exactly the 6 rigid-body zero modes
    (the formulation is objective) for nu up to 0.49."""
    rows = three_d.census("mls-stress-3d", (0.0, 0.2, 0.35, 0.45, 0.49), size=(2, 2, 2),
                          steps_per_mm=2)
    for r in rows:
        assert r["negative"] == 0 and r["zero"] == 6, r
        assert r["asymmetry"] < 1e-6


def test_stabilisation_gives_the_x_point_mode_its_energy():
    """The X-point checkerboard u_y = cos(pi i_x) has zero first-ring least-squares gradient at
    every element whose neighbours have full stars (plain fit, ``integration = "nodal"``: zero
    bulk strain energy: an hourglass mode
    of nodal integration on the infinite lattice; on the small free boxes of the census the
    surface rows still stiffen it, so the census alone does not show it). The non-affine links
    (alpha > 0) give it a bulk energy."""
    energies = {}
    for alpha in (0.0, 0.03):
        sim = scenes.make(three_d.box_scene({"model": "mls-stress-3d", "alpha": alpha}, 0.3,
                                            (3, 3, 3), steps_per_mm=2, allow_unstable=True,
                                            strain_recovery={"model": "least-squares-3d",
                                                             "integration": "nodal"}))
        lat = sim.lattice
        X, h = lat.positions, lat.spacing
        amp = 1e-9
        sim.arrays["x"][:] = X
        sim.arrays["x"][:, 1] += amp * np.cos(np.pi * np.round((X[:, 0] - X[:, 0].min()) / h))
        sim.compute_forces()
        full = _strain_rows(lat)
        deep = full.copy()
        np.logical_and.at(deep, lat.links[:, 0], full[lat.links[:, 1]])
        np.logical_and.at(deep, lat.links[:, 1], full[lat.links[:, 0]])
        grad = np.abs(sim.arrays["F"][deep] - np.eye(3)).max() * h / amp
        assert deep.sum() > 10 and grad <= 1e-6
        energies[alpha] = sim.energies()["elastic"]
        D = X[lat.links[:, 1]] - X[lat.links[:, 0]]
        xy = (np.abs(D[:, 0]) > 0.5 * h) & (np.abs(D[:, 1]) > 0.5 * h)
        k = sim.arrays["link_law.table"][:, 0]
        expected = float(np.sum(k[xy])) * amp ** 2  # ½ k (sqrt 2 amp)^2 per x-y link
    # the links' share is their stretch energy (F_bar ~ I: within 30 %, the surface rows)
    assert energies[0.03] - energies[0.0] == pytest.approx(expected, rel=0.3)
    assert expected > 0.0


@pytest.mark.parametrize("nu", [0.0, 0.49])
def test_random_velocity_run_at_0_9_dt_crit_is_stable(nu):
    """Free box, random velocities, 2000 steps at 0.9 dt_crit (the engine's power-iteration
    estimate): the central-difference shadow energy, exactly conserved by a stable linear
    system, changes by less than 1e-4 (an unstable mode grows it without bound)."""
    from impactdem.analysis.stability import random_velocity_run

    sim = _sim(nu=nu, size=(1.5, 1.5, 1.5))
    growth = random_velocity_run(sim, steps=2000, dt_factor=0.9)
    assert abs(growth) < 1e-4


def test_refusals_name_the_key():
    data = three_d.box_scene("mls-stress-3d", 0.3)
    del data["strain_recovery"]
    with pytest.raises(ModelError, match="least-squares-3d"):
        scenes.make(data)
    assert "j2-linear-hardening" in __import__(
        "impactdem.models.links.mls_stress3d", fromlist=["MATERIALS"]).MATERIALS
    with pytest.raises(ModelError, match="for 3D lattices"):
        scenes.make(scenes.patch("mls-stress-3d", 0.3))


def test_quarter_model_is_the_exact_quarter_of_the_whole_cylinder():
    """With mirror ghosts on the symmetry planes (and half cells / half links there) the
    quarter of an mls-stress-3d cylinder follows the whole one: the same forces on interior
    elements, half per plane on the planes, and the same motion over 200 steps (1e-9 of the
    displacement: round-off)."""
    body = {"shape": "cylinder-3d", "radius": 1.5e-3, "length": 3e-3}
    lattice = {"model": "fcc", "elements_across": 3}
    full = scenes.make(three_d.box_scene("mls-stress-3d", 0.35, body=body, lattice=lattice))
    quarter = scenes.make(three_d.box_scene(
        "mls-stress-3d", 0.35, body=dict(body, symmetry=["x", "y"]), lattice=lattice,
        boundary=[{"model": "symmetry-plane", "axis": "x"},
                  {"model": "symmetry-plane", "axis": "y"}]))
    Xf, Xq = full.lattice.positions, quarter.lattice.positions
    key = {tuple(np.round(p / 1e-3, 9)): i for i, p in enumerate(Xf)}
    match = np.array([key[tuple(np.round(p / 1e-3, 9))] for p in Xq])
    for sim in (full, quarter):
        sim.arrays["x"][:] = sim.arrays["X"] + three_d.mirror_symmetric_field(sim.arrays["X"])
    ff, fq = full.compute_forces()[match], quarter.compute_forces()
    assert np.abs(quarter.arrays["F"] - full.arrays["F"][match]).max() <= 1e-12
    planes = np.abs(Xq[:, :2]) < 1e-12
    scale = np.abs(ff).max()
    for a in range(3):
        expect = ff[:, a] * 0.5 ** planes.sum(axis=1)
        free = ~planes[:, a] if a < 2 else np.ones(len(Xq), bool)
        assert np.abs(fq[free, a] - expect[free]).max() <= 1e-9 * scale
    dt = 0.5 * min(full.dt_crit, quarter.dt_crit)
    full.advance(200, dt)
    quarter.advance(200, dt)
    u = np.abs(full.arrays["x"] - full.arrays["X"]).max()
    assert np.abs(quarter.arrays["x"] - full.arrays["x"][match]).max() <= 1e-9 * u


def test_yield_in_uniaxial_stress_within_two_percent():
    """Quarter copper bar (sigma_y 400 MPa, E_t 100 MPa, nu 0.35) compressed quasi-statically
    (60 transits) in uniaxial stress to 3 eps_y with mls-stress-3d + Hencky J2 (plasticity3d):
    the mean Cauchy stress against the log strain of the gauge follows the bilinear curve within
    2 % (the issue's tolerance; measured <= 0.2 %), the modulus within 2 %, and the energy
    balance (stored + plastic work - boundary work) closes to 1e-3 of the boundary work."""
    r = three_d.uniaxial_stress()
    E, Et, sy = 117e9, 100e6, 400e6
    eps, sig = r["strain"], r["stress"]
    ref = np.where(eps < sy / E, E * eps, sy + Et * (eps - sy / E))
    plastic = eps > 1.5 * r["eps_y"]
    assert plastic.sum() >= 5
    assert np.abs(sig[plastic] / ref[plastic] - 1).max() < 0.02
    elastic = (eps > 0.2 * r["eps_y"]) & (eps < 0.8 * r["eps_y"])
    modulus = np.polyfit(eps[elastic], sig[elastic], 1)[0]
    assert modulus == pytest.approx(E, rel=0.02)
    e = r["energy"]
    assert e["plastic_work"] > 0.5 * e["boundary_work"]
    assert abs(e["total"]) < 1e-3 * e["boundary_work"]
