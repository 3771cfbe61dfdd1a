"""Issue 7, check 3: the Brazilian disc (plane strain, diametral compression between platens).

What these tests pin (docs/validation.md §10.2): below failure, the load is quasi-static
(kinetic / elastic energy < 1 %) and the centre stress of the default law ``mls-stress`` is the
Hondros value for the contact width the flat platens make (sigma_xx = (sin 2a / a - 1) x
2P/(pi D t), half-angle a; measured 0.86 against 0.86 for the 3.1 mm platen; sigma_yy -2.80
against -2.87). The paper's ``elastic`` link law carries only 0.40 x 2P/(pi D t) at the
centre under the same load (strict
xfail, for the lead). Loaded along x (``brazilian_x``) the tension is along the vertical links:
the issue's check, splitting stress within 10 % of sigma_t and the crack on the loaded diameter,
holds for mls-stress. Loaded along y the tension is along x, where the hexagonal lattice has no
links: with the ``normal`` tension criterion (the normal stress across the 30 degree links,
0.75 sigma_xx + 0.25 sigma_yy, is negative at the centre) the first break came next to a platen
at 3.0 sigma_t (mls-stress) / 1.6 sigma_t (elastic); with the default ``principal`` criterion
(a link within 30 degrees of the principal direction breaks at sigma_1 > sigma_t) it splits at
0.91 sigma_t near the centre, on the loaded diameter.
"""

import math

import numpy as np
import pytest

from impactdem.analysis import scenes
from impactdem.analysis.brazilian import brazilian, brazilian_x, split_record

RADIUS = 5e-3  # m


def centre_stress(law: str, until: float = 260e-6):
    """Load the disc (strengths out of reach) to ``until`` [s]; return (sigma_xx, sigma_yy at
    the centre over 2P/(pi D t), kinetic / elastic energy, 2P/(pi D t) [Pa]), load and stresses
    averaged over the last tenth of the run."""
    data = brazilian(law=law, friction=0.0)
    data["failure"]["tensile_strength"] = 1e12
    data["failure"]["compressive_strength"] = 1e13
    sim = scenes.make(data)
    a, lat = sim.arrays, sim.lattice
    # the stress the criterion reads: the elements' (stress-based law) or the links' virial,
    # the disc's own failure model's array (the disc is body 0, so its rows come first)
    key = "sigma" if "sigma" in a else "g0_failure.sigma"
    held = lat.faces["lower.bottom"]
    X = a["X"]
    centre = (lat.body == 0) & (np.abs(X[:, 0]) < 0.4e-3) & (np.abs(X[:, 1]) < 0.4e-3)
    sim.compute_forces()
    sim.advance(int(0.9 * until / sim.dt), sim.dt)
    P, sxx, syy = [], [], []  # averaged over the last tenth: the platen load rings
    while sim.time < until:
        sim.advance(50, sim.dt)
        P.append(-float(a["f"][held, 1].sum()))
        sxx.append(float(a[key][centre[:len(a[key])], 0].mean()))
        syy.append(float(a[key][centre[:len(a[key])], 1].mean()))
    s = 2 * np.mean(P) / (math.pi * 2 * RADIUS * lat.thickness)
    e = sim.energies()
    return np.mean(sxx) / s, np.mean(syy) / s, e["kinetic"] / e["elastic"], s


def test_mls_stress_centre_is_hondros_for_the_flat_contact():
    """Tolerances: sigma_xx ratio within [0.80, 1.0] (Hondros 0.86 for the platen width, 1 for
    a line load; measured 0.86); sigma_yy ratio within 10 % of -2.87 (measured -2.80); kinetic
    energy below 1 % of the elastic (quasi-static; measured 2.3e-3)."""
    sxx, syy, ratio, s = centre_stress("mls-stress")
    assert s > 0.5 * 100e6
    assert 0.80 < sxx < 1.0
    assert syy == pytest.approx(-2.87, rel=0.10)
    assert ratio < 0.01


def test_disc_loaded_along_x_splits_at_sigma_t_along_the_loaded_diameter():
    """mls-stress, 25 elements across, platens without a failure criterion. Measured: 2P/(pi D t) =
    1.012 sigma_t (mean of the 10 samples, 200 steps, before the first break), kinetic energy
    below 3.1 % of the elastic over the 50 samples before it, first break at (1.41, -0.2) mm; 20
    steps later 150 disc links are broken, 71 % within 0.1 D of the loaded diameter and spanning
    it end to end (-4.8 to 4.9 mm). Tolerances: 10 % on the splitting stress (the issue's band),
    kinetic / elastic < 5 % (quasi-static), first break within 0.1 D of the diameter, more than
    half of the early breaks on it, spanning at least 80 % of D."""
    data = brazilian_x()
    sim = scenes.make(data)
    lat = sim.lattice
    r = split_record(sim, RADIUS, held="held.left", axis=0, after=1)
    i = r["first"]
    split = 2 * r["P"] / (math.pi * 2 * RADIUS * lat.thickness)
    assert np.mean(split[i - 10:i]) == pytest.approx(100e6, rel=0.10)
    before = slice(i - 50, i)
    assert np.max(r["kinetic"][before] / r["elastic"][before]) < 0.05
    assert np.all(np.abs(r["first_mid"][:, 1]) < 0.1 * 2 * RADIUS)
    on = np.abs(r["mid"][:, 1]) < 0.1 * 2 * RADIUS
    assert on.mean() > 0.5
    x = r["mid"][on, 0]
    assert x.max() - x.min() > 0.8 * 2 * RADIUS


@pytest.mark.xfail(strict=True, reason="elastic (paper) links: the Brazilian centre carries "
                   "0.40 x 2P/(pi D t) tension (mls-stress 0.86), so the disc cannot split at "
                   "sigma_t; docs/validation.md §10.2")
def test_elastic_links_centre_stress():
    sxx, _, _, _ = centre_stress("elastic")
    assert 0.80 < sxx < 1.0


def test_brazilian_example_mls_stress_survives_fracture():
    """examples/brazilian_disc.toml as shipped (mls-stress, platen links breakable)."""
    from pathlib import Path

    from impactdem.config import load_scene
    from impactdem.engine import Simulation

    path = Path(__file__).resolve().parents[1] / "examples" / "brazilian_disc.toml"
    summary = Simulation(load_scene(path)).run()
    assert abs(summary["energy_balance_error"]) < 0.01


def test_brazilian_example_with_elastic_links_balances():
    """The same scene with the paper's links runs through the fracture and closes its balance
    within 1 % (measured -0.008 %)."""
    from pathlib import Path

    from impactdem.config import load_scene
    from impactdem.engine import Simulation

    path = Path(__file__).resolve().parents[1] / "examples" / "brazilian_disc.toml"
    sim = Simulation(load_scene(path, ["link_law.model=elastic"]))
    summary = sim.run()
    assert (sim.arrays["intact"] == 0).any()
    assert abs(summary["energy_balance_error"]) < 0.01


def test_disc_loaded_along_y_splits_with_the_principal_criterion():
    """mls-stress, platens above and below, default tension criterion ``principal``. Measured:
    2P/(pi D t) = 0.91 sigma_t over the 10 samples before the first break, which comes at
    (-0.15, 0.5) mm, i.e. on the loaded diameter near the centre (with ``normal``: 3.0 sigma_t
    next to a platen). Tolerances: 10 % (the issue's band), first break within 0.1 D of the
    loaded diameter (x = 0) and within D/4 of the centre."""
    sim = scenes.make(brazilian(law="mls-stress"))
    lat = sim.lattice
    r = split_record(sim, RADIUS, after=1)
    i = r["first"]
    split = 2 * r["P"] / (math.pi * 2 * RADIUS * lat.thickness)
    assert np.mean(split[i - 10:i]) == pytest.approx(100e6, rel=0.10)
    assert np.all(np.abs(r["first_mid"][:, 0]) < 0.1 * 2 * RADIUS)
    assert np.all(np.abs(r["first_mid"][:, 1]) < 0.25 * 2 * RADIUS)
