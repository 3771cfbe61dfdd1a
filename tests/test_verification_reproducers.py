"""Reproducers of engine problems found by the issue-7 verification scenes, kept as regression
tests once fixed (docs/validation.md §10.2): a link broken in tension while shorter than 2R entered
the contact list overlapping, and its contact potential appeared without work. Fixed twice over:
the event books the energy with the old topology *and* the old pair list, and a link shorter than
its rest length is not opened by tension."""

from pathlib import Path

import numpy as np
import pytest

from impactdem.config import load_scene
from impactdem.engine import Simulation

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def tension_run(*overrides):
    scene = load_scene(EXAMPLES / "tension_failure.toml", list(overrides))
    sim = Simulation(scene)
    return sim, sim.run()


def test_tension_with_mls_stress_and_contact_balances():
    """examples/tension_failure.toml with link_law mls-stress and contact coulomb. Controls
    (both pass, below): mls-stress without contact, and elastic links with contact."""
    _, summary = tension_run("link_law.model=mls-stress", "contact.model=coulomb")
    assert abs(summary["energy_balance_error"]) < 0.01


@pytest.mark.parametrize("overrides", [("link_law.model=mls-stress",),
                                       ("contact.model=coulomb",)])
def test_tension_controls_balance(overrides):
    sim, summary = tension_run(*overrides)
    assert (sim.arrays["intact"] == 0).any()
    assert abs(summary["energy_balance_error"]) < 0.01
    assert np.isfinite(summary["energy_balance_error"])
