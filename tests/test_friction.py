"""Coulomb friction against a rigid wall under gravity: sliding, sticking, dissipation."""

import math

import numpy as np
import pytest

from impactdem.analysis import scenes

MU = 0.3
G = 2e5  # m/s^2: an artificial gravity, so that the block stops within ~10 us
W = 2e-3  # m


def block(v0: float, theta: float = 0.0, end: float = 40e-6, ramp: float = 0.0) -> dict:
    """A plane-strain elastic block resting on a wall (y = 0) with friction MU, gravity G tilted
    by theta from the wall normal, sliding at v0 along the wall."""
    return {"name": "slide", "body": {"shape": "rectangle", "width": W, "height": W / 2},
            "lattice": {"elements_across": 6},
            "material": {"model": "elastic", "density": 8000.0, "youngs_modulus": 200e9,
                         "poisson_ratio": 0.2},
            "link_law": {"model": "elastic"},
            "boundary": [{"model": "rigid-wall", "axis": "y", "position": 0.0,
                          "friction": MU}],
            "body_force": [{"model": "gravity",
                            "acceleration": [G * math.sin(theta), -G * math.cos(theta)],
                            "ramp_time": ramp}],
            "initial": {"velocity": [v0, 0.0]}, "time": {"end": end},
            "output": {"frames": 20}}


def history(sim, samples: int = 400, interval: float = 1e-7):
    a, m = sim.arrays, sim.arrays["mass"]
    sim.compute_forces()
    dt = 0.5 * sim.dt_crit
    n = int(interval / dt) + 1
    t, v, x = [], [], []
    for _ in range(samples):
        sim.advance(n, dt)
        t.append(sim.time)
        v.append(float((m * a["v"][:, 0]).sum() / m.sum()))
        x.append(float((m * a["x"][:, 0]).sum() / m.sum()))
    return np.array(t), np.array(v), np.array(x)


def test_sliding_block_decelerates_at_mu_g_and_dissipates_its_kinetic_energy():
    """Deceleration mu g within 1 % (linear fit of the centre-of-mass speed while sliding, after
    the first 0.5 us of settling onto the wall); at rest, the friction dissipation equals the
    kinetic energy lost within 0.5 % (the work of gravity along the wall is zero)."""
    sim = scenes.make(block(2.0))
    t, v, _ = history(sim)
    sliding = (v > 0.1 * 2.0) & (t > 0.5e-6)
    slope = np.polyfit(t[sliding], v[sliding], 1)[0]
    assert -slope == pytest.approx(MU * G, rel=0.01)
    assert abs(v[-1]) < 1e-2 * 2.0  # stopped (rocking on the wall's tangential springs)
    ke0 = 0.5 * sim.arrays["mass"].sum() * 4.0
    e = sim.energies()
    assert e["friction"] == pytest.approx(ke0 - e["kinetic"], rel=5e-3)


def test_block_below_the_friction_angle_sticks():
    """tan(theta) = 0.2 < mu: gravity ramped on over 10 us (no drop, so the normal force does
    not oscillate below the tangential load), then held: the block does not creep. Its
    displacement over the second half of the run stays below the elastic slip of the wall's
    tangential springs under the whole downhill load, M g sin(theta) / sum(k_t)."""
    theta = math.atan(0.2)
    sim = scenes.make(block(0.0, theta, ramp=10e-6))
    _, _, x = history(sim)
    a = sim.arrays
    k = a["boundary0.stiffness"]
    bottom = a["X"][:, 1] - a["boundary0.offset"] < 1e-12
    kt = float(a["boundary0.params"][5] * k[bottom].sum())
    elastic_slip = a["mass"].sum() * G * math.sin(theta) / kt
    second = x[len(x) // 2:]
    assert second.max() - second.min() < elastic_slip
    # (the first half holds the elastic shear of the block under the ramped load, not slip)


def test_friction_scene_closes_the_energy_balance():
    """Gravity potential, wall springs, friction dissipation: the run's balance within 1 %."""
    summary = scenes.make(block(2.0, end=15e-6)).run()
    assert summary["energy"]["friction"] > 0
    assert abs(summary["energy_balance_error"]) < 0.01
