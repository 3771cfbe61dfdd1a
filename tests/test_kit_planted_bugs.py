"""The kit finds planted bugs (docs/validation.md, "Conformance kit"): each deliberately broken
material or link law below fails exactly the checks its bug breaks and passes the others, so the
kit cannot pass everything and its checks are not redundant.
"""

import math

import attrs
import numpy as np
import pytest
from impactdem_johnson_cook import JohnsonCook
from numba import njit

from impactdem.interfaces import Kernel, Model, Setup
from impactdem.models.links.elastic import link_stiffness
from impactdem.models.materials import Elastic, J2LinearHardening
from impactdem.models.plasticity import hencky_commit, hencky_trial
from impactdem.testing import checks_for

COPPER = {"density": 8960.0, "youngs_modulus": 124e9, "poisson_ratio": 0.34}


# ----------------------------------------------------------------------------- materials
@njit
def overshooting_return(F, P, sigma, state, volume, energy, params):
    """J2 with the plastic multiplier computed with 2 mu instead of 3 mu (a classic slip)."""
    K, mu, y0, H = params[0], params[1], params[2], params[3]
    e, wp = 0.0, 0.0
    for i in range(F.shape[0]):
        cs, sn, mean, d1, d2, d3 = hencky_trial(F, state, i)
        q = 2.0 * mu * math.sqrt(1.5 * (d1 * d1 + d2 * d2 + d3 * d3))
        yld = y0 + H * state[i, 4]
        plastic = q > yld
        if plastic:
            dg = (q - yld) / (2.0 * mu + H)  # BUG: 3 mu
            s = 1.0 - 3.0 * mu * dg / q
            d1 *= s
            d2 *= s
            d3 *= s
            wp += volume[i] * dg * (yld + 0.5 * H * dg)
            state[i, 4] += dg
        e += volume[i] * hencky_commit(F, P, sigma, state, i, K, mu, cs, sn, mean, d1, d2, d3,
                                       plastic)
    energy[4] += wp
    return e


@attrs.frozen
class OvershootingJ2(J2LinearHardening):
    name = "planted-overshooting-j2"

    def stress_setup(self, ctx):
        s = super().stress_setup(ctx)
        k = s.kernels[0]
        s.kernels[0] = Kernel("stress", overshooting_return, k.args)
        return s


@njit
def small_strain_stress(F, P, sigma, state, volume, energy, params):
    """Linear elasticity on eps = sym(F) - I (not objective: rotations strain it)."""
    K, mu = params[0], params[1]
    lam = K - 2.0 * mu / 3.0
    e = 0.0
    for i in range(F.shape[0]):
        e00 = F[i, 0, 0] - 1.0
        e11 = F[i, 1, 1] - 1.0
        e01 = 0.5 * (F[i, 0, 1] + F[i, 1, 0])
        ett = F[i, 2, 2] - 1.0
        tr = e00 + e11 + ett
        sigma[i, 0] = P[i, 0, 0] = lam * tr + 2 * mu * e00
        sigma[i, 1] = P[i, 1, 1] = lam * tr + 2 * mu * e11
        sigma[i, 2] = P[i, 0, 1] = P[i, 1, 0] = 2 * mu * e01
        sigma[i, 3] = P[i, 2, 2] = lam * tr + 2 * mu * ett
        w = mu * (e00 ** 2 + e11 ** 2 + ett ** 2 + 2 * e01 ** 2) + 0.5 * lam * tr ** 2
        e += volume[i] * w
    return e


@attrs.frozen
class SmallStrainElastic(Elastic):
    name = "planted-small-strain"

    def stress_setup(self, ctx):
        s = super().stress_setup(ctx)
        s.kernels[0] = Kernel("stress", small_strain_stress, s.kernels[0].args)
        return s


@attrs.frozen
class OverheatingJC(JohnsonCook):
    """Johnson-Cook whose kernel gets twice the Taylor-Quinney factor it reports."""

    name = "planted-overheating-jc"

    def params_array(self):
        p = super().params_array()
        p[4] *= 2.0  # BUG
        return p


# ----------------------------------------------------------------------------- link laws
@njit
def springs(x, X, f, links, table, params):
    """Springs between linked elements. params: [0] bug selector: 0 central |d| - L0 springs,
    1 the j end receives only 99.9 % of the force, 2 the energy is doubled, 3 springs on the
    displacement difference (u_j - u_i), not on the stretch (not objective)."""
    bug = int(params[0])
    e = 0.0
    for l in range(links.shape[0]):
        i = links[l, 0]
        j = links[l, 1]
        k = table[l, 0]
        if bug == 3:
            ux = (x[j, 0] - X[j, 0]) - (x[i, 0] - X[i, 0])
            uy = (x[j, 1] - X[j, 1]) - (x[i, 1] - X[i, 1])
            f[i, 0] += k * ux
            f[i, 1] += k * uy
            f[j, 0] -= k * ux
            f[j, 1] -= k * uy
            e += 0.5 * k * (ux * ux + uy * uy)
            continue
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        dn = d - table[l, 1]
        fn = k * dn / d
        f[i, 0] += fn * dx
        f[i, 1] += fn * dy
        back = 0.999 if bug == 1 else 1.0
        f[j, 0] -= back * fn * dx
        f[j, 1] -= back * fn * dy
        e += (1.0 if bug == 2 else 0.5) * k * dn * dn
    return e


@attrs.frozen
class PlantedSprings(Model):
    kind = "link_law"
    name = "planted-springs"
    bug: int = 0

    def setup(self, ctx):
        lat = ctx.lattice
        X, links = lat.positions, lat.links
        L0 = np.linalg.norm(X[links[:, 1]] - X[links[:, 0]], axis=1)
        kn = link_stiffness(lat, ctx.material.youngs_modulus, 0.25)
        return Setup(arrays={"table": np.column_stack([kn, L0]),
                             "params": np.array([float(self.bug)])},
                     kernels=[Kernel("internal", springs,
                                     ("x", "X", "f", "links", "self.table", "self.params"))])


def failing(model, **options) -> set[str]:
    out = set()
    for check in checks_for(model, **options):
        try:
            check(model)
        except AssertionError:
            out.add(check.name)
    return out


MATERIAL_CASES = [
    (J2LinearHardening(**COPPER, yield_stress=90e6, tangent_modulus=1e8), set()),
    (OvershootingJ2(**COPPER, yield_stress=90e6, tangent_modulus=1e8), {"yield-surface"}),
    (SmallStrainElastic(**COPPER), {"elastic-exact", "objectivity"}),
    (JohnsonCook(**COPPER), set()),
    (OverheatingJC(**COPPER), {"adiabatic-heating"}),
]


@pytest.mark.parametrize("model, expected", MATERIAL_CASES,
                         ids=[m.name for m, _ in MATERIAL_CASES])
def test_material_kit_finds_the_planted_bug(model, expected):
    assert failing(model, max_examples=5) == expected


LINK_CASES = [
    (PlantedSprings(0), set()),
    # a leaky end breaks momentum balance, so translations stop being zero modes as well
    (PlantedSprings(1), {"total-force-zero", "energy-consistency", "symmetric-stiffness",
                         "stable-nu-census"}),
    (PlantedSprings(2), {"energy-consistency"}),
    (PlantedSprings(3), {"rigid-rotation", "stable-nu-census"}),
]


@pytest.mark.parametrize("model, expected", LINK_CASES,
                         ids=["correct", "leaky-end", "doubled-energy", "not-objective"])
def test_link_law_kit_finds_the_planted_bug(model, expected):
    assert failing(model) == expected
