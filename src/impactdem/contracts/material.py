"""The material contract: what every ``kind = "material"`` model provides.

A material is a frozen attrs class deriving from :class:`Material`. The engine and the link laws
use only the members listed in :data:`REQUIRED`:

- ``density`` [kg/m^3], ``youngs_modulus`` [Pa], ``poisson_ratio`` [1] (parameters), and the
  derived ``shear_modulus``, ``bulk_modulus``, ``lame_lambda`` [Pa];
- ``p_wave_speed`` [m/s]: the dilatational wave speed used for the lattice time-step estimate;
- ``stress_setup(ctx) -> Setup``: the element stress update, a kernel of phase ``stress`` that
  reads ``F`` and writes ``P`` (first Piola-Kirchhoff) and ``sigma`` (Cauchy), returns the
  stored elastic energy [J] and adds its plastic work to energy bucket 4 (``plastic_work``);
  it may list the scalar ``dt`` [s] in its arguments. ``dt`` is 0 when the engine calibrates
  the time step (the state is restored afterwards): a rate-dependent law must return its
  rate-independent limit there;
- ``yield_law() -> YieldLaw``: what the yield surface is, so formulations that can only
  represent linear isotropic hardening (the ``paper`` and ``mls-shear`` link laws) can refuse
  anything else with the material's own reason instead of guessing.

Optional, for 3D lattices (docs/theory.md §11.5; the link law ``mls-stress-3d`` runs it and
refuses a material without it, naming the material and the method):

- ``stress_setup_3d(ctx) -> Setup``: the element stress update for a full 3 x 3 ``F`` (no
  block structure), kernels of phase ``stress`` that read ``F`` and may read ``strain.flag``
  (elements with flag >= 2 have no strain fit: write P = sigma = 0 there and leave their
  state), ``volume``, ``energy`` and ``dt`` as above, and write the *shared* arrays ``P``
  (n, 3, 3) [Pa] and ``sigma`` (n, 6) [Pa], Cauchy xx, yy, zz, xy, yz, xz
  (:data:`SIGMA3_COMPONENTS`); same energy, plastic-work and ``dt = 0`` rules as
  ``stress_setup``. Declare ``plastic_strain`` (and any other field) in ``outputs``. The
  conformance kit (impactdem.testing.material) checks it when present.

:func:`problems` lists what a class is missing; the registry calls it when a material registers.
"""

from __future__ import annotations

import math

import attrs

from ..errors import ModelError
from ..interfaces import Model

REQUIRED = ("density", "youngs_modulus", "poisson_ratio", "shear_modulus", "bulk_modulus",
            "lame_lambda", "p_wave_speed", "stress_setup", "yield_law")
PARAMETERS = ("density", "youngs_modulus", "poisson_ratio")
METHODS = ("stress_setup", "yield_law")
#: Optional members: the 3D stress update.
OPTIONAL = ("stress_setup_3d",)
#: Components of the 3D Cauchy stress array ``sigma`` (n, 6).
SIGMA3_COMPONENTS = ("xx", "yy", "zz", "xy", "yz", "xz")


def has_3d_update(material) -> bool:
    """Whether ``material`` (instance or class) provides ``stress_setup_3d``."""
    return callable(getattr(material, "stress_setup_3d", None))


@attrs.frozen
class YieldLaw:
    """Answer of :meth:`Material.yield_law`.

    ``kind``: ``"none"`` (never yields), ``"linear"`` (rate-independent J2 with
    sigma_y = yield_stress + plastic_modulus * eps_p) or ``"other"`` (any other law:
    ``reason`` says what it is, e.g. rate- or temperature-dependent).
    """

    kind: str = attrs.field(validator=attrs.validators.in_(("none", "linear", "other")))
    yield_stress: float = math.inf
    """Initial uniaxial yield stress [Pa] (``linear``; for ``other``, the quasi-static
    room-temperature value, for information only)."""
    plastic_modulus: float = 0.0
    """Slope of the yield stress against equivalent plastic strain H [Pa] (``linear``)."""
    reason: str = ""

    @classmethod
    def elastic(cls) -> YieldLaw:
        return cls("none")

    @classmethod
    def linear(cls, yield_stress: float, plastic_modulus: float) -> YieldLaw:
        return cls("linear", float(yield_stress), float(plastic_modulus))

    @classmethod
    def other(cls, reason: str, yield_stress: float = math.inf) -> YieldLaw:
        return cls("other", float(yield_stress), 0.0, reason)

    @property
    def yields(self) -> bool:
        return self.kind != "none"

    def linear_parameters(self) -> tuple[float, float] | None:
        """(yield stress, H) [Pa] for ``none`` (inf, 0) and ``linear``; None for ``other``."""
        if self.kind == "none":
            return math.inf, 0.0
        if self.kind == "linear":
            return self.yield_stress, self.plastic_modulus
        return None


class Material(Model):
    """Base class of every material (see the module docstring for the contract)."""

    kind = "material"

    # annotations only: subclasses declare the parameters as attrs fields
    density: float
    youngs_modulus: float
    poisson_ratio: float

    @property
    def shear_modulus(self) -> float:
        """mu = E / (2 (1 + nu)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def lame_lambda(self) -> float:
        """lambda = E nu / ((1 + nu)(1 - 2 nu)) [Pa]."""
        E, nu = self.youngs_modulus, self.poisson_ratio
        return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))

    @property
    def bulk_modulus(self) -> float:
        """K = E / (3 (1 - 2 nu)) [Pa]."""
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
        """c_s = sqrt(mu/rho) [m/s]."""
        return (self.shear_modulus / self.density) ** 0.5

    def stress_setup(self, ctx):  # pragma: no cover - contract
        """The element stress update (phase ``stress``); see the module docstring."""
        raise NotImplementedError

    def yield_law(self) -> YieldLaw:  # pragma: no cover - contract
        raise NotImplementedError

    def yield_parameters(self) -> tuple[float, float]:
        """Legacy form of :meth:`yield_law` read by the ``paper`` and ``mls-shear`` link laws:
        (initial yield stress, plastic modulus H) [Pa], 1e300 (``INF_YIELD``) if it never
        yields. A law that is not linear hardening raises a :class:`ModelError` with its
        reason, so those formulations refuse it instead of running it as elastic."""
        law = self.yield_law()
        lin = law.linear_parameters()
        if lin is None:
            raise ModelError("material.model", f"material {self.name!r} is not a linear "
                             f"isotropic-hardening law ({law.reason}); this link law can only "
                             f"represent yield stress + H eps_p: use link_law 'mls-stress', "
                             f"which takes the stress from the material", value=self.name)
        return (1e300 if math.isinf(lin[0]) else lin[0]), lin[1]

    def linear_hardening_limit(self):
        """Optional, for rate- or temperature-dependent laws: ``(reduced, equivalent)``, this
        material reduced to rate-independent isothermal linear hardening (e.g. C = 0, n = 1, no
        heating) and the built-in material whose stress path it must then reproduce; None if the
        law has no such limit. Used by the conformance kit."""
        return None


def problems(cls: type) -> list[str]:
    """What ``cls`` lacks to be a material; empty if it satisfies the contract."""
    out = []
    name = getattr(cls, "__name__", repr(cls))
    if getattr(cls, "kind", None) != "material":
        out.append(f"{name}: kind is {getattr(cls, 'kind', None)!r}, not 'material'")
    if not isinstance(cls, type) or not attrs.has(cls):
        out.append(f"{name}: a material must be an attrs class")
        return out
    fields = attrs.fields_dict(cls)
    for p in PARAMETERS:
        if p not in fields and not isinstance(getattr(cls, p, None), property):
            out.append(f"{name}: missing parameter {p!r} (an attrs field)")
    for p in REQUIRED:
        if p in PARAMETERS or p in METHODS:
            continue
        if p not in fields and not hasattr(cls, p):
            out.append(f"{name}: missing property {p!r}")
    for m in METHODS:
        fn = getattr(cls, m, None)
        if not callable(fn):
            out.append(f"{name}: missing method {m}()")
        elif fn is getattr(Material, m):
            out.append(f"{name}: {m}() is not implemented (only the contract's stub)")
    for m in OPTIONAL:
        if hasattr(cls, m) and not callable(getattr(cls, m)):
            out.append(f"{name}: {m} must be a method {m}(ctx) -> Setup")
    return out
