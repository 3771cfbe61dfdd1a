"""Issue 7, check 4: plate-impact spall (plane strain, rollers at the sides, contact between the
plates): spall plane and time against 1D wave superposition (impactdem.analysis.spall;
docs/validation.md §10.3)."""

from pathlib import Path

import numpy as np
import pytest

from impactdem.analysis import scenes
from impactdem.analysis.spall import first_spall, plates, spall_prediction
from impactdem.config import load_scene
from impactdem.engine import Simulation

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("across", [12, pytest.param(24, marks=pytest.mark.slow)])
def test_spall_plane_and_time_match_wave_superposition(across):
    """Elastic links, 20 m/s, sigma_t = 200 MPa < rho c v / 2 = 422 MPa. Measured: plane
    -1.1 % / -1.4 %, time +3.7 % / +2.1 % (12 / 24 columns; the lattice's wave speed is ~1 % low
    and the smeared release front needs a little longer to reach sigma_t). Tolerance: 5 % (the
    issue's band); the links broken within 2.5 steps of the first lie in a band narrower than
    h_f / 4 (measured 0.19 / 0.12 h_f: the tension front is smeared over a few rows)."""
    data = plates(across=across)
    sim = scenes.make(data)
    parts = data["body"]["parts"]
    expected = spall_prediction(parts[0]["height"], parts[1]["height"], 200e9, 0.2, 8000.0,
                                20.0)
    got = first_spall(sim)
    assert got["height"] == pytest.approx(expected["height"], rel=0.05)
    assert got["time"] == pytest.approx(expected["time"], rel=0.05)
    assert got["spread"] < 0.25 * expected["height"]
    assert got["height_all"] == pytest.approx(expected["height"], rel=0.05)


def test_spall_example_runs_and_balances():
    """examples/spall_plates.toml as shipped: the target breaks, only in tension, the plates
    separate at the interface (momentum to round-off) and the balance closes within 1 %
    (measured -0.01 %)."""
    sim = Simulation(load_scene(EXAMPLES / "spall_plates.toml"))
    a = sim.arrays
    p0 = (a["mass"][:, None] * a["v"]).sum(0)
    summary = sim.run()
    assert (a["intact"] == 0).any()
    assert set(np.unique(a["break_mode"][a["intact"] == 0])) == {1}
    p1 = (a["mass"][:, None] * a["v"]).sum(0)
    assert abs(p1[1] - p0[1]) < 1e-12 * a["mass"].sum() * 20.0
    assert abs(summary["energy_balance_error"]) < 0.01
