"""Issue 7: a rigid wall that adds (almost) no compliance. The penalty wall's springs lengthen
the contact of a body bouncing off it; as ``stiffness_factor`` grows the contact time converges
to that of the reference FE's kinematic wall, and the stable step shrinks with the declared wall
stiffness (docs/validation.md §10.4)."""

from pathlib import Path

import pytest

from impactdem.analysis.wall_contact import contact_time, scene_dict
from impactdem.reference.fe_axisym import FEConfig, run_taylor_fe

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def fe_contact_time():
    """Kinematic-wall FE of examples/elastic_impact.toml (elastic, 4 x 80 quads): 22.35 us
    (8 x 160: 22.30 us; 2 L / c0 = 22.10 us)."""
    cfg = FEConfig(radius_m=2e-3, length_m=40e-3, velocity_m_s=10.0, density=8930.0,
                   youngs_modulus=117e9, poisson_ratio=0.2, elastic=True, end_time=40e-6,
                   n_radial=4, n_axial=80)
    return run_taylor_fe(cfg, n_frames=4).last_contact_time


def test_stiffer_wall_converges_to_the_kinematic_contact_time(fe_contact_time):
    """Axisymmetric elastic rod (6 columns), wall stiffness factor 1 and 64. Measured: contact
    +1.1 % / -0.3 % against the FE's 22.35 us, dt_crit 5.87e-8 s / 1.29e-8 s. Tolerances: the
    stiff wall within 0.5 % of the FE (the FE's own resolution changes it by 0.2 %), the default
    wall at least 0.5 % longer than the stiff one; the step shrinks by more than 4x (the wall
    spring dominates omega_max; sqrt(64) = 8 if it were alone). This is the penalty's own
    compliance, so it is measured with the rigid end offsets (``end_offset = "reference"``).

    With the default offsets carried by F (validation.md §12) the contact lasts 22.70 us at
    factor 64 (22.74 us at 1): +1.6 % against the FE, and the wall stiffness no longer sets it;
    checked within 2.5 % here as a recorded cost of that default (the Taylor radius it fixes
    is worth 2-3 %)."""
    data = scene_dict(EXAMPLES / "elastic_impact.toml")
    data["boundary"][0]["end_offset"] = "reference"
    soft = contact_time(data, 1.0)
    stiff = contact_time(data, 64.0)
    assert stiff.contact_time == pytest.approx(fe_contact_time, rel=5e-3)
    assert soft.contact_time > 1.005 * stiff.contact_time
    assert 4.0 < soft.dt_crit / stiff.dt_crit < 8.0
    data["boundary"][0]["end_offset"] = "deformed"
    deformed = contact_time(data, 64.0)
    assert deformed.contact_time == pytest.approx(fe_contact_time, rel=2.5e-2)


def test_stiff_wall_example_balances():
    """examples/plane_strain_impact_stiff_wall.toml (factor 16, safety 0.25) as shipped: the
    block rebounds and the balance closes within 0.5 % (measured 0.105 %; at safety 0.5 the same
    wall misses by 1.15 %: the penalty contact of one element then lasts ~3 steps)."""
    from impactdem.config import load_scene
    from impactdem.engine import Simulation

    sim = Simulation(load_scene(EXAMPLES / "plane_strain_impact_stiff_wall.toml"))
    summary = sim.run()
    a = sim.arrays
    assert (a["mass"] * a["v"][:, 1]).sum() > 0
    assert abs(summary["energy_balance_error"]) < 5e-3
