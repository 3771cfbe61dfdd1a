"""Taylor bar beyond copper (docs/validation.md §12): a stiff steel-like and a light
aluminium-like bilinear alloy at the copper bar's severity (rho V^2 / sigma_y ~ 1.15), K = 6
against the reference FE at the same 6 x 60 resolution. Before the wall's end offsets were carried
by F, R_max came out 6.3 % (steel) and 7.3 % (aluminium) low here (2.6 % / 1.9 % at K = 16);
measured now: L_f -0.08 % / -0.04 %, R_max surf -0.21 % / -0.28 %. Bands: L_f 0.3 % (the FE's
L_f moves 0.02 % between 6x60 and 24x240, the DEM's 0.1 % between K = 6 and 24) and R_max 1 %
(both converge from below at similar rates, validation §12.4); energy balance 1 %."""

import tomllib
from pathlib import Path

import pytest

from impactdem.config import scene_from_dict
from impactdem.engine import Simulation
from impactdem.plugins import get_plugins
from impactdem.reference import FEConfig, run_taylor_fe

SCENE = Path(__file__).resolve().parents[1] / "examples" / "taylor_bar.toml"
CASES = {
    "steel-342": (dict(density=7850.0, youngs_modulus=210e9, poisson_ratio=0.29,
                       yield_stress=800e6, tangent_modulus=2e9), 342.0),
    "aluminium-357": (dict(density=2700.0, youngs_modulus=70e9, poisson_ratio=0.33,
                           yield_stress=300e6, tangent_modulus=300e6), 357.0),
}
K = 6


@pytest.mark.parametrize("case", list(CASES))
def test_taylor_alloys_match_the_reference_fe(case):
    mat, v = CASES[case]
    d = tomllib.loads(SCENE.read_text())
    d["material"].update(mat)
    d["initial"]["velocity"] = [0.0, -v]
    d["lattice"]["elements_across"] = K
    d["output"] = {"frames": 4}
    s = Simulation(scene_from_dict(d, get_plugins().registry, source=str(SCENE))).run()
    fe = run_taylor_fe(FEConfig(velocity_m_s=v, n_radial=K, n_axial=10 * K, **mat), n_frames=4)
    assert fe.bottom_z_m > 0.5e-3  # the bar has rebounded: the FE length is the body's own
    assert s["length_m"] == pytest.approx(fe.length_m, rel=3e-3)
    assert s["max_radius_surface_m"] == pytest.approx(fe.max_radius_m, rel=1e-2)
    assert abs(s["energy_balance_error"]) < 1e-2
