"""Contact and friction in 3D (docs/theory.md §11.8): the 3D `coulomb` kernel, friction on
`rigid-wall-3d`, `gravity-3d`.

The two-element impacts drive the compiled 3D kernel with the engine's own step (velocity
Verlet: half kick, drift, forces, half kick; engine/codegen.py): the `bodies` shape is 2D only
(models/assembly.py), so a scene cannot hold two separate 3D bodies yet. The sliding block and
the contact scene run through the engine.
"""

import math

import numpy as np
import pytest

from impactdem.analysis import scenes
from impactdem.engine.schedule import link_schedule
from impactdem.models.contact.coulomb import (
    damping_ratio,
    fcc_half_link_stiffness,
)
from impactdem.models.contact.kernels import spring_dashpot_coulomb3
from impactdem.models.links.elastic import mindlin_ratio
from impactdem.models.links.paper3d import normal_stiffness

E, NU, RHO = 200e9, 0.2, 8000.0
R = 0.5e-3  # m
MASS = RHO * 4.0 * math.sqrt(2.0) * R ** 3  # one FCC cell [kg]


def pair_impact(v_rel, normal, mu=0.0, e=1.0, steps_per_contact=30, hertz=False):
    """Two equal elements, j starting two contact durations short of touching along ``normal``
    from i, relative
    velocity v_rel [m/s] of j against i (each gets half, opposite). Returns (v before, v after
    (2, 3) [m/s], energy buckets, largest contact potential [J], normal and tangential
    impulse on j [N s], each step's force split along the current normal (d/|d| at the force
    time): J_n = sum f.n dt (scalar), J_t the vector sum of the tangential parts)."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    mass = np.full(2, MASS)
    kappa = np.full(2, fcc_half_link_stiffness(E, NU, R))
    omega_c = math.sqrt(0.5 * kappa[0] / (0.5 * MASS))
    gap = 2.0 * math.pi / omega_c * abs(float(np.dot(v_rel, n)))
    x = np.array([np.zeros(3), (2 * R + gap) * n])
    v = np.array([-0.5 * np.asarray(v_rel, float), 0.5 * np.asarray(v_rel, float)])
    v0 = v.copy()
    dt = math.pi / (steps_per_contact * omega_c)
    params = np.array([0.0, 2 * R, damping_ratio(e), mu, mindlin_ratio(NU), 1.0,
                       1.0 if hertz else 0.0])
    pairs = np.array([[0, 1]], dtype=np.int64)
    rng = np.array([2 * R])
    hist = np.zeros((1, 3))
    energy = np.zeros(9)
    f = np.zeros((2, 3))
    jn = 0.0
    jt = np.zeros(3)
    pmax = 0.0
    touched = False
    for _ in range(20 * steps_per_contact):
        v += 0.5 * dt * f / mass[:, None]
        x += dt * v
        f[:] = 0.0
        ep = spring_dashpot_coulomb3(x, v, f, mass, pairs, rng, hist, kappa, energy, params,
                                     dt, link_schedule(pairs))
        v += 0.5 * dt * f / mass[:, None]
        d = np.linalg.norm(x[1] - x[0])
        nc = (x[1] - x[0]) / d
        jn += float(f[1] @ nc) * dt
        jt += (f[1] - (f[1] @ nc) * nc) * dt
        pmax = max(pmax, ep)
        touched |= d < 2 * R
        if touched and d > 2 * R and ep == 0.0:
            break
    assert touched and ep == 0.0, "the pair never touched or never separated"
    return v0, v, energy, pmax, jn, jt


def kinetic(v):
    return 0.5 * MASS * float((v ** 2).sum())


def test_3d_pair_stiffness_is_the_fcc_link():
    """Two FCC half-links in series are the lattice's link k_n(L = 2R) of paper-3d (§11.2)."""
    k = fcc_half_link_stiffness(E, NU, R)
    assert 0.5 * k == pytest.approx(normal_stiffness(E, NU, 2 * R), rel=1e-14)


@pytest.mark.parametrize("e", [1.0, 0.8, 0.5, 0.2])
def test_central_impact_restitution_and_momentum(e):
    """Head-on along a general direction (1, 2, 2)/3: rebound / impact speed = e within 2 %
    at 200 steps per contact (the error is the contact's end resolved to a step: it alternates
    in sign and halves with the step, measured at e = 0.2: -7.5 %, +3.9 %, -1.9 % at 30, 60,
    120 steps per contact);
    momentum conserved to round-off (1e-12 of |p| scale: the pair forces are equal and
    opposite); the kinetic energy lost is the damping booked in energy[5] within 0.5 % of the
    initial kinetic energy (trapezoidal work of the dashpot)."""
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    v0, v, energy, pmax, _, jt = pair_impact(-3.0 * n, n, e=e, steps_per_contact=200)
    rel0 = (v0[1] - v0[0]) @ n
    rel1 = (v[1] - v[0]) @ n
    assert -rel1 / rel0 == pytest.approx(e, rel=0.02)
    p0, p1 = MASS * v0.sum(0), MASS * v.sum(0)
    assert np.all(np.abs(p1 - p0) < 1e-12 * MASS * 3.0)
    assert pmax > 0.0
    lost = kinetic(v0) - kinetic(v)
    assert abs(lost - energy[5]) < 5e-3 * kinetic(v0)
    assert energy[7] == 0.0 and np.linalg.norm(jt) < 1e-12 * MASS


def test_oblique_sliding_impact_tangential_impulse_is_mu_times_normal():
    """Oblique impact, tangential speed 5x the normal one and mu = 0.3: the contact slides
    throughout, so |J_t| = mu J_n (within 0.5 %; measured 1e-4: the tangential spring loads
    to the cap in the first step), J_t against j's initial tangential motion (3 components;
    cosine within 1e-3: the tangent plane turns by ~0.01 rad while they slide), and the
    balance KE0 = KE + damping + friction closes to 0.5 % of KE0; momentum to round-off."""
    n = np.array([2.0, -1.0, 2.0]) / 3.0
    t = np.cross(n, [0.0, 0.0, 1.0])
    t /= np.linalg.norm(t)
    v_rel = -2.0 * n + 10.0 * t
    v0, v, energy, _, jn, jt = pair_impact(v_rel, n, mu=0.3, e=0.7)
    assert np.linalg.norm(jt) == pytest.approx(0.3 * jn, rel=5e-3)
    assert float(jt @ t) / np.linalg.norm(jt) == pytest.approx(-1.0, abs=1e-3)
    assert np.all(np.abs(MASS * (v.sum(0) - v0.sum(0))) < 1e-12 * MASS * 10.0)
    assert energy[7] > 0.0
    assert kinetic(v0) - kinetic(v) == pytest.approx(energy[5] + energy[7],
                                                     abs=5e-3 * kinetic(v0))


@pytest.mark.parametrize("ratio", [0.02, 0.1, 0.3])
def test_oblique_impact_tangential_impulse_never_exceeds_mu_normal(ratio):
    """Slow tangential motion (ratio x the normal speed, mu = 0.5): the contact sticks for part
    of the impact, |J_t| <= mu |J_n| (to 1e-9: the cap holds at every step), and strictly
    below it when the contact sticks (ratio 0.02: less than 0.9 mu J_n)."""
    n = np.array([0.0, 0.6, 0.8])
    t = np.array([1.0, 0.0, 0.0])
    _, _, _, _, jn, jt = pair_impact(-2.0 * n + 2.0 * ratio * t, n, mu=0.5, e=0.9)
    assert np.linalg.norm(jt) <= 0.5 * jn * (1 + 1e-9)
    if ratio == 0.02:
        assert np.linalg.norm(jt) < 0.9 * 0.5 * jn


def test_hertz_impact_is_elastic_and_its_potential_is_booked():
    """normal = "hertz" at e = 1: rebound / impact speed 1 within 1 % (200 steps per linear
    contact time: the Hertz contact is shorter at this speed), the potential (2/5 f delta)
    is reported during the contact, and the kinetic energy comes back to 0.2 %."""
    n = np.array([0.0, 0.0, 1.0])
    v0, v, energy, pmax, _, _ = pair_impact(-3.0 * n, n, steps_per_contact=200, hertz=True)
    assert -((v[1] - v[0]) @ n) / ((v0[1] - v0[0]) @ n) == pytest.approx(1.0, rel=0.01)
    assert pmax > 0.1 * kinetic(v0)
    assert kinetic(v) == pytest.approx(kinetic(v0), rel=2e-3)
    assert energy[5] == 0.0


def _rotation(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


@pytest.mark.parametrize("which", ["in the n-xi plane", "about xi"])
def test_tangential_spring_follows_a_rigid_rotation_of_the_pair(which):
    """A pair in contact with a loaded tangential spring xi (below the cap), turned rigidly by
    0.3 rad (positions only, no step: dt = 0 adds no slip): the spring is projected onto the
    new tangent plane and keeps its length, so the contact force turns with the pair,
    f' = Q f to 1e-12 relative, for rotations in the plane of n and xi and about xi (a twist
    about n itself is not seen: a point-mass law has no spin; docs/theory.md §11.8)."""
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    xi = np.cross(n, [1.0, 0.0, 0.0])
    xi *= 1e-3 * R / np.linalg.norm(xi)
    axis = np.cross(n, xi) if which == "in the n-xi plane" else xi
    Q = _rotation(axis, 0.3)
    kappa = np.full(2, fcc_half_link_stiffness(E, NU, R))
    params = np.array([0.0, 2 * R, 0.0, 0.5, mindlin_ratio(NU), 1.0, 0.0])
    pairs = np.array([[0, 1]], dtype=np.int64)
    forces = []
    for rot in (np.eye(3), Q):
        x = np.array([np.zeros(3), 1.99 * R * (rot @ n)])
        f = np.zeros((2, 3))
        hist = xi[None, :].copy()  # stored in the old tangent plane in both cases
        spring_dashpot_coulomb3(x, np.zeros((2, 3)), f, np.full(2, MASS), pairs,
                                np.array([2 * R]), hist, kappa, np.zeros(9), params, 0.0,
                                link_schedule(pairs))
        ft = f[1] - (f[1] @ (rot @ n)) * (rot @ n)
        fn = f[1] @ (rot @ n)
        assert np.linalg.norm(ft) < 0.5 * fn  # below the cap: the spring is elastic
        forces.append(f[1].copy())
    assert np.allclose(forces[1], Q @ forces[0], rtol=0, atol=1e-12 * np.linalg.norm(forces[0]))


def slide_block(mu=0.3, g=2e5, speed=2.0, samples=300):
    """A 2 x 2 x 1 mm elastic FCC box (paper-3d links) resting on rigid-wall-3d (z = 0) with
    friction mu under gravity-3d g [m/s^2] (artificial, so that it stops within ~10 us),
    sliding at ``speed`` along (0.6, 0.8, 0). Returns (sim, t [s], centre-of-mass velocity
    (k, 3) [m/s])."""
    w = 2e-3
    scene = {"name": "slide3", "body": {"shape": "box", "lx": w, "ly": w, "lz": w / 2,
                                        "velocity": [0.6 * speed, 0.8 * speed, 0.0]},
             "lattice": {"model": "fcc", "elements_across": 4},
             "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                          "poisson_ratio": NU},
             "link_law": {"model": "paper-3d"},
             "boundary": [{"model": "rigid-wall-3d", "axis": "z", "position": 0.0,
                           "friction": mu, "end_offset": "reference"}],
             "body_force": [{"model": "gravity-3d", "acceleration": [0.0, 0.0, -g]}],
             "time": {"end": 40e-6}, "health": {"inversion": "off"}}
    sim = scenes.make(scene)
    a, m = sim.arrays, sim.arrays["mass"]
    sim.compute_forces()
    dt = 0.5 * sim.dt_crit
    k = int(1e-7 / dt) + 1
    t, vc = [], []
    for _ in range(samples):
        sim.advance(k, dt)
        t.append(sim.time)
        vc.append((m[:, None] * a["v"]).sum(0) / m.sum())
    return sim, np.array(t), np.array(vc)


def test_sliding_block_on_a_3d_wall_decelerates_at_mu_g():
    """Deceleration mu g within 1 % (linear fit of the centre-of-mass speed while sliding,
    after 0.5 us of settling); the motion keeps its direction (0.6, 0.8) to 1e-3 (the friction
    force opposes the sliding velocity, 2 components); at rest the friction work equals the
    kinetic energy lost within 0.5 % (gravity does no work along the wall)."""
    mu, g, speed = 0.3, 2e5, 2.0
    sim, t, vc = slide_block(mu, g, speed)
    sp = np.linalg.norm(vc[:, :2], axis=1)
    sliding = (sp > 0.1 * speed) & (t > 0.5e-6)
    slope = np.polyfit(t[sliding], sp[sliding], 1)[0]
    assert -slope == pytest.approx(mu * g, rel=0.01)
    direction = vc[sliding][-1, :2] / sp[sliding][-1]
    assert np.allclose(direction, [0.6, 0.8], atol=1e-3)
    assert sp[-1] < 1e-2 * speed
    e = sim.energies()
    ke0 = 0.5 * sim.arrays["mass"].sum() * speed ** 2
    assert e["friction"] == pytest.approx(ke0 - e["kinetic"], rel=5e-3)


def test_wall_friction_is_off_by_default_and_the_block_keeps_sliding():
    """Without friction the 3D wall exerts no tangential force: the speed stays within 1e-6."""
    _, _, vc = slide_block(mu=0.0, samples=20)
    assert np.linalg.norm(vc[-1, :2]) == pytest.approx(2.0, rel=1e-6)


def contact_box(mu=0.3):
    """An FCC box of one cell (6 elements, 11 links, paper-3d) with coulomb contact (none if
    mu is None). Elements 0 and 4, (0, 0, 0) and (2h, 0, 0), h = sqrt(2) R, are not linked
    (2.83 R apart)."""
    h = math.sqrt(2.0) * R
    scene = {"name": "c3", "body": {"shape": "box", "lx": 2 * h, "ly": h, "lz": h},
             "lattice": {"model": "fcc", "section_radius": R},
             "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                          "poisson_ratio": NU},
             "link_law": {"model": "paper-3d"},
             "contact": {"model": "coulomb", "friction": mu, "restitution": 0.8,
                         "steps_per_contact": 30},
             "time": {"end": 1e-6}, "health": {"inversion": "off"}}
    if mu is None:
        del scene["contact"]
    return scenes.make(scene)


def test_no_contact_force_between_linked_pairs():
    """The cell compressed uniformly by 15 % about its centre: linked neighbours are 1.7 R
    apart (their spheres overlap by 0.3 R) yet no candidate pair is a linked one, the only
    candidates, (0, 4) and (1, 5) at 2.4 R, do not touch, and the forces equal those of the
    same scene without contact exactly (the contact adds nothing)."""
    sims = [contact_box(), contact_box(mu=None)]
    for sim in sims:
        a = sim.arrays
        c = a["x"].mean(0)
        a["x"][:] = c + 0.85 * (a["x"] - c)
    with_contact, without = sims
    with_contact._rebuild_contacts()  # the compiled step would, once the skin is used up
    a = with_contact.arrays
    links = {tuple(sorted(map(int, ln))) for ln in a["links"]}
    pairs = {tuple(sorted(map(int, p))) for p in a["pairs"]}
    assert pairs == {(0, 4), (1, 5)} and not pairs & links
    assert a["pair_state"].shape == (2, 3)
    f = with_contact.compute_forces().copy()
    assert np.abs(f).max() > 0.0
    assert np.array_equal(f, without.compute_forces())
    assert with_contact.energies()["contact_potential"] == 0.0


def test_contact_potential_and_friction_are_in_the_energy_report():
    """The cell compressed by 31 % about its centre (elements 0-4 and 1-5 then overlap by
    ~0.05 R) with 0 and 4 sliding past each other at 2 x 20 m/s, then released: the contact
    potential is in the report at the start (> 0), friction and damping are booked (> 0) and
    the total (kinetic + elastic + contact potential + damping + friction) stays within 0.5 %
    of its initial value over 2000 steps."""
    sim = contact_box()
    a = sim.arrays
    c = a["x"].mean(0)
    a["x"][:] = c + 0.69 * (a["x"] - c)
    sim._rebuild_contacts()
    a["v"][0] = [0.0, 20.0, 0.0]
    a["v"][4] = [0.0, -20.0, 0.0]
    sim.compute_forces()
    e = sim.energies()
    e0 = e["total"]
    assert e["contact_potential"] > 0.0
    dt = 0.5 * sim.dt_crit
    for _ in range(200):
        sim.advance(10, dt)
        e = sim.energies()
        assert e["total"] == pytest.approx(e0, rel=5e-3)
    assert e["friction"] > 0.0 and e["dissipated"] > 0.0
