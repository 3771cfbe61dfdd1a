"""Materials: density and elastic constants and the finite-strain Hencky/J2 stress update.

Both satisfy the material contract (:mod:`impactdem.contracts.material`).
"""

from __future__ import annotations

import attrs
import numpy as np

from ..contracts.material import Material, YieldLaw
from ..interfaces import Kernel, Setup, SetupContext
from ..params import ParamError, in_range, param, positive
from .j2_blocks import j2_hencky_stress
from .plasticity import INF_YIELD


@attrs.frozen
class Elastic(Material):
    """Isotropic (Hencky) elastic solid."""

    kind = "material"
    name = "elastic"

    density: float = param(units="kg/m^3", doc="mass density rho", validator=positive)
    youngs_modulus: float = param(units="Pa", doc="Young's modulus E", validator=positive)
    poisson_ratio: float = param(units="1", doc="Poisson's ratio nu",
                                 validator=in_range(-1.0, 0.5, lo_open=True, hi_open=True))

    def yield_law(self) -> YieldLaw:
        return YieldLaw.elastic()

    def stress_setup(self, ctx: SetupContext) -> Setup:
        """Element stress from F (phase ``stress``): Hencky hyperelasticity + J2 return."""
        n = ctx.lattice.n_elements
        state = np.zeros((n, 5))
        state[:, :4] = 1.0
        state[:, 2] = 0.0
        y0, H = self.yield_parameters()
        params = np.array([self.bulk_modulus, self.shear_modulus, y0, H])
        kernel = Kernel("stress", j2_hencky_stress,
                        ("F", "P", "sigma", "self.state", "volume", "energy", "self.params"))
        derived = {"yield stress / plastic modulus H [Pa]": (y0, H)} if y0 < INF_YIELD else {}
        return Setup(arrays={"state": state, "params": params}, derived=derived,
                     shared={"P": np.zeros((n, 3, 3)), "sigma": np.zeros((n, 4))},
                     kernels=[kernel],
                     outputs={"plastic_strain": ("self.state", 4, "1",
                                                 "equivalent plastic strain"),
                              "stress": ("sigma", None, "Pa", "Cauchy stress")})

    def stress_setup_3d(self, ctx: SetupContext) -> Setup:
        """3D element stress from the full F: neo-Hookean, Hencky J2 if it yields
        (models/materials3d.py)."""
        from .materials3d import builtin_stress_setup_3d

        return builtin_stress_setup_3d(self, ctx)


def _tangent_below_E(inst, attribute, value):
    if value is not None and value >= inst.youngs_modulus:
        raise ParamError(attribute.name, value, "must be below youngs_modulus")


@attrs.frozen
class J2LinearHardening(Elastic):
    """Von Mises (J2) elastoplastic solid with linear isotropic hardening, finite strain.

    Give the hardening as ``tangent_modulus`` E_t (slope of the uniaxial stress-strain curve) or
    ``plastic_modulus`` H (slope against plastic strain); H = E E_t / (E - E_t).
    """

    name = "j2-linear-hardening"

    yield_stress: float = param(units="Pa", doc="initial uniaxial yield stress", validator=positive)
    tangent_modulus: float | None = param(None, units="Pa", doc="tangent modulus E_t",
                                          validator=[_tangent_below_E])
    plastic_modulus: float | None = param(None, units="Pa",
                                          doc="plastic modulus H (instead of E_t)")

    def __attrs_post_init__(self):
        if self.tangent_modulus is not None and self.plastic_modulus is not None:
            raise ParamError("plastic_modulus", self.plastic_modulus,
                             "give tangent_modulus or plastic_modulus, not both")
        if self.plastic_modulus is not None and self.plastic_modulus < 0:
            raise ParamError("plastic_modulus", self.plastic_modulus, "must be >= 0")

    @property
    def hardening_modulus(self) -> float:
        if self.plastic_modulus is not None:
            return float(self.plastic_modulus)
        if self.tangent_modulus is not None:
            E, Et = self.youngs_modulus, self.tangent_modulus
            return E * Et / (E - Et)
        return 0.0

    def yield_law(self) -> YieldLaw:
        return YieldLaw.linear(self.yield_stress, self.hardening_modulus)

    @classmethod
    def conformance_examples(cls):
        """Instances the conformance kit runs on: perfect plasticity and the Taylor-bar copper."""
        return [cls(density=8960.0, youngs_modulus=124e9, poisson_ratio=0.34, yield_stress=90e6),
                cls(density=8930.0, youngs_modulus=117e9, poisson_ratio=0.35, yield_stress=400e6,
                    tangent_modulus=100e6)]


MODELS = (Elastic, J2LinearHardening)
