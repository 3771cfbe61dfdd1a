"""The plugin's own test: it registers ``central`` and a uniaxial-strain patch gives nu = 1/4."""

import math

import numpy as np
import pytest
from impactdem_example_plugin import CentralLinks

from impactdem.config import scene_from_dict
from impactdem.engine import Simulation
from impactdem.plugins import Plugins


def test_central_patch_has_poisson_ratio_one_quarter():
    plugins = Plugins(autoload=True)
    assert plugins.registry.get("link_law", "central").cls is CentralLinks
    scene = scene_from_dict(
        # height 7 x 2R with R = width / (8 sqrt 3): a regular lattice, every link 2R
        {"body": {"shape": "rectangle", "width": 8e-3, "height": 14e-3 / math.sqrt(3)},
         "lattice": {"elements_across": 8}, "link_law": {"model": "central"},
         "material": {"model": "elastic", "density": 1.0, "youngs_modulus": 1e9,
                      "poisson_ratio": 0.1}, "time": {"end": 1e-6}}, plugins.registry)
    sim = Simulation(scene, plugins)
    a = sim.arrays
    eps = 1e-6
    a["x"][:] = a["X"] * [1.0 + eps, 1.0]
    # stress of one interior element from its six links (the engine-written loop, one link
    # at a time)
    loop, names = sim.link_loop()
    assert names == ["x", "f", "links", "link_law.table"]
    deg = np.bincount(a["links"].ravel())
    i = int(np.flatnonzero(deg == 6)[0])
    sig = np.zeros((2, 2))
    for k in np.flatnonzero((a["links"] == i).any(axis=1)):
        f = np.zeros_like(a["x"])
        loop(a["x"], f, a["links"][k:k + 1], a["link_law.table"][k:k + 1])
        j = a["links"][k, 1] if a["links"][k, 0] == i else a["links"][k, 0]
        sig += np.outer(f[i], a["x"][j] - a["x"][i])
    sig /= 2 * 2 * math.sqrt(3) * sim.lattice.section_radius ** 2
    lam, c11 = sig[1, 1] / eps, sig[0, 0] / eps
    mu = (c11 - lam) / 2
    # exact in linear theory; 1e-4 covers the O(eps) geometric nonlinearity
    assert lam / (2 * (lam + mu)) == pytest.approx(0.25, rel=1e-4)
    assert mu * (3 * lam + 2 * mu) / (lam + mu) == pytest.approx(1e9, rel=1e-4)
