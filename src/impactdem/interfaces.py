"""The contracts between the engine and the models (built-in or third-party).

A *model* is a frozen attrs class whose fields are its parameters (declared with
:func:`impactdem.params.param`). It has a class-level ``kind`` and ``name`` and is registered
through the ``impactdem_register`` hook. At set-up time the engine calls ``model.setup(ctx)``, which
returns a :class:`Setup`: the arrays the model needs (only those: a scene that does not use a
model kind allocates nothing for it) and the numba kernels it contributes to the generated step.

Kernels are module-level ``@numba.njit`` functions. The engine renders one step module per scene
that imports exactly the chosen kernels and calls them with the arrays named in ``Kernel.args``:

``"x"``, ``"X"``, ``"v"``, ``"f"`` (n, 2) current/reference positions, velocities, forces [m, m/s,
N];
``"mass"`` [kg], ``"volume"`` [m^3] (n,); ``"links"`` (n_links, 2) int64; ``"t"``, ``"dt"`` [s]
scalars;
``"F"`` (n, 3, 3) deformation gradient (component 2 is the hoop / out-of-plane stretch), written by
the
strain recovery; ``"strain.ptr"``, ``"strain.idx"``, ``"strain.grad"`` the linear gradient operator
and ``"strain.sign"`` (CSR: for element i, neighbours idx[ptr[i]:ptr[i+1]] with weight vectors
grad[k] and mirror signs, docs/theory.md §4.1); ``"energy"`` (8,) the energy buckets.
A name starting with ``"self."`` is one of the model's own arrays (``Setup.arrays``).

Kernel phases, in the order the step calls them: ``strain`` (recover F), ``stress`` (material
stress update from F, writes ``"P"`` and ``"sigma"``; only when the link law asks for it with
``needs_stress = True``), ``internal`` (link and element forces), ``boundary`` (wall and other
boundary forces), and ``constrain`` (velocity
constraints after each half kick; returns the work done by the constraint).
Force kernels return the potential energy they hold, added to the bucket named by ``energy``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import attrs
import numpy as np

KINDS = ("shape", "lattice", "material", "strain_recovery", "link_law", "failure", "contact",
         "boundary")
KIND_TITLES = {
    "shape": "body shape", "lattice": "lattice", "material": "material",
    "strain_recovery": "strain recovery", "link_law": "link law",
    "failure": "failure criterion", "contact": "contact law", "boundary": "boundary condition",
}
PHASES = ("strain", "stress", "internal", "boundary", "constrain")
ENERGY_BUCKETS = ("kinetic", "elastic", "boundary_potential", "boundary_work", "plastic_work",
                  "dissipated", "spare0", "spare1")


def resolve(prefix: str, name: str) -> str:
    """Full array name of a kernel argument: ``self.X`` of model ``prefix`` is ``prefix.X``."""
    return f"{prefix}.{name[5:]}" if name.startswith("self.") else name


@attrs.frozen
class Kernel:
    """One numba function a model adds to the step, and the arrays it is called with."""

    phase: str = attrs.field(validator=attrs.validators.in_(PHASES))
    function: Callable = attrs.field()
    args: tuple[str, ...] = attrs.field(converter=tuple)
    energy: str = attrs.field(default="elastic", validator=attrs.validators.in_(ENERGY_BUCKETS))

    @property
    def module(self) -> str:
        return getattr(self.function, "py_func", self.function).__module__

    @property
    def name(self) -> str:
        return getattr(self.function, "py_func", self.function).__name__


@attrs.define
class Setup:
    """What a model contributes: its own arrays, its kernels, derived quantities for ``check``."""

    arrays: dict[str, np.ndarray] = attrs.field(factory=dict)
    kernels: list[Kernel] = attrs.field(factory=list)
    shared: dict[str, np.ndarray] = attrs.field(factory=dict)
    derived: dict[str, Any] = attrs.field(factory=dict)
    omega2_bound: float = 0.0
    """Extra (rad/s)^2 the model adds to the largest eigenfrequency (e.g. a penalty wall)."""
    outputs: dict[str, tuple] = attrs.field(factory=dict)
    """Per-element fields written every frame: name -> (array name, column or None, units,
    long_name); the array name is resolved like a kernel argument ("self." allowed)."""


@attrs.define
class LatticeData:
    """Geometry and topology of a lattice in the reference configuration (SI units)."""

    space: str                      # "axisymmetric" or "plane-strain"
    positions: np.ndarray           # (n, 2) element centres [m]; (r, z) or (x, y)
    section_radius: float           # R [m]; link length 2R
    volume: np.ndarray              # (n,) cell volumes [m^3] (ring: 2 pi r A_cell)
    cell_area: np.ndarray           # (n,) cross-section cell area [m^2] (halved at end faces)
    links: np.ndarray               # (n_links, 2) int64, i < j
    faces: dict[str, np.ndarray]    # face name -> element indices
    surface_offset: np.ndarray      # (n,) distance centre -> body end face along axis 1 [m]
    thickness: float = 1.0          # plane strain: out-of-plane thickness [m]
    axis_names: tuple[str, str] = ("r", "z")

    @property
    def n_elements(self) -> int:
        return self.positions.shape[0]

    @property
    def n_links(self) -> int:
        return self.links.shape[0]

    @property
    def axisymmetric(self) -> bool:
        return self.space == "axisymmetric"

    def link_ring_factor(self) -> np.ndarray:
        """Per-link out-of-plane measure [m]: 2 pi r_mid in axisymmetry, thickness in plane
        strain."""
        if self.axisymmetric:
            r = self.positions[:, 0]
            return np.pi * (r[self.links[:, 0]] + r[self.links[:, 1]])
        return np.full(self.n_links, self.thickness)


@attrs.define
class SetupContext:
    """Handed to ``model.setup``: the scene, the lattice, the material and the arrays so far."""

    scene: Any
    lattice: LatticeData
    material: Any
    arrays: dict[str, np.ndarray]
    models: dict[str, Any]
    key: str = ""
    """Scene key of the model being set up (for error messages), e.g. ``boundary.0``."""


class Model:
    """Mixin for model classes (which are frozen attrs classes). Override what applies."""

    kind: ClassVar[str] = ""
    name: ClassVar[str] = ""
    #: (lo, hi]: the Poisson ratios where a force formulation is stable (docs/theory.md §2).
    stable_nu: ClassVar[tuple[float, float]] = (-1.0, 0.5)

    def refuse_unstable_nu(self, scene, why: str) -> None:
        """Raise a ModelError naming ``why`` if the material's nu is outside ``stable_nu``
        (unless the scene sets allow_unstable)."""
        from .errors import ModelError

        nu = scene.material.poisson_ratio
        lo, hi = self.stable_nu
        if not (lo < nu <= hi) and not scene.allow_unstable:
            raise ModelError("material.poisson_ratio",
                             f"link law {self.name!r} {why} (stable for {lo} < nu <= {hi}); use "
                             f"'mls-stress', stable for any nu < 1/2, or set allow_unstable = "
                             f"true to run it anyway", value=nu)

    def validate(self, scene) -> None:
        """Raise :class:`impactdem.errors.ModelError` if this model cannot run ``scene``."""

    def setup(self, ctx: SetupContext) -> Setup:
        return Setup()
