"""Taylor bar with Johnson-Cook OFHC copper against the in-project FE reference given the same
law (docs/validation.md §8; slow: ~1 min, run by hand with ``pytest -m slow``).

At K = 8 (DEM 564 rings, FE 8 x 80 quads) the measured differences DEM - FE are L_f +0.5 %,
R_max -1.1 %, peak temperature +0.0 %, impact-face temperature +1.3 %; the bands below are about
twice those (both methods converge at first order in the spacing and from different sides).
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
    assert dem["T_face_max_K"] == pytest.approx(fe["T_face_max_K"], rel=0.03)
    assert abs(dem["energy_balance"]) < 0.01 and abs(fe["energy_balance"]) < 0.01
