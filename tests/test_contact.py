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


def crush_one_element(law: str, space: str = "plane-strain", strain: float = 0.01):
    """A block of ``tension``'s bar (10 elements across, with contact) compressed affinely and
    isotropically in its plane by ``strain``, at rest; then an interior element crushes (all its
    links break in compression, as ``max-stress`` breaks them) and the engine's topology event
    runs. Returns (sim, energies (and forces "f") before, energies after, the crushed element's
    pairs in the contact list)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from test_failure import tension

    data = tension(law, space, across=10)
    data["contact"] = {"model": "coulomb"}
    data["boundary"] = []
    sim = scenes.make(data)
    a, lat = sim.arrays, sim.lattice
    centre = a["X"].mean(axis=0)
    a["x"][:] = centre + (1.0 - strain) * (a["X"] - centre)
    sim._rebuild_contacts()
    f = sim.compute_forces().copy()
    before = dict(sim.energies(), f=f)
    k = int(np.argmin(np.linalg.norm(a["X"] - centre, axis=1)))
    mine = np.flatnonzero((a["links"] == k).any(axis=1))
    assert mine.size == 6 and lat.n_elements > 100
    a["intact"][mine] = 0
    a["break_mode"][mine] = 2
    a["break_time"][mine] = sim.time
    sim._links_broken()
    after = sim.energies()
    keys = {tuple(sorted(p)) for p in a["links"][mine].tolist()}
    pairs = np.array([p for p, q in enumerate(a["pairs"].tolist()) if tuple(sorted(q)) in keys])
    assert pairs.size == 6
    return sim, before, after, pairs


@pytest.mark.parametrize("space", ["plane-strain", "axisymmetric"])
def test_an_element_that_crushes_leaves_its_pairs_touching_not_overlapped(space):
    """mls-stress: the load goes through the element stress, the links resist only non-affine
    motion and carry nothing in an affine compression. When an element crushes, its six pairs
    must enter contact touching (range = distance at the break, to round-off), not overlapped by
    the 1 % compression: no contact energy and no contact force appear at the event, the
    released energy (the strain energy the crushed element and its stencil lose) is positive
    fracture, and the total is unchanged. With the range 2R the six contacts started at an
    overlap of 2R x 1 % and stored more energy than the crush released: negative fracture
    (docs/validation.md §11.12)."""
    sim, before, after, pairs = crush_one_element("mls-stress", space)
    a = sim.arrays
    i, j = a["pairs"][pairs].T
    d = np.linalg.norm(a["x"][j] - a["x"][i], axis=1)
    assert np.allclose(a["pair_range"][pairs], d, rtol=1e-12, atol=0.0)
    assert after["contact_potential"] == before["contact_potential"] == 0.0
    assert after["fracture"] > 0.0
    assert abs(after["total"] - before["total"]) <= 1e-12 * before["elastic"]


def test_an_elastic_link_broken_in_compression_hands_its_force_to_the_contact():
    """Elastic links (the paper's springs): the contact's normal spring is the link's normal
    spring, so a pair whose link breaks in compression keeps the range 2R and its contact
    pushes with the link's force: in an isotropic compression (no shear in the links) the forces
    on every element are the same before and after the crush (relative 1e-9 of the largest
    link force), and so is the energy: the fracture booked is zero to round-off of the strain
    energy. A force jump at the event is what the step then integrates with a loss of
    dt^2 |f|^2 / (8 m) per element."""
    sim, before, after, pairs = crush_one_element("elastic")
    a = sim.arrays
    scale = np.abs(a["link_f"]).max()
    assert np.abs(a["f"] - before["f"]).max() < 1e-9 * scale
    assert np.allclose(a["pair_range"][pairs], 2.0 * sim.lattice.section_radius, rtol=1e-12)
    assert abs(after["fracture"]) < 1e-9 * before["elastic"]
    assert after["contact_potential"] > 0.0


@pytest.mark.parametrize("normal", ["linear", "hertz"])
def test_ring_contact_force_is_the_gradient_of_its_energy(normal):
    """Axisymmetry: two rings in contact (frictionless, undamped) act over the circumference
    pi (r_i + r_j), so their contact energy grows with the radii at a fixed overlap; the force
    must be its exact gradient, including the pull -E / (r_i + r_j) of each ring towards the
    axis. Checked against central differences of the kernel's energy in all four coordinates
    (relative 1e-6 of the normal force; the missing term is 2.5e-3 of it here). Without it, a
    crushed zone whose rings moved out at a fixed overlap gained energy no force paid for."""
    from impactdem.engine.schedule import link_schedule
    from impactdem.models.contact.kernels import spring_dashpot_coulomb

    R = 1e-3
    x0 = np.array([[2.0e-3, 0.0], [2.0e-3 + 1.2 * R, 1.5 * R]])
    x0[1] = x0[0] + (x0[1] - x0[0]) * (1.98 * R / np.linalg.norm(x0[1] - x0[0]))  # 1 % overlap
    kappa = np.array([3e8, 5e8])
    params = np.array([1.0, 2 * R, 0.0, 0.0, 0.8, 1.0, 1.0 if normal == "hertz" else 0.0])

    def energy_and_force(x):
        f = np.zeros_like(x)
        pairs = np.array([[0, 1]])
        e = spring_dashpot_coulomb(x, np.zeros_like(x), f, np.ones(2), pairs,
                                   np.array([2 * R]), np.zeros((1, 3)), kappa, np.zeros(9),
                                   params, 0.0, link_schedule(pairs))
        return e, f

    e0, f = energy_and_force(x0.copy())
    assert e0 > 0.0
    h = 1e-9 * R
    grad = np.zeros_like(x0)
    for k in range(2):
        for c in range(2):
            xp, xm = x0.copy(), x0.copy()
            xp[k, c] += h
            xm[k, c] -= h
            grad[k, c] = (energy_and_force(xp)[0] - energy_and_force(xm)[0]) / (2 * h)
    assert np.abs(f + grad).max() < 1e-6 * np.abs(f).max()
