"""Several bodies in one 3D scene (shape ``bodies`` with FCC parts): two elastic spheres in a
head-on impact through the ``coulomb`` contact, and a sphere on a plate with its own lattice and
material.

Two equal elastic spheres (steel, R = 1 mm, 5 m/s each) collide. What must hold: momentum to
round-off (the contact forces are pairwise), the energy balance (no dashpot, no friction: the
contact and the bodies are conservative, so only the time integration errs), a rebound with
0.95 < e <= 1 (e < 1 only by the vibration energy left in the spheres), and a contact that lasts
about Hertz's time t_H = 2.87 (m*^2 / (R* E*^2 v_rel))^(1/5). At h = R/4 the contact patch
(Hertz radius 0.08 mm) is smaller than one element, so the pair contact is the element penalty,
stiffer than Hertz: measured 0.65 t_H at h = R/4 and 0.91 t_H at h = R/8 (the slow test).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from impactdem.analysis import scenes
from impactdem.errors import SceneError

R_SPHERE = 1e-3
STEEL = {"model": "elastic", "density": 7800.0, "youngs_modulus": 200e9, "poisson_ratio": 0.3}


def two_spheres(h: float, speed: float = 5.0, frames: int = 160) -> dict:
    gap = 2.0 * h / math.sqrt(2.0) + 0.05e-3  # pole elements 50 um apart at t = 0
    c = R_SPHERE + gap / 2.0
    return {"name": "two_spheres",
            "body": {"shape": "bodies", "parts": [
                {"shape": "sphere", "name": "a", "radius": R_SPHERE, "cz": -c,
                 "velocity": [0.0, 0.0, speed]},
                {"shape": "sphere", "name": "b", "radius": R_SPHERE, "cz": c,
                 "velocity": [0.0, 0.0, -speed]}]},
            "lattice": {"model": "fcc", "section_radius": h / math.sqrt(2.0)},
            "material": dict(STEEL), "strain_recovery": {"model": "least-squares-3d"},
            "link_law": {"model": "mls-stress-3d"}, "contact": {"model": "coulomb"},
            "time": {"end": 16e-6}, "output": {"frames": frames}}


class Frames:
    """Body velocities, momentum and contact energy at every frame."""

    frame = 0

    def __init__(self):
        self.t, self.vz, self.p, self.contact = [], [], [], []

    def write_frame(self, sim, e):
        a, body = sim.arrays, sim.lattice.body
        m = a["mass"]
        self.t.append(sim.time)
        self.vz.append([float((m[body == k] * a["v"][body == k, 2]).sum() / m[body == k].sum())
                        for k in (0, 1)])
        self.p.append((m[:, None] * a["v"]).sum(axis=0))
        self.contact.append(e["contact_potential"])


def hertz_time(mass: float, speed: float) -> float:
    """Contact duration of two equal elastic spheres [s] (Hertz), each at ``speed``."""
    E, nu = STEEL["youngs_modulus"], STEEL["poisson_ratio"]
    e_star = E / (2.0 * (1.0 - nu * nu))
    m_star, r_star = mass / 2.0, R_SPHERE / 2.0
    return 2.868 * (m_star ** 2 / (r_star * e_star ** 2 * 2.0 * speed)) ** 0.2


def impact(h: float, speed: float = 5.0):
    sim = scenes.make(two_spheres(h, speed))
    rec = Frames()
    summary = sim.run(writer=rec)
    mass = float(sim.arrays["mass"][sim.lattice.body == 0].sum())
    t, touch = np.array(rec.t), np.array(rec.contact) > 0.0
    dt_frame = t[1] - t[0]
    duration = (t[touch].max() - t[touch].min() + dt_frame) if touch.any() else 0.0
    return sim, rec, summary, duration / hertz_time(mass, speed), mass


@pytest.fixture(scope="module")
def coarse():
    return impact(0.25e-3)


def test_two_spheres_rebound_with_momentum_and_energy_kept(coarse):
    sim, rec, summary, _, mass = coarse
    speed = 5.0
    p = np.array(rec.p)
    # pairwise forces: the total momentum stays at round-off of one body's, m v
    assert np.abs(p).max() < 1e-12 * mass * speed
    assert abs(summary["energy_balance_error"]) < 1e-3  # measured 6e-5
    va, vb = rec.vz[-1]
    e = -va / speed
    assert 0.95 < e <= 1.0 + 1e-9 and vb == pytest.approx(-va, rel=1e-9)  # measured 0.997


def test_contact_lasts_about_hertz_time(coarse):
    """At h = R/4 (a contact patch smaller than one element): 0.5-1.0 of Hertz's time."""
    ratio = coarse[3]
    assert 0.5 < ratio < 1.0, ratio  # measured 0.65 (frame spacing 0.1 us = 0.026 t_H)


@pytest.mark.slow
def test_contact_time_tends_to_hertz_with_resolution(coarse):
    """Halving h brings the contact time closer to Hertz's (0.65 -> 0.91 measured)."""
    fine = impact(0.125e-3)[3]
    assert abs(1.0 - fine) < abs(1.0 - coarse[3]) and 0.8 < fine < 1.1


def test_sphere_on_a_plate_of_its_own_lattice_and_material():
    """A steel sphere strikes a finer aluminium plate: the bodies keep their own R and
    material, momentum is exchanged and conserved to round-off, the balance closes."""
    h = 0.25e-3
    data = {"name": "sphere_on_plate",
            "body": {"shape": "bodies", "parts": [
                {"shape": "sphere", "name": "ball", "radius": R_SPHERE, "cz": -1.3e-3,
                 "velocity": [0.0, 0.0, 5.0]},
                {"shape": "box", "name": "plate", "lx": 3e-3, "ly": 3e-3, "lz": 1e-3,
                 "lattice": {"section_radius": h / 2.0 / math.sqrt(2.0)},
                 "material": {"youngs_modulus": 70e9, "density": 2700.0}}]},
            "lattice": {"model": "fcc", "section_radius": h / math.sqrt(2.0)},
            "material": dict(STEEL), "strain_recovery": {"model": "least-squares-3d"},
            "link_law": {"model": "mls-stress-3d"}, "contact": {"model": "coulomb"},
            "time": {"end": 10e-6}, "output": {"frames": 10}}
    sim = scenes.make(data)
    lat, a = sim.lattice, sim.arrays
    radii = lat.radii()
    assert radii[lat.body == 1].max() == pytest.approx(radii[lat.body == 0].min() / 2.0)
    p0 = (a["mass"][:, None] * a["v"]).sum(axis=0)
    summary = sim.run()
    m, v = a["mass"], a["v"]
    p1 = (m[:, None] * v).sum(axis=0)
    assert np.abs(p1 - p0).max() < 1e-12 * abs(p0[2])
    assert abs(summary["energy_balance_error"]) < 1e-3
    plate = lat.body == 1
    assert (m[plate] * v[plate, 2]).sum() > 0.05 * p0[2]  # the plate took momentum


def test_a_3d_part_takes_three_velocity_components():
    data = two_spheres(0.25e-3)
    data["body"]["parts"][0]["velocity"] = [0.0, 5.0]
    with pytest.raises(SceneError, match=r"body\.parts\.0\.velocity"):
        scenes.make(data)
