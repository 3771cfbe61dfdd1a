"""Bodies with their own material, link law, failure and resolution (engine/bodies.py).

The physics check is the 1D plate impact with an impedance mismatch (rollers on the sides keep
the plates in uniaxial strain): a flyer of impedance Z_f = rho_f c A_f onto a target of Z_t with
the same wave speed c and thickness h separates after 2h/c with the target at 2 v_i and the
flyer at 2 v_i - v0, where v_i = Z_f v0 / (Z_f + Z_t) is the interface speed (wave superposition;
with equal c and h the masses are in the impedance ratio).
"""

from __future__ import annotations

import numpy as np
import pytest

from impactdem.analysis.impedance import body_momenta, mismatch_plates, superposition
from impactdem.analysis.spall import plates
from impactdem.config.loader import scene_from_dict
from impactdem.engine.simulation import Simulation
from impactdem.errors import SceneError
from impactdem.plugins import get_plugins

REG = get_plugins().registry
SPEED = 10.0  # [m/s]


def _plates(law="elastic", impedance=1.0, target_refine=1, end=4e-6):
    return mismatch_plates(law, impedance, target_refine, speed=SPEED, end=end, frames=10)


def _run(d):
    sim = Simulation(scene_from_dict(d, REG))
    p0 = body_momenta(sim)["momentum"]
    summary = sim.run()
    after = body_momenta(sim)
    return sim, summary, p0, after


@pytest.mark.parametrize("law", ["elastic", "mls-stress"])
def test_bodies_with_their_own_copy_of_the_scene_models_run_as_one_scene(law):
    """A part that sets its own material equal to the scene's takes the per-body path (two
    groups of models, views of the global arrays) and must give the one-scene result: the
    same forces in the same order, so the same positions (to round-off)."""
    plain = _plates(law)
    own = _plates(law)
    own["body"]["parts"][1]["material"] = {"density": 8000.0}
    sim_a, sum_a, _, _ = _run(plain)
    sim_b, sum_b, _, _ = _run(own)
    assert not sim_a.groups and len(sim_b.groups) == 2
    assert sum_a["steps"] == sum_b["steps"]
    R = sim_a.lattice.section_radius
    assert np.abs(sim_a.arrays["x"] - sim_b.arrays["x"]).max() <= 1e-12 * R


def test_a_wall_sees_the_bodies_strain_operators_as_one():
    """A block on a rigid wall (end offset carried by the recovered F, which needs the strain
    operator) beside a second body: with the bodies' own copy of the scene's models (two
    groups, one operator each, joined for the wall) the run is the one-scene run."""
    d = {"name": "wall", "body": {"shape": "bodies", "parts": [
            {"name": "block", "shape": "rectangle", "width": 2e-3, "height": 4e-3,
             "velocity": [0.0, -20.0]},
            {"name": "other", "shape": "rectangle", "width": 1e-3, "height": 1e-3,
             "x0": 4e-3, "y0": 1e-3}]},
         "lattice": {"elements_across": 6}, "link_law": {"model": "mls-stress"},
         "material": {"model": "elastic", "density": 8000.0, "youngs_modulus": 200e9,
                      "poisson_ratio": 0.3},
         "boundary": [{"model": "rigid-wall", "axis": "y", "position": -1e-5}],
         "time": {"end": 1.5e-6}, "output": {"frames": 5}}
    own = {**d, "body": {"shape": "bodies", "parts": [dict(p) for p in d["body"]["parts"]]}}
    own["body"]["parts"][1]["material"] = {"density": 8000.0}
    sims = [Simulation(scene_from_dict(x, REG)) for x in (d, own)]
    assert "deformed" in sims[1].derived["boundary.0 (rigid-wall): end offset"]
    for s in sims:
        s.run()
    R = sims[0].lattice.section_radius
    assert np.abs(sims[0].arrays["x"] - sims[1].arrays["x"]).max() <= 1e-12 * R
    assert sims[0].arrays["x"][:, 1].min() < 0.5 * R  # it did hit the wall


@pytest.mark.parametrize("refine", [1, 2])
def test_impedance_mismatch_splits_the_momentum_as_wave_superposition(refine):
    """Target 4x denser and stiffer than the flyer (same c), optionally at half the flyer's R.
    Momentum is conserved to round-off, the energy balance closes, and the target leaves at
    the 1D speed 2 v_i within 3 % (measured -1.2 % at one R and -0.4 % with the finer target,
    6 elements across: lattice dispersion and the contact spring's compliance smear the pulse;
    docs/validation.md §9.10)."""
    sim, summary, p0, after = _run(_plates("elastic", impedance=4.0, target_refine=refine))
    assert abs(after["momentum"] - p0) <= 1e-10 * abs(p0)
    assert abs(summary["energy_balance_error"]) < 1e-3
    # Z_t / Z_f = the mass ratio (same c, same thickness)
    theory = superposition(after["target_mass"] / after["flyer_mass"], SPEED)
    assert after["target_velocity"] == pytest.approx(theory["target_velocity"], rel=0.03)
    assert after["flyer_velocity"] > 0.0  # the lighter flyer rebounds
    if refine != 1:
        assert sim.lattice.element_radius is not None
        assert np.unique(sim.lattice.radii()).size == 2


def test_bodies_with_different_link_laws_and_outputs_per_body():
    """A stress-based target (mls-stress, with its J2-free elastic stress update) and a
    link-force flyer (elastic links): the stress output exists on the target and is NaN on
    the flyer; the run conserves momentum and closes its balance."""
    d = _plates("elastic", impedance=4.0)
    d["body"]["parts"][0]["link_law"] = {"model": "mls-stress"}
    sim, summary, p0, after = _run(d)
    lat = sim.lattice
    assert abs(after["momentum"] - p0) <= 1e-10 * abs(p0)
    assert abs(summary["energy_balance_error"]) < 1e-3
    stress = sim.output_field("stress")
    assert np.isfinite(stress[lat.body == 0]).all()
    assert np.isnan(stress[lat.body == 1]).all()
    assert np.abs(stress[lat.body == 0]).max() > 0.0
    theory = superposition(after["target_mass"] / after["flyer_mass"], SPEED)
    assert after["target_velocity"] == pytest.approx(theory["target_velocity"], rel=0.05)


def test_failure_in_one_body_only():
    """The spall plates with the failure criterion on the target alone: the flyer never
    breaks, and the target breaks exactly as in the scene where both can (the flyer does not
    break there either at this speed, so the runs must agree link for link)."""
    both = plates(across=12, law="elastic")
    mine = plates(across=12, law="elastic")
    mine["body"]["parts"][0]["failure"] = mine.pop("failure")
    sims = [Simulation(scene_from_dict(d, REG)) for d in (both, mine)]
    for s in sims:
        s.run()
    owner = sims[0].lattice.body[sims[0].lattice.links[:, 0]]
    broken = [s.arrays["intact"] == 0 for s in sims]
    assert broken[0][owner == 0].sum() > 10  # it spalls
    assert not broken[1][owner == 1].any()
    np.testing.assert_array_equal(broken[0], broken[1])


def test_restart_of_a_scene_with_body_groups_is_exact(tmp_path):
    from impactdem.io import checkpoint

    d = _plates("mls-stress", impedance=4.0, target_refine=2, end=1.0e-6)
    d["output"] = {"frames": 4, "path": str(tmp_path / "run.nc")}
    straight = Simulation(scene_from_dict(d, REG))
    straight.run()
    first = Simulation(scene_from_dict(d, REG))
    saved = {}

    def keep(sim, frame, driver):
        if frame == 2:
            checkpoint.save(sim, tmp_path / "run.nc", frame, driver)
            saved["done"] = True
    first.run(checkpoint=keep, stop_after_frame=2)
    assert saved
    again = Simulation(scene_from_dict(d, REG))
    again.run(resume=checkpoint.load(again, tmp_path / "run.nc"))
    np.testing.assert_array_equal(again.arrays["x"], straight.arrays["x"])


@pytest.mark.parametrize("section, table, key", [
    ("material", {"youngs_modulus": -1.0}, "body.parts.0.material.youngs_modulus"),
    ("material", {"model": "rubber"}, "body.parts.0.material.model"),
    ("link_law", {"model": "elastic", "bogus": 1}, "body.parts.0.link_law.bogus"),
    ("lattice", {"section_radius": 0.0}, "body.parts.0.lattice.section_radius"),
    ("failure", 3, "body.parts.0.failure"),
])
def test_bad_body_tables_name_the_key(section, table, key):
    d = _plates()
    d["body"]["parts"][0][section] = table
    with pytest.raises(SceneError) as err:
        Simulation(scene_from_dict(d, REG))
    assert key in str(err.value)


def test_bodies_at_their_own_resolution_must_not_overlap():
    """Bodies touch when centres come within R_i + R_j: a flyer 1.001 R above a target at
    R/2 overlaps (the contact range there is 1.5 R)."""
    d = _plates(target_refine=2)
    target, flyer = d["body"]["parts"]
    flyer["y0"] = target["height"] + 1.001 * d["lattice"]["section_radius"]
    with pytest.raises(SceneError, match="overlap"):
        Simulation(scene_from_dict(d, REG))
