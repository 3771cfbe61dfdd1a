"""Taylor bar with Johnson-Cook OFHC copper against the in-project FE reference given the same
law (docs/validation.md §8; slow: ~1 min, run by hand with ``pytest -m slow``).
At K = 8 (DEM 564 rings, FE 8 x 80 quads) the measured differences DEM - FE are L_f -0.2 %,
R_max -0.8 %, peak temperature -0.9 %, impact-face temperature +3.2 % (with the wall's end
offset carried by F, issue 12; before it: +0.5 %, -1.1 %, +0.0 %, +1.3 %). The bands are about
twice those. The face temperature is not converged in either method at this resolution: the FE's
own value moves by 10 % from 8 x 80 to 16 x 160 (731.9 -> 805.1 K), and at K = 16 DEM and FE
agree within 0.6 % (800.5 K; L_f -0.08 %, R_max -0.09 %), so its band is 6 %.
"""
import pytest
from impactdem_johnson_cook import JohnsonCook  # noqa: F401  (the plugin must be installed)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def runs():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "plugins" /
                           "impactdem-johnson-cook" / "validation"))
    import taylor_bar

    return taylor_bar.dem(8), taylor_bar.fe(8)


def test_jc_taylor_bar_matches_the_reference_fe(runs):
    dem, fe = runs
    assert dem["L_f_mm"] == pytest.approx(fe["L_f_mm"], rel=0.01)
    assert dem["R_max_mm"] == pytest.approx(fe["R_max_mm"], rel=0.025)
    assert dem["T_max_K"] == pytest.approx(fe["T_max_K"], rel=0.02)
    assert dem["T_face_max_K"] == pytest.approx(fe["T_face_max_K"], rel=0.06)
    assert abs(dem["energy_balance"]) < 0.01 and abs(fe["energy_balance"]) < 0.01
