"""Formulations for any Poisson ratio (docs/validation.md, "Stability suite", "Waves", "Yield").

Each formulation declares the nu range where it is stable; these tests check the claims on a free
plane-strain patch (assembled stiffness) and dynamically, and check the long-wave speeds and the
uniaxial yield stress of the default formulation (mls-stress, "Mode H").
"""

import math

import pytest

from impactdem.analysis import scenes, stability, uniaxial, waves
from impactdem.errors import ModelError

NUS = (0.0, 0.2, 0.35, 0.45, 0.49)
#: (link law, largest nu it claims to be stable at)
CLAIMS = {"elastic": 0.25, "mls-shear": 0.45, "mls-stress": 0.499}


@pytest.mark.parametrize("law", sorted(CLAIMS))
@pytest.mark.parametrize("nu", NUS)
def test_free_patch_stiffness(law, nu):
    """Inside its claimed range a formulation has no negative stiffness eigenvalue on a free
    patch; rigid motions are the zero modes (3 when rotation is free of energy: objective
    formulations; the pairwise shear springs of 'elastic' make rotation cost energy, 2 zero
    modes). Outside the claim (where physics.md predicts instability) negative modes exist.
    Tolerance: eigenvalues below 1e-8 of the largest count as zero (the finite-difference
    stiffness is exact to ~1e-9 relative)."""
    sim = scenes.make(scenes.patch(law, nu, across=10, rows=5))
    census = stability.eigen_census(stability.assembled_stiffness(sim))
    assert census["asymmetry"] < 1e-6  # energy-consistent forces: symmetric stiffness
    if nu <= CLAIMS[law]:
        assert census["negative"] == 0
        assert census["zero"] == (2 if law == "elastic" else 3)
    else:
        assert census["negative"] > 0


@pytest.mark.parametrize("law", sorted(CLAIMS))
@pytest.mark.parametrize("nu", NUS)
def test_random_velocity_run_is_stable_where_claimed(law, nu):
    """1e4 steps at 0.9 dt_crit with random velocities: the central-difference shadow energy
    (exactly conserved for a linear stable system) changes by < 0.1 % where the formulation
    claims stability; measured < 1e-5. Where it is unstable it grows without bound."""
    if nu > CLAIMS[law]:
        sim = scenes.make(scenes.patch(law, nu, across=10, rows=5))
        assert stability.random_velocity_run(sim, steps=2000) > 1.0
        return
    sim = scenes.make(scenes.patch(law, nu, across=10, rows=5))
    assert stability.random_velocity_run(sim, steps=10_000) < 1e-3


@pytest.mark.parametrize("nu", (0.0, 0.35, 0.49))
@pytest.mark.parametrize("polarization", ("P", "S"))
def test_default_formulation_long_wave_speeds(nu, polarization):
    """Mode H reproduces c_P = sqrt((lambda+2mu)/rho) and c_S = sqrt(mu/rho) within 1 %
    (measured |error| <= 0.3 % with a 24-spacing ramp; the residual is lattice dispersion)."""
    r = waves.measure("mls-stress", nu, polarization, columns=120, ramp_spacings=24)
    assert abs(r["error"]) < 0.01, r


def test_paper_links_shear_wave_error():
    """The pairwise links' transverse speed is wrong by design: c_T^2 ratio 2(1-3nu)/(1-2nu)
    (physics.md §1.4), i.e. +41.4 % in c_S at nu = 0. Measured within 2 % of that prediction."""
    r = waves.measure("elastic", 0.0, "S", columns=120, ramp_spacings=24)
    predicted = math.sqrt(2.0) - 1.0
    assert abs(r["error"] - predicted) < 0.02, r


def test_default_formulation_yields_at_sigma_y():
    """Quasi-static uniaxial compression of a copper cylinder (aspect 3): the stress at three
    times the yield strain matches the bilinear curve within 2 % and the elastic modulus
    within 2 % (measured +0.4 % and -0.8 %; end and free-surface effects are O(R/L))."""
    r = uniaxial.apparent_yield(uniaxial.compression("mls-stress", across=5, aspect=3))
    assert abs(r["error"]) < 0.02, r
    assert abs(r["modulus_error"]) < 0.02, r


def test_unstable_choices_are_refused():
    """Outside its range a formulation is refused with a message naming the key, unless the
    scene opts in with allow_unstable."""
    with pytest.raises(ModelError, match="poisson_ratio"):
        scenes.make(scenes.patch("elastic", 0.35, allow_unstable=False))
    with pytest.raises(ModelError, match="poisson_ratio"):
        scenes.make(scenes.patch("mls-shear", 0.49, allow_unstable=False))
    with pytest.raises(ModelError, match="alpha"):
        data = scenes.patch("mls-stress", 0.3, allow_unstable=False)
        data["link_law"]["alpha"] = 0.0
        scenes.make(data)
    scenes.make(scenes.patch("mls-stress", 0.49, allow_unstable=False))


@pytest.mark.parametrize("law", ("paper", "mls-shear"))
def test_plastic_link_formulations_refused_in_axisymmetry(law):
    """The link-level plastic formulations blow up in axisymmetric plasticity (theory.md §2.3,
    §2.4); they are refused there with the reason, unless the scene opts in."""
    data = {"name": "t", "body": {"shape": "cylinder", "radius": 1e-3, "length": 3e-3},
            "lattice": {"model": "hexagonal", "elements_across": 3},
            "material": dict(uniaxial.COPPER, poisson_ratio=0.2), "link_law": {"model": law},
            "time": {"end": 1e-6}}
    with pytest.raises(ModelError, match="unstable"):
        scenes.make(data)
    scenes.make(dict(data, allow_unstable=True))
