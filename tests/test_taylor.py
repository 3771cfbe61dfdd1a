"""Taylor bar (docs/validation.md, "Taylor bar"): the CI runs a coarse bar and compares it with
the independent axisymmetric FE reference (impactdem.reference) at the same coarse resolution."""

import pytest

from impactdem.config import load_scene
from impactdem.engine import Simulation
from impactdem.reference import FEConfig, run_taylor_fe

K = 6  # columns across the radius (321 rings); the FE uses the same 6 x 60 resolution


@pytest.fixture(scope="module")
def coarse():
    sim = Simulation(load_scene("examples/taylor_bar.toml",
                                [f"lattice.elements_across={K}", "output.frames=20"]))
    return sim, sim.run()


@pytest.fixture(scope="module")
def fe():
    return run_taylor_fe(FEConfig(n_radial=K, n_axial=10 * K))


def test_coarse_taylor_bar_against_reference_fe(coarse, fe):
    """Final length within 1.5 % and maximum radius (reconstructed surface) within 3 % of the FE
    at the same resolution. With the wall's end offsets and the observables' end faces and outer
    edges carried by the recovered F (validation.md §12) the measured differences at K = 6 are
    -0.1 % (length) and -0.9 % (radius); with rigid offsets they were +0.8 % and -2.0 %."""
    _, s = coarse
    assert s["length_m"] == pytest.approx(fe.length_m, rel=0.015)
    assert s["max_radius_surface_m"] == pytest.approx(fe.max_radius_m, rel=0.03)
    # the two radius conventions (centre + R, edge carried by F) agree to 1.5 % (measured 0.8 %)
    assert s["max_radius_m"] == pytest.approx(s["max_radius_surface_m"], rel=0.015)


def test_taylor_energy_budget(coarse):
    """Initial kinetic energy -> plastic work + stored elastic + wall penalty + residual kinetic,
    balance error < 1 % (measured 0.07 %). Most of it is dissipated plastically: the bar ends
    nearly at rest (residual kinetic < 10 %, plastic work > 85 % of the initial energy)."""
    sim, s = coarse
    e = s["energy"]
    ke0 = 0.5 * float((sim.arrays["mass"]).sum()) * 227.0 ** 2
    assert abs(s["energy_balance_error"]) < 0.01
    assert e["plastic_work"] > 0.85 * ke0
    assert e["kinetic"] < 0.10 * ke0
    assert e["boundary_work"] == 0.0  # a fixed wall does no work


def test_taylor_bar_deforms_like_a_mushroom(coarse):
    """Plastic strain is largest at the impact face (> 1; measured 3.4) and small in the rear
    fifth (< 10 %; measured 2.3 %, the FE at the same resolution has 4.6 % there: Taylor's
    undeformed rear part is ~9 mm long and only the reflected precursor yields it slightly)."""
    sim, _ = coarse
    eps_p = sim.arrays["material.state"][:, 4]
    z0 = sim.arrays["X"][:, 1]
    assert eps_p[z0 < 2e-3].max() > 1.0
    assert eps_p[z0 > 0.8 * 32.4e-3].max() < 0.1


@pytest.mark.slow
def test_taylor_bar_fine_resolution_meets_acceptance_band():
    """K = 24 (5,052 rings, ~100 s): L_f = 21.45 +- 0.3 mm and R_max (element centre + R,
    physics.md R6) = 7.25 +- 0.15 mm, the issue's acceptance band (measured 21.466 / 7.377 with the
    wall offsets carried by F, validation.md §12; 21.52 / 7.26 with rigid offsets). The
    extrapolated FE is 21.462 / 7.368: the band's upper radius edge is 0.02 mm away."""
    sim = Simulation(load_scene("examples/taylor_bar.toml",
                                ["lattice.elements_across=24", "output.frames=10"]))
    s = sim.run()
    assert abs(s["length_m"] - 21.45e-3) < 0.3e-3
    assert abs(s["max_radius_m"] - 7.25e-3) < 0.15e-3
