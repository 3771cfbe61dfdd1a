"""Rigid wall with the end offset carried by the recovered F (models/wall_end_offset.py).

Checks: (1) the forces are the exact gradient of the stored energy (elastic + wall penalty) on a
randomly deformed bar pressed into the wall, finite differences, relative 1e-5 (central
differences with a step of 1e-9 m on forces of ~1e3 N: truncation ~1e-8, round-off ~1e-7);
(2) a bar compressed uniformly along z with its deformed end face exactly on the wall feels no
wall force with the deformed offset, while the rigid reference offset pushes every full cell of
the wall row (the cause of the Taylor R_max deficit, docs/validation.md §12); (3) the Taylor
impact of a steel-like bar: the deformed offset raises the wall row's hoop stretch.
"""

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from impactdem.config import scene_from_dict
from impactdem.engine import Simulation
from impactdem.plugins import get_plugins

SCENE = Path(__file__).resolve().parents[1] / "examples" / "taylor_bar.toml"


def _sim(end_offset="deformed", elastic=True, K=3, length=2.0e-3, radius=1.0e-3, **mat):
    d = tomllib.loads(SCENE.read_text())
    d["body"].update(radius=radius, length=length)
    d["lattice"]["elements_across"] = K
    if elastic:
        d["material"] = {"model": "elastic", "density": 7850.0, "youngs_modulus": 210e9,
                         "poisson_ratio": 0.29}
    d["material"].update(mat)
    d["boundary"][0]["end_offset"] = end_offset
    d["time"]["end"] = 1e-7
    return Simulation(scene_from_dict(d, get_plugins().registry, source=str(SCENE)))


def _potential(sim):
    sim.arrays["energy"][:] = 0.0
    sim.compute_forces()
    e = sim.energies()
    return e["elastic"] + e["boundary_potential"]


def test_wall_forces_are_the_gradient_of_the_energy():
    sim = _sim()
    a = sim.arrays
    X = a["X"]
    rng = np.random.default_rng(3)
    R = sim.lattice.section_radius
    x = X @ np.diag([1.05, 0.85]).T + 0.05 * R * rng.standard_normal(X.shape)
    x[:, 1] -= 0.1 * R  # press the wall row in
    x[:, 0] = np.abs(x[:, 0])
    a["x"][:] = x
    _potential(sim)
    assert a["boundary0.params"][3] > 0.0  # the wall pushes
    f = a["f"].copy()
    bottom = sim.lattice.faces["bottom"]
    neigh = np.unique(a["strain.idx"][np.concatenate(
        [np.arange(a["strain.ptr"][i], a["strain.ptr"][i + 1]) for i in bottom])])
    h = 1e-9
    checked = 0
    for i in np.union1d(bottom, neigh):
        for c in (0, 1):
            a["x"][i, c] = x[i, c] + h
            ep = _potential(sim)
            a["x"][i, c] = x[i, c] - h
            em = _potential(sim)
            a["x"][i, c] = x[i, c]
            fd = -(ep - em) / (2 * h)
            assert f[i, c] == pytest.approx(fd, rel=1e-5, abs=1e-6 * np.abs(f).max())
            checked += 1
    assert checked >= 12


@pytest.mark.parametrize("end_offset, pushes", [("deformed", False), ("reference", True)])
def test_compressed_end_face_on_the_wall_is_force_free(end_offset, pushes):
    """x = diag(1, 0.7) X: the end face of every wall-row cell lies on z = 0 exactly."""
    sim = _sim(end_offset)
    a = sim.arrays
    a["x"][:] = a["X"] @ np.diag([1.0, 0.7]).T
    _potential(sim)
    total = a["boundary0.params"][3]
    if pushes:  # full cells held 0.3 R above their deformed end face: k 0.3 R each
        assert total > 0.0
    else:
        assert total == 0.0


def test_taylor_wall_row_expands_with_the_deformed_offset():
    """Steel-like bar (E 210 GPa, sigma_y 800 MPa, E_t 2 GPa) at 342 m/s, K = 4, 6 us: the hoop
    stretch of the wall row with the deformed offset exceeds the rigid one's (measured at K = 16,
    80 us: 1.53 against 1.48 at the corner ring, FE 1.53; validation.md §12)."""
    hoops = {}
    for off in ("deformed", "reference"):
        sim = _sim(off, elastic=False, K=4, length=8e-3, radius=1.6e-3, density=7850.0,
                   youngs_modulus=210e9, poisson_ratio=0.29, yield_stress=800e6,
                   tangent_modulus=2e9)
        sim.arrays["v"][:, 1] = -342.0
        dt = sim.stable_dt(recalibrate=True)
        n = int(math.ceil(6e-6 / dt))
        for _ in range(20):
            sim.advance(n // 20, sim.stable_dt(recalibrate=True))
        X, x = sim.arrays["X"], sim.arrays["x"]
        wall_row = np.flatnonzero(X[:, 1] < 1.01 * sim.lattice.section_radius)
        hoops[off] = float(np.mean(x[wall_row, 0] / X[wall_row, 0]))
    assert hoops["deformed"] > hoops["reference"] + 0.005
