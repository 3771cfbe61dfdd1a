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
``"pair_schedule"`` (force phases other than ``link``) is not an array but the race-free
schedule of the contact pairs, ``schedule.link_schedule(pairs)``, made by the step once per
chunk: a contact law runs its pairs chunk by chunk, colour by colour, and its ``_parallel``
variant runs the chunks of a colour on the threads (models/contact/kernels.py).

Kernel phases, in the order the step calls them: ``strain`` (recover F), ``stress`` (material
stress update from F, writes ``"P"`` and ``"sigma"``; only when the link law asks for it with
``needs_stress = True``), ``internal`` (link and element forces), ``boundary`` (wall and other
boundary forces), and ``constrain`` (velocity
constraints after each half kick; returns the work done by the constraint).
Force kernels return the potential energy they hold, added to the bucket named by ``energy``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any, ClassVar

import attrs
import numpy as np


@attrs.frozen
class KindSpec:
    """One model kind: the single record from which the registry, the scene loader, the ``Scene``
    fields, the simulation's model list and the resolved-scene writer are all derived."""

    kind: str
    """registry namespace, e.g. ``link_law``"""
    section: str
    """scene section, e.g. ``link_law`` (``body`` for the shape)"""
    title: str
    selector: str = "model"
    """key of the section that names the model"""
    default: str | None = ""
    """default model name; ``""``: optional (absent means not used); None: required"""
    many: bool = False
    """an array of tables (``[[boundary]]``)"""
    contract: str = ""
    """``module:function`` returning the problems of a class against the kind's contract"""

    def problems(self, cls) -> list[str]:
        from .contracts import attrs_model_problems

        out = attrs_model_problems(cls)
        if self.contract:
            module, func = self.contract.split(":")
            out += getattr(importlib.import_module(module), func)(cls)
        return out


_C = "impactdem.contracts."
#: The model kinds, in the order the step calls their kernels.
KIND_TABLE: tuple[KindSpec, ...] = (
    KindSpec("shape", "body", "body shape", "shape", None, contract=_C + "geometry:shape_problems"),
    KindSpec("lattice", "lattice", "lattice", default="hexagonal",
             contract=_C + "geometry:lattice_problems"),
    KindSpec("material", "material", "material", default=None,
             contract=_C + "material:problems"),
    KindSpec("strain_recovery", "strain_recovery", "strain recovery",
             contract=_C + "mechanics:strain_recovery_problems"),
    KindSpec("link_law", "link_law", "link law", default="mls-stress",
             contract=_C + "mechanics:link_law_problems"),
    KindSpec("failure", "failure", "failure criterion", contract=_C + "mechanics:failure_problems"),
    KindSpec("contact", "contact", "contact law", contract=_C + "mechanics:contact_problems"),
    KindSpec("body_force", "body_force", "body force", many=True,
             contract=_C + "mechanics:body_force_problems"),
    KindSpec("boundary", "boundary", "boundary condition", many=True,
             contract=_C + "mechanics:boundary_problems"),
)
KIND_SPECS = {k.kind: k for k in KIND_TABLE}
KINDS = tuple(k.kind for k in KIND_TABLE)
KIND_TITLES = {k.kind: k.title for k in KIND_TABLE}
#: Kernel phases in call order. ``link`` kernels are per-link *bodies*: the engine writes the loop
#: over the (intact) links around them (docs/theory.md §9).
PHASES = ("strain", "stress", "free", "link", "internal", "boundary", "contact", "failure",
          "constrain")
ENERGY_BUCKETS = ("kinetic", "elastic", "boundary_potential", "boundary_work", "plastic_work",
                  "dissipated", "fracture", "friction", "contact_potential")
#: Buckets that count as potential energy held now (the rest are accumulated work/dissipation).
POTENTIAL_BUCKETS = ("elastic", "boundary_potential", "contact_potential")


def resolve(prefix: str, name: str) -> str:
    """Full array name of a kernel argument: ``self.X`` of model ``prefix`` is ``prefix.X``."""
    return f"{prefix}.{name[5:]}" if name.startswith("self.") else name


class _Function:
    """The module and name of a ``function`` attribute (a numba dispatcher or a plain one):
    what the code generator imports."""

    __slots__ = ()

    @property
    def module(self) -> str:
        return getattr(self.function, "py_func", self.function).__module__

    @property
    def name(self) -> str:
        return getattr(self.function, "py_func", self.function).__name__


@attrs.frozen
class PairPass(_Function):
    """What a blockwise link law reads from, or adds into, the two elements of each link
    (``Kernel.gather``, ``Kernel.scatter``): an inline numba function and the number of values
    it returns or takes."""

    function: Callable = attrs.field()
    width: int = attrs.field(validator=attrs.validators.ge(1))


@attrs.frozen
class Kernel(_Function):
    """One numba function a model adds to the step, and the arrays it is called with."""

    phase: str = attrs.field(validator=attrs.validators.in_(PHASES))
    function: Callable = attrs.field()
    args: tuple[str, ...] = attrs.field(converter=tuple)
    energy: str = attrs.field(default="elastic", validator=attrs.validators.in_(ENERGY_BUCKETS))
    zero: tuple[str, ...] = attrs.field(default=(), converter=tuple)
    """(``link`` phase) arrays the loop sets to zero before the first link (accumulators)"""
    fastmath: bool = False
    """(``link`` phase) compile the loop with fastmath (nsz, arcp, contract, reassoc; never
    nnan/ninf, so NaN still reaches the health check)"""
    blockwise: bool = False
    """(``link`` phase) the body only reads its arrays at ``l`` (no gathers through i, j) and
    writes nothing: the engine then evaluates it in blocks of links, in a pass of its own that
    LLVM vectorises (packed square roots and divisions), broken links included (their results
    are dropped); bit-identical to the per-link loop (to round-off with ``fastmath``;
    docs/performance.md, "The link loop in three passes")"""
    gather: PairPass | None = None
    """(``link`` phase) what the body needs from the link's elements: ``gather(i, j, *args) ->
    (g_1, ..., g_width)``, called before the body (in pass 1 when blockwise), whose values the
    body gets after ``d``. Lets a law that reads element arrays (Mode H's F) run blockwise."""
    scatter: PairPass | None = None
    """(``link`` phase) what the body adds into element arrays: the body returns ``width``
    more values after the energy, and ``scatter(i, j, s_1, ..., s_width, *args)`` adds them
    (in pass 3 when blockwise: intact links only, in link order; not scaled by softening)"""
    scope: str = ""
    """Body group the kernel acts on (set by the engine when bodies have their own models,
    engine/bodies.py; models leave it empty)"""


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
    state: tuple[str, ...] | None = None
    """Names of the model's own arrays that change during a run (plastic variables, histories);
    the others are constants set up once. None: all of them (the safe default for restarts)."""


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
    body: np.ndarray | None = None  # (n,) int64 body index of every element (None: one body)
    body_names: tuple[str, ...] = ()
    #: (n,) section radius of every element [m] when the bodies have their own resolution
    #: (``section_radius`` is then the smallest); None: every element has ``section_radius``
    element_radius: np.ndarray | None = None
    #: the bodies' own lattices (local element and link indices), in order, when the scene
    #: joined several (``shape = "bodies"``); their elements and links are contiguous here
    parts: tuple = ()

    @property
    def n_elements(self) -> int:
        return self.positions.shape[0]

    @property
    def n_links(self) -> int:
        return self.links.shape[0]

    @property
    def axisymmetric(self) -> bool:
        return self.space == "axisymmetric"

    def radii(self) -> np.ndarray:
        """(n,) section radius of every element [m]."""
        if self.element_radius is not None:
            return self.element_radius
        return np.full(self.n_elements, self.section_radius)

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
    #: Link laws: whether rigid rotation is force-free (the conformance kit checks it).
    objective: ClassVar[bool] = True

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
