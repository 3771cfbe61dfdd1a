"""Foundation: wave speeds and the elastic Taylor impact (issue "Foundation").

Arrival times are measured by an in-memory probe passed to ``Simulation.run`` as the writer (it
only needs ``write_frame(sim, energies)``), so frames can be dense without netCDF cost.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from impactdem.config import load_scene, scene_from_dict
from impactdem.engine import Simulation

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
E, RHO, NU = 200e9, 8000.0, 0.2


class Probe:
    """Records the time, the mass-weighted mean axial velocity of element groups and energies."""

    def __init__(self, groups, mass):
        self.groups, self.mass = groups, mass
        self.t, self.v, self.e, self.wall = [], [], [], []

    def write_frame(self, sim, energies):
        a = sim.arrays
        v = a["v"][:, 1] * self.mass
        self.t.append(sim.time)
        self.v.append([v[g].sum() / self.mass[g].sum() for g in self.groups])
        self.e.append(energies)
        if "boundary0.params" in a:
            self.wall.append(a["boundary0.params"][3])


def _crossing(t, v, level):
    """First time ``v`` reaches ``level`` (linear interpolation between frames)."""
    k = int(np.flatnonzero(v >= level)[0])
    return t[k - 1] + (level - v[k - 1]) * (t[k] - t[k - 1]) / (v[k] - v[k - 1])


def _arrival_speed(sim, rows, v_drive):
    """Wave speed from the half-plateau arrival at two stations (element rows ``rows``)."""
    a, R = sim.arrays, sim.lattice.section_radius
    row = np.rint((a["X"][:, 1] - a["X"][:, 1].min()) / R).astype(int)
    groups = [np.flatnonzero(np.abs(row - r) <= 1) for r in rows]
    probe = Probe(groups, a["mass"])
    sim.run(probe)
    t, v = np.array(probe.t), np.array(probe.v)
    assert np.all(np.abs(v[-1] / v_drive - 1.0) < 0.05)  # both stations saw the whole plateau
    t1, t2 = (_crossing(t, v[:, k], 0.5 * v_drive) for k in range(2))
    dz = a["X"][groups[1], 1].mean() - a["X"][groups[0], 1].mean()
    return dz / (t2 - t1)


def test_plane_strain_p_wave_speed(registry):
    """Uniaxial-strain strip (lateral faces on rollers: v_x = 0), bottom face driven at 1 m/s
    with a ramp 20 R long: the front travels at c_p = sqrt((lambda + 2 mu)/rho) within 2 %.

    Measured: -1.0 % (16 columns). The lattice is slightly slow because the roller columns
    miss their outer diagonal links (an O(1/columns) surface softening: -1.9 % with 6 columns,
    -0.85 % with 20).
    """
    lam, mu = E * NU / ((1 + NU) * (1 - 2 * NU)), E / (2 * (1 + NU))
    cp = math.sqrt((lam + 2 * mu) / RHO)
    R, K, rows = 1e-3, 16, 300
    ramp = 20 * R / cp
    d = {"body": {"shape": "rectangle", "width": K * math.sqrt(3) * R, "height": rows * R},
         "lattice": {"section_radius": R},
         "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                      "poisson_ratio": NU},
         "boundary": [{"model": "velocity", "face": "bottom", "velocity": [0.0, 1.0],
                       "components": ["y"], "ramp_time": ramp},
                      {"model": "velocity", "face": "left", "components": ["x"]},
                      {"model": "velocity", "face": "right", "components": ["x"]}],
         # stop before the reflection from the free top face comes back to the upper station
         "time": {"end": 0.8 * rows * R / cp + ramp}, "output": {"frames": 400}}
    sim = Simulation(scene_from_dict(d, registry))
    c = _arrival_speed(sim, (74, 194), 1.0)
    assert c == pytest.approx(cp, rel=0.02)


def test_axisymmetric_bar_wave_speed(registry, commensurate):
    """Thin rod (radius a, 60 a long, 6 columns) driven at one end with a ramp 20 a long, so the
    pulse is long compared with the radius (Pochhammer dispersion ~ (nu pi a / wavelength)^2
    negligible): the front travels at c_0 = sqrt(E/rho) within 2 %. Measured: -0.8 %."""
    c0 = math.sqrt(E / RHO)
    a_rod = 1e-3
    ramp = 20 * a_rod / c0
    L = commensurate(60 * a_rod, a_rod, 6)  # regular lattice (every link 2R)
    d = {"body": {"shape": "cylinder", "radius": a_rod, "length": L},
         "lattice": {"elements_across": 6},
         "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                      "poisson_ratio": NU},
         "boundary": [{"model": "velocity", "face": "bottom", "velocity": [0.0, 1.0],
                       "components": ["z"], "ramp_time": ramp}],
         "time": {"end": 0.8 * L / c0 + ramp}, "output": {"frames": 400}}
    sim = Simulation(scene_from_dict(d, registry))
    M = int(round(L / sim.lattice.section_radius))
    c = _arrival_speed(sim, (M // 4 // 2 * 2, int(0.65 * M) // 2 * 2), 1.0)
    assert c == pytest.approx(c0, rel=0.02)


@pytest.fixture(scope="module")
def taylor():
    """examples/elastic_impact.toml (L = 40 mm, a = 2 mm, nu = 0.2, 10 m/s) at 8 columns, with
    frames every 50 ns (0.23 % of the contact time) for a sharp contact-time measurement."""
    scene = load_scene(EXAMPLES / "elastic_impact.toml",
                       ["lattice.elements_across=8", "output.interval=0.05e-6"])
    sim = Simulation(scene)
    probe = Probe([np.arange(sim.lattice.n_elements)], sim.arrays["mass"])
    summary = sim.run(probe)
    return scene, probe, summary


def test_taylor_contact_time(taylor):
    """Contact lasts 2 L / c_0 within 3 % (contact: wall force > 0; one contiguous interval).
    Measured: +2.0 % (the rod is 20 radii long; the surface softening of the lattice
    lowers c by ~1 %, and the release is smeared by lateral inertia)."""
    scene, probe, _ = taylor
    t, wall = np.array(probe.t), np.array(probe.wall)
    on = np.flatnonzero(wall > 0.0)
    assert on[0] <= 1 and np.all(np.diff(on) == 1)  # touches at once, leaves once
    t_contact = t[on[-1] + 1]
    t_theory = 2 * scene.shape.length / scene.material.bar_wave_speed
    assert t_contact == pytest.approx(t_theory, rel=0.03)
    assert wall[-1] == 0.0 and probe.e[-1]["boundary_potential"] == 0.0


def test_taylor_rebound_velocity_and_energy(taylor):
    """After release the mean axial velocity is +10 m/s within 3 % (measured -2.2 %: ~4 % of the
    kinetic energy stays in the rod as vibration) and the total energy is conserved within 0.5 %
    over the whole run (measured 0.01 %)."""
    scene, probe, summary = taylor
    v_impact = -scene.initial.velocity[1]
    v = np.array(probe.v)[:, 0]
    assert v[0] == pytest.approx(-v_impact, rel=1e-12)
    assert v[-1] == pytest.approx(v_impact, rel=0.03)
    total = np.array([e["total"] for e in probe.e])
    assert np.abs(total / total[0] - 1.0).max() < 0.005
    assert abs(summary["energy_balance_error"]) < 0.005
