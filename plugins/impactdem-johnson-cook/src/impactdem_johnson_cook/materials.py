"""Materials ``johnson-cook`` and ``cowper-symonds``: viscoplastic J2 with adiabatic heating.

Both use the rate-dependent return map of :mod:`impactdem_johnson_cook.kernel` on the core's
finite-strain Hencky update and write the temperature as an output field. Both satisfy the
material contract (:mod:`impactdem.contracts.material`), so they run with any link law that
takes its stress from the material (``mls-stress``); the ``paper`` and ``mls-shear`` laws, which
only represent linear hardening, refuse them with the reason from :meth:`yield_law` unless the
parameters reduce them to linear hardening.
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from impactdem.contracts.material import Material, YieldLaw
from impactdem.interfaces import Kernel, Setup, SetupContext
from impactdem.models.materials import J2LinearHardening
from impactdem.params import ParamError, finite, in_range, non_negative, param, positive

from .kernel import COWPER_SYMONDS, JOHNSON_COOK, N_STATE, flow_stress, viscoplastic_stress
from .kernel3d import EPS3, N_STATE3, RATE3, TEMP3, viscoplastic_stress3


def _positive_or_inf(inst, attribute, value):
    if not (isinstance(value, int | float) and value > 0):
        raise ParamError(attribute.name, value, "must be a number > 0 (inf: rate independent)")


@attrs.frozen
class _Viscoplastic(Material):
    """Common parameters and set-up of the two laws (elastic constants, heating)."""

    density: float = param(units="kg/m^3", doc="mass density rho", validator=positive)
    youngs_modulus: float = param(units="Pa", doc="Young's modulus E", validator=positive)
    poisson_ratio: float = param(units="1", doc="Poisson's ratio nu",
                                 validator=in_range(-1.0, 0.5, lo_open=True, hi_open=True))

    law = -1

    def law_constants(self) -> tuple[float, ...]:
        raise NotImplementedError

    def _initial_temperature(self) -> float:
        return self.initial_temperature

    def params_array(self) -> np.ndarray:
        """Kernel parameters: K, mu, rho, c_p, beta, law, law constants (kernel.PARAM_NAMES)."""
        return np.array([self.bulk_modulus, self.shear_modulus, self.density,
                         self.heat_capacity, self.taylor_quinney, float(self.law),
                         *self.law_constants()], dtype=np.float64)

    def stress_setup(self, ctx: SetupContext) -> Setup:
        """Element stress from F (phase ``stress``, needs the real ``dt``)."""
        n = ctx.lattice.n_elements
        state = np.zeros((n, N_STATE))
        state[:, 0] = state[:, 1] = state[:, 3] = 1.0
        state[:, 5] = self._initial_temperature()
        kernel = Kernel("stress", viscoplastic_stress,
                        ("F", "P", "sigma", "self.state", "volume", "energy", "self.params",
                         "dt"))
        return Setup(arrays={"state": state, "params": self.params_array()},
                     derived={"quasi-static yield stress at the initial temperature [Pa]":
                              self.flow_stress(0.0, 0.0, self._initial_temperature())},
                     shared={"P": np.zeros((n, 3, 3)), "sigma": np.zeros((n, 4))},
                     kernels=[kernel],
                     outputs={"plastic_strain": ("self.state", 4, "1",
                                                 "equivalent plastic strain"),
                              "temperature": ("self.state", 5, "K", "temperature"),
                              "plastic_strain_rate": ("self.state", 6, "1/s",
                                                      "equivalent plastic strain rate"),
                              "stress": ("sigma", None, "Pa", "Cauchy stress")})

    def stress_setup_3d(self, ctx: SetupContext) -> Setup:
        """3D element stress from the full F (phase ``stress``, needs the real ``dt``;
        kernel3d.py): the same return map on the core's 3D Hencky kinematics."""
        from impactdem.models.materials3d import shared_stress_arrays

        n = ctx.lattice.n_elements
        state = np.zeros((n, N_STATE3))
        state[:, 0] = state[:, 4] = state[:, 8] = 1.0
        state[:, TEMP3] = self._initial_temperature()
        kernel = Kernel("stress", viscoplastic_stress3,
                        ("F", "strain.flag", "P", "sigma", "self.state", "volume", "energy",
                         "self.params", "dt"))
        return Setup(arrays={"state": state, "params": self.params_array()},
                     derived={"quasi-static yield stress at the initial temperature [Pa]":
                              self.flow_stress(0.0, 0.0, self._initial_temperature())},
                     shared=shared_stress_arrays(n), kernels=[kernel], state=("state",),
                     outputs={"plastic_strain": ("self.state", EPS3, "1",
                                                 "equivalent plastic strain"),
                              "temperature": ("self.state", TEMP3, "K", "temperature"),
                              "plastic_strain_rate": ("self.state", RATE3, "1/s",
                                                      "equivalent plastic strain rate")})

    def flow_stress(self, eps_p: float, rate: float, temperature: float) -> float:
        """sigma_y [Pa] at plastic strain eps_p [1], rate [1/s] and temperature [K]."""
        return float(flow_stress(self.law, self.params_array(), eps_p, rate, temperature)[0])

    def yield_stress_after(self, before: np.ndarray, after: np.ndarray, dt: float) -> np.ndarray:
        """Flow stress [Pa] the return map met in the update ``before`` -> ``after`` (states):
        at the new plastic strain, the rate the update recorded (state column 6, 11 in 3D; 0 at
        dt = 0 and in elastic updates) and the start temperature (the staggered scheme). The
        2D (n, 7) and 3D (n, 12) state layouts are both accepted."""
        p = self.params_array()
        e, r, T = (4, 6, 5) if after.shape[1] == N_STATE else (EPS3, RATE3, TEMP3)
        return np.array([flow_stress(self.law, p, a, b, c)[0]
                         for a, b, c in zip(after[:, e], after[:, r], before[:, T], strict=True)])


@attrs.frozen
class JohnsonCook(_Viscoplastic):
    """Johnson-Cook (1983) viscoplastic J2 solid with adiabatic heating:
    sigma_y = (A + B eps_p^n)(1 + C ln(eps_p_dot/eps0_dot))(1 - T*^m), finite strain (Hencky).

    T* = (T - T_room)/(T_melt - T_room) clipped to [0, 1]; the rate factor is 1 below eps0_dot.
    The temperature rises by beta dW_p/(rho c_p) (Taylor-Quinney factor beta; beta = 0 turns
    heating off). Defaults: OFHC copper of Johnson & Cook (1983).
    """

    kind = "material"
    name = "johnson-cook"
    law = JOHNSON_COOK

    A: float = param(90e6, units="Pa", doc="quasi-static yield stress A", validator=positive)
    B: float = param(292e6, units="Pa", doc="hardening modulus B", validator=non_negative)
    n: float = param(0.31, units="1", doc="hardening exponent n", validator=in_range(0.0, 1.0,
                                                                                  lo_open=True))
    C: float = param(0.025, units="1", doc="strain-rate sensitivity C", validator=non_negative)
    reference_strain_rate: float = param(1.0, units="1/s", doc="reference plastic strain rate "
                                         "eps0_dot", validator=positive)
    m: float = param(1.09, units="1", doc="thermal softening exponent m", validator=positive)
    room_temperature: float = param(298.0, units="K", doc="room (reference) temperature T_room",
                                    validator=positive)
    melting_temperature: float = param(1356.0, units="K", doc="melting temperature T_melt",
                                       validator=positive)
    initial_temperature: float | None = param(None, units="K", doc="initial temperature "
                                              "(default T_room)")
    heat_capacity: float = param(383.0, units="J/(kg K)", doc="specific heat capacity c_p",
                                 validator=positive)
    taylor_quinney: float = param(0.9, units="1", doc="Taylor-Quinney factor beta (fraction of "
                                  "plastic work turned into heat; 0: no heating)",
                                  validator=in_range(0.0, 1.0))

    def __attrs_post_init__(self):
        if self.melting_temperature <= self.room_temperature:
            raise ParamError("melting_temperature", self.melting_temperature,
                             "must be above room_temperature")
        if self.initial_temperature is not None:
            finite(self, attrs.fields(type(self)).initial_temperature, self.initial_temperature)
            if not self.initial_temperature < self.melting_temperature:
                raise ParamError("initial_temperature", self.initial_temperature,
                                 "must be below melting_temperature")

    def _initial_temperature(self) -> float:
        t = self.initial_temperature
        return self.room_temperature if t is None else t

    def law_constants(self) -> tuple[float, ...]:
        return (self.A, self.B, self.n, self.C, self.reference_strain_rate, self.m,
                self.room_temperature, self.melting_temperature)

    def yield_law(self) -> YieldLaw:
        theta = self.flow_stress(0.0, 0.0, self._initial_temperature()) / self.A
        if self.C == 0.0 and self.taylor_quinney == 0.0 and self.n == 1.0:
            return YieldLaw.linear(self.A * theta, self.B * theta)
        return YieldLaw.other("Johnson-Cook: power-law hardening, strain-rate and temperature "
                              "dependent", yield_stress=self.A * theta)

    @classmethod
    def conformance_examples(cls):
        """OFHC copper (Johnson & Cook 1983), and a strongly rate-sensitive linear-hardening
        variant starting hot (exercises the rate factor and the thermal softening)."""
        copper = cls(density=8960.0, youngs_modulus=124e9, poisson_ratio=0.34)
        return [copper, attrs.evolve(copper, n=1.0, C=0.1, initial_temperature=700.0)]

    def linear_hardening_limit(self):
        reduced = attrs.evolve(self, C=0.0, n=1.0, taylor_quinney=0.0, initial_temperature=None)
        return reduced, J2LinearHardening(density=self.density,
                                          youngs_modulus=self.youngs_modulus,
                                          poisson_ratio=self.poisson_ratio, yield_stress=self.A,
                                          plastic_modulus=self.B)


@attrs.frozen
class CowperSymonds(_Viscoplastic):
    """Cowper-Symonds viscoplastic J2 solid (LS-DYNA's MAT_PLASTIC_KINEMATIC rate law with
    isotropic hardening): sigma_y = (sigma_0 + H eps_p)(1 + (eps_p_dot/D)^(1/q)), finite strain.

    No thermal softening; the temperature (beta dW_p/(rho c_p)) is an output only. D = inf turns
    the rate dependence off. Defaults: mild steel (D = 40.4 1/s, q = 5, Jones 1989).
    """

    kind = "material"
    name = "cowper-symonds"
    law = COWPER_SYMONDS

    yield_stress: float = param(units="Pa", doc="quasi-static yield stress sigma_0",
                                validator=positive)
    plastic_modulus: float = param(0.0, units="Pa", doc="plastic modulus H (slope against "
                                   "plastic strain)", validator=non_negative)
    D: float = param(40.4, units="1/s", doc="Cowper-Symonds rate constant D (inf: rate "
                     "independent)", validator=_positive_or_inf)
    q: float = param(5.0, units="1", doc="Cowper-Symonds exponent q", validator=positive)
    initial_temperature: float = param(298.0, units="K", doc="initial temperature",
                                       validator=positive)
    heat_capacity: float = param(452.0, units="J/(kg K)", doc="specific heat capacity c_p",
                                 validator=positive)
    taylor_quinney: float = param(0.9, units="1", doc="Taylor-Quinney factor beta",
                                  validator=in_range(0.0, 1.0))

    def law_constants(self) -> tuple[float, ...]:
        return (self.yield_stress, self.plastic_modulus, self.D, self.q)

    def yield_law(self) -> YieldLaw:
        if math.isinf(self.D):
            return YieldLaw.linear(self.yield_stress, self.plastic_modulus)
        return YieldLaw.other("Cowper-Symonds: strain-rate dependent",
                              yield_stress=self.yield_stress)

    @classmethod
    def conformance_examples(cls):
        """Mild steel (Jones 1989: D = 40.4 1/s, q = 5) with linear hardening."""
        return [cls(density=7850.0, youngs_modulus=210e9, poisson_ratio=0.3, yield_stress=250e6,
                    plastic_modulus=1e9)]

    def linear_hardening_limit(self):
        reduced = attrs.evolve(self, D=math.inf, taylor_quinney=0.0)
        return reduced, J2LinearHardening(density=self.density,
                                          youngs_modulus=self.youngs_modulus,
                                          poisson_ratio=self.poisson_ratio,
                                          yield_stress=self.yield_stress,
                                          plastic_modulus=self.plastic_modulus)


MODELS = (JohnsonCook, CowperSymonds)
