"""The verification scenes of the failure/contact issue run as shipped (examples/*.toml) and
close their energy balance within 1 % (fracture, friction and contact buckets included)."""

from pathlib import Path

import numpy as np
import pytest

from impactdem.config import load_scene
from impactdem.engine import Simulation

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("name", ["tension_failure", "tension_affine_grips", "two_body_contact",
                                  "friction_block"])
def test_example_runs_and_balances(name):
    sim = Simulation(load_scene(EXAMPLES / f"{name}.toml"))
    a = sim.arrays
    p0 = (a["mass"][:, None] * a["v"]).sum(0)
    summary = sim.run()
    assert abs(summary["energy_balance_error"]) < 0.01
    if name.startswith("tension"):
        assert summary["energy"]["fracture"] > 0 and (a["intact"] == 0).any()
    if name == "two_body_contact":
        p1 = (a["mass"][:, None] * a["v"]).sum(0)
        assert np.abs(p1 - p0).max() < 1e-12 * a["mass"].sum() * 5.0
        lower = sim.lattice.body == 0
        assert (a["mass"][lower] * a["v"][lower, 1]).sum() < 0  # it bounced back
    if name == "friction_block":
        assert summary["energy"]["friction"] > 0
        assert abs((a["mass"] * a["v"][:, 0]).sum() / a["mass"].sum()) < 0.02
