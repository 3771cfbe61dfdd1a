"""Contact between bodies: penalty spring-dashpot with Coulomb friction (docs/theory.md §10)."""

import copy
import math

import numpy as np
import pytest

from impactdem.analysis import scenes
from impactdem.errors import SceneError
from impactdem.interfaces import ENERGY_BUCKETS
from impactdem.models.contact.coulomb import damping_ratio, restitution_of
from impactdem.models.links.elastic import half_link_stiffness

E, RHO, NU = 200e9, 8000.0, 0.25
R = 0.5e-3  # m


def two_particles(restitution: float = 1.0, speed: float = 2.0, gap: float = 0.2):
    """Two single-element plane-strain bodies approaching head-on along y at +-speed [m/s]."""
    cell = {"shape": "rectangle", "width": math.sqrt(3.0) * R, "height": 2 * R}
    parts = [dict(cell, name="a", y0=0.0, velocity=[0.0, speed]),
             dict(cell, name="b", y0=2 * R + gap * R, velocity=[0.0, -speed])]
    return {"name": "pair", "body": {"shape": "bodies", "parts": parts},
            "lattice": {"section_radius": R},
            "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                         "poisson_ratio": NU},
            "link_law": {"model": "elastic"},
            "contact": {"model": "coulomb", "restitution": restitution,
                        "steps_per_contact": 30},
            "time": {"end": 1e-6}}


def collide(restitution: float):
    """Run the pair through its collision; return (sim, contact time [s], v_b after, steps)."""
    sim = scenes.make(two_particles(restitution))
    a = sim.arrays
    assert a["x"].shape[0] == 2
    sim.compute_forces()
    dt = 0.5 * sim.dt_crit  # the default time-step law (safety factor 0.5)
    touching, t_in, t_out = False, None, None
    for _ in range(200000):
        sim.advance(1, dt)
        d = np.linalg.norm(a["x"][1] - a["x"][0])
        if d < 2 * R and not touching:
            touching, t_in = True, sim.time
        if touching and d >= 2 * R:
            t_out = sim.time
            break
    assert t_out is not None, "the particles never separated"
    return sim, t_out - t_in


def test_two_particles_bounce_like_the_penalty_spring():
    """e = 1: momentum is conserved to round-off, the kinetic energy comes back to 0.5 %, and
    the contact lasts pi sqrt(m_eff / k) with k the series link stiffness (tolerance 5 %: the
    entry and exit are resolved to one step, 1/30 of the contact)."""
    sim, t_c = collide(1.0)
    a = sim.arrays
    m = a["mass"]
    p = (m[:, None] * a["v"]).sum(0)
    assert np.all(np.abs(p) < 1e-12 * m.sum() * 2.0)
    ke = 0.5 * float((m[:, None] * a["v"] ** 2).sum())
    assert ke == pytest.approx(0.5 * 2 * m[0] * 4.0, rel=5e-3)
    kappa = half_link_stiffness(E, NU, 2 * math.sqrt(3) * R * R, R)
    k = 0.5 * kappa * 1.0  # series of two equal halves, unit thickness
    expected = math.pi * math.sqrt(0.5 * m[0] / k)
    assert t_c == pytest.approx(expected, rel=5e-2)
    assert abs(sim.energies()["total"] - 0.5 * 2 * m[0] * 4.0) < 5e-3 * ke


@pytest.mark.parametrize("e", [0.9, 0.5, 0.2])
def test_restitution_is_what_was_asked(e):
    """The damping ratio zeta(e) of the never-attractive spring-dashpot gives rebound speed /
    impact speed = e within 2 % (the issue's band) at 30 steps per contact.
    Dissipation is booked: the balance closes to 0.5 %."""
    sim, _ = collide(e)
    v = sim.arrays["v"][:, 1]
    measured = (v[1] - v[0]) / (2 * 2.0)
    assert measured == pytest.approx(e, rel=0.02)
    m = sim.arrays["mass"]
    ke0 = 0.5 * 2 * m[0] * 4.0
    assert abs(sim.energies()["total"] - ke0) < 5e-3 * ke0
    assert sim.energies()["dissipated"] > 0.5 * (1 - e * e) * ke0


def test_damping_ratio_inverts_the_clipped_dashpot():
    """restitution_of(zeta) against a direct integration of m x'' = -k x - c x' (force >= 0)."""
    assert damping_ratio(1.0) == 0.0
    for e in (0.8, 0.4, 0.15):
        z = damping_ratio(e)
        assert restitution_of(z) == pytest.approx(e, rel=1e-10)
        w, dt = 1.0, 1e-5
        x, v = 0.0, 1.0
        while True:  # semi-implicit Euler of the unit oscillator until the force vanishes
            force = -(w * w * x + 2 * z * w * v)
            if x > 0 and force > 0:
                break
            v += dt * force
            x += dt * v
        assert -v == pytest.approx(e, rel=1e-3)


def test_overlapping_bodies_and_bad_contact_values_are_refused():
    data = two_particles()
    data["body"]["parts"][1]["y0"] = 1.5 * R
    with pytest.raises(SceneError, match="overlap at t = 0"):
        scenes.make(data)
    for key, value in (("friction", -0.1), ("restitution", 0.0), ("restitution", 0.1),
                       ("restitution", 1.5),
                       ("skin", 0.0)):
        data = two_particles()
        data["contact"][key] = value
        with pytest.raises(SceneError, match=f"contact.{key}"):
            scenes.make(data)


def test_neighbour_range_spares_lattice_neighbours_of_one_body_only():
    """Two blocks, the lower one squeezed to 45 % of its height (its column neighbours two links
    apart, 4R in the reference, now 1.8R apart), the upper block brought down onto it. With
    neighbour_range 0.5 the squeezed block's own never-linked neighbours are flagged and feel no
    contact until R (here: none), while the pairs between the blocks keep the full range 2R;
    with the default 1 every unlinked pair at 2R pushes."""
    import tomllib
    from pathlib import Path

    scene = tomllib.loads((Path(__file__).resolve().parents[1] / "examples" /
                           "two_body_contact.toml").read_text())

    def contact_energy(neighbour_range):
        data = copy.deepcopy(scene)
        data["contact"]["neighbour_range"] = neighbour_range
        sim = scenes.make(data)
        a, lat = sim.arrays, sim.lattice
        lower = lat.body == 0
        a["x"][lower, 1] = 0.45 * a["X"][lower, 1]  # column neighbours 4R -> 1.8R apart
        gap = a["x"][~lower, 1].min() - a["x"][lower, 1].max()
        a["x"][~lower, 1] -= gap - 1.9 * lat.section_radius  # centres 1.9 R apart
        sim._rebuild_contacts()
        pairs = a["pairs"]
        near = a["pair_range"] < 2.0 * lat.section_radius * (1 - 1e-9)
        same = lat.body[pairs[:, 0]] == lat.body[pairs[:, 1]]
        sim.compute_forces()
        return near, same, float(a["energy"][ENERGY_BUCKETS.index("contact_potential")])

    near, same, e_half = contact_energy(0.5)
    assert near.any() and not near[~same].any() and near[same].all()
    near1, _, e_full = contact_energy(1.0)
    assert not near1.any()
    assert e_half > 0.0  # the blocks still push on each other
    assert e_full > 10 * e_half  # and the squeezed block's own neighbours pushed at 2R


def test_a_broken_link_on_a_perturbed_lattice_does_not_start_in_contact():
    """On a 10 % perturbed lattice link rest lengths differ from 2R; a pair across a broken
    link gets its rest length as contact range, so breaking a link does not put two elements
    into contact already overlapping. Measured: fracture +0.21 J of 0.35 J of boundary work and
    28 of 333 links broken; with the plain 2R range every link broke and fracture was -3 kJ."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from test_failure import tension

    data = tension("elastic")
    data["lattice"].update(perturbation=0.1, seed=1)
    data["contact"] = {"model": "coulomb"}
    sim = scenes.make(data)
    summary = sim.run()
    e = summary["energy"]
    assert 0.0 < e["fracture"] < e["boundary_work"]
    assert 0 < (sim.arrays["intact"] == 0).sum() < 0.5 * sim.arrays["intact"].size
    assert abs(summary["energy_balance_error"]) < 0.01
