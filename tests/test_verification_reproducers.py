"""Minimal reproducers of engine/model problems found by the issue-7 verification scenes
(strict xfail: they pass once fixed; docs/validation.md §8.2)."""

from pathlib import Path

import numpy as np
import pytest

from impactdem.config import load_scene
from impactdem.engine import Simulation
from impactdem.errors import HealthError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def tension_run(*overrides):
    scene = load_scene(EXAMPLES / "tension_failure.toml", list(overrides))
    sim = Simulation(scene)
    return sim, sim.run()


@pytest.mark.xfail(strict=True, raises=HealthError,
                   reason="mls-stress + failure + contact: at t = 18.118 us a link between two "
                   "stressed (not free) elements breaks in tension (mode 1: the element stresses "
                   "read n.sigma.n > sigma_t) while the pair is 0.28 % closer than 2R "
                   "(d = 0.9972 x 2R); it enters the contact list overlapping and its penalty "
                   "potential, 0.0957 J, appears in that one step without work (the total jumps "
                   "by the same 0.0957 J); repeats at 18.221 and 18.289 us; the run stops at "
                   "+52 %")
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
