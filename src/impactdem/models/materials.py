"""Materials: density and elastic constants (and, for inelastic models, a stress update)."""

from __future__ import annotations

import attrs

from ..interfaces import Model
from ..params import in_range, param, positive


@attrs.frozen
class Elastic(Model):
    """Isotropic linear elastic solid."""

    kind = "material"
    name = "elastic"

    density: float = param(units="kg/m^3", doc="mass density rho", validator=positive)
    youngs_modulus: float = param(units="Pa", doc="Young's modulus E", validator=positive)
    poisson_ratio: float = param(units="1", doc="Poisson's ratio nu",
                                 validator=in_range(-1.0, 0.5, lo_open=True, hi_open=True))

    @property
    def shear_modulus(self) -> float:
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def lame_lambda(self) -> float:
        E, nu = self.youngs_modulus, self.poisson_ratio
        return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))

    @property
    def bulk_modulus(self) -> float:
        return self.youngs_modulus / (3.0 * (1.0 - 2.0 * self.poisson_ratio))

    @property
    def p_wave_speed(self) -> float:
        """c_p = sqrt((lambda + 2 mu)/rho) [m/s]."""
        return ((self.lame_lambda + 2.0 * self.shear_modulus) / self.density) ** 0.5

    @property
    def bar_wave_speed(self) -> float:
        """c_0 = sqrt(E/rho) [m/s]."""
        return (self.youngs_modulus / self.density) ** 0.5

    @property
    def shear_wave_speed(self) -> float:
        return (self.shear_modulus / self.density) ** 0.5
MODELS = (Elastic,)
