"""The typed material contract (impactdem.contracts.material): problems() names what a class
lacks, the built-ins satisfy it, and the yield query tells linear hardening from other laws."""

import math

import attrs
import pytest

from impactdem.contracts.material import Material, YieldLaw, problems
from impactdem.errors import ModelError
from impactdem.models.materials import Elastic, J2LinearHardening
from impactdem.params import param
from impactdem.plugins import get_plugins


def test_every_installed_material_satisfies_the_contract():
    entries = get_plugins().registry.entries("material")
    assert {"elastic", "j2-linear-hardening", "johnson-cook", "cowper-symonds"} <= {
        e.name for e in entries}
    for e in entries:
        assert problems(e.cls) == [], e.name


def test_problems_names_what_is_missing():
    @attrs.frozen
    class NoStress(Material):
        name = "no-stress"
        density: float = param(1.0)
        youngs_modulus: float = param(1.0)

    out = problems(NoStress)
    assert "NoStress: missing parameter 'poisson_ratio' (an attrs field)" in out
    assert "NoStress: stress_setup() is not implemented (only the contract's stub)" in out
    assert "NoStress: yield_law() is not implemented (only the contract's stub)" in out

    class NotAttrs:
        kind = "link_law"

    assert problems(NotAttrs) == ["NotAttrs: kind is 'link_law', not 'material'",
                                  "NotAttrs: a material must be an attrs class"]


def test_yield_query_and_its_legacy_form():
    copper = {"density": 8930.0, "youngs_modulus": 117e9, "poisson_ratio": 0.35}
    el = Elastic(**copper)
    assert el.yield_law() == YieldLaw.elastic() and not el.yield_law().yields
    assert el.yield_parameters() == (1e300, 0.0)
    j2 = J2LinearHardening(**copper, yield_stress=400e6, tangent_modulus=100e6)
    assert j2.yield_law().linear_parameters() == pytest.approx((400e6, 117e9 * 100e6 / 116.9e9))
    assert j2.yield_parameters() == j2.yield_law().linear_parameters()
    assert el.p_wave_speed == pytest.approx(math.sqrt((el.lame_lambda + 2 * el.shear_modulus)
                                                      / el.density))

    @attrs.frozen
    class Odd(Elastic):
        name = "odd"

        def yield_law(self):
            return YieldLaw.other("hardening by the phase of the moon")

    with pytest.raises(ModelError, match="not a linear isotropic-hardening law "
                                         r"\(hardening by the phase of the moon\)"):
        Odd(**copper).yield_parameters()
    assert Odd(**copper).yield_law().linear_parameters() is None
    with pytest.raises(ValueError):
        YieldLaw("quadratic")
