"""Contact law ``coulomb``: penalty contact between elements with Coulomb friction.

Every element pair that is not joined by an intact link (never linked, or linked and broken)
interacts when the centre distance falls below the contact range 2R (the elements touch); a
pair across a broken link at its rest length if that is shorter, never-linked lattice
neighbours of one fragment at ``neighbour_range`` x 2R (the engine's pair ranges). The
normal penalty is the eq. (1) link stiffness of the pair (series half-links, times the ring
circumference at the contact point in axisymmetry: ring-ring contact acts over the whole
circumference), optionally Hertzian, with a dashpot set by the coefficient of restitution; the
tangential force is an incremental, objective spring capped at mu f_n (Cundall & Strack 1979).
The engine keeps the candidate pairs (cell lists with a skin, engine/neighbours.py) and their
tangential history (docs/theory.md §10).

In axisymmetry a ring also touches itself: a torus of section radius R whose centre comes within
R of the axis overlaps itself through the axis. That self-contact is a frictionless penalty at
r = 0 with the element's own half-link stiffness, acting when r < min(R, r0) (r0 the reference
radius: the axis column lies at sqrt(3) R / 2). Without it a free ring (no links, no stress)
pushed towards the axis crossed r = 0 and the run blew up (docs/theory.md §10.1).
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from ...interfaces import Kernel, Model, Setup, SetupContext
from ...params import in_range, non_negative, param, positive
from ..boundaries import wall_forces
from ..links.elastic import half_link_stiffness, mindlin_ratio
from .kernels import spring_dashpot_coulomb, spring_dashpot_coulomb3

#: Smallest restitution a never-attractive linear spring-dashpot reaches while underdamped
#: (zeta -> 1): e^-2.
MIN_RESTITUTION = math.exp(-2.0)


def restitution_of(zeta: float) -> float:
    """Coefficient of restitution of a linear spring-dashpot whose force is clipped at zero (no
    attraction), 0 <= zeta < 1. The contact ends when k delta + c delta' = 0, at
    omega_d t* = pi - atan2(2 zeta s, 1 - 2 zeta^2), s = sqrt(1 - zeta^2), before the overlap
    closes; then e = -delta'(t*) / v0 = -exp(-zeta theta / s) (cos theta - zeta/s sin theta)
    (docs/theory.md §10). Without the clip it would be exp(-zeta pi / s)."""
    s = math.sqrt(1.0 - zeta * zeta)
    th = math.pi - math.atan2(2.0 * zeta * s, 1.0 - 2.0 * zeta * zeta)
    return -math.exp(-zeta * th / s) * (math.cos(th) - zeta / s * math.sin(th))


def damping_ratio(restitution: float) -> float:
    """zeta giving coefficient of restitution e with the clipped dashpot (bisection on
    :func:`restitution_of`, which decreases monotonically from 1 at zeta = 0)."""
    if restitution >= 1.0:
        return 0.0
    lo, hi = 0.0, 1.0 - 1e-12
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if restitution_of(mid) > restitution:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@attrs.frozen
class CoulombContact(Model):
    """Penalty contact between unlinked elements, restitution damping, Coulomb friction."""

    kind = "contact"
    name = "coulomb"
    #: per-pair tangential spring xi [m]: 3 components (the 2D kernels use the first two)
    history_width = 3

    friction: float = param(0.0, doc="Coulomb friction coefficient mu between elements",
                            validator=non_negative)
    restitution: float = param(1.0, doc="normal coefficient of restitution e of a two-element "
                               "impact; at least e^-2 = 0.1353 (the most a never-attractive "
                               "dashpot can dissipate while underdamped)",
                               validator=in_range(MIN_RESTITUTION, 1.0))
    stiffness_factor: float = param(1.0, doc="normal penalty / eq. (1) series link stiffness",
                                    validator=positive)
    tangential_ratio: float | None = param(None, doc="tangential / normal stiffness; default "
                                           "Mindlin's 2(1 - nu)/(2 - nu)")
    normal: str = param("linear", doc="normal force law", choices=("linear", "hertz"))
    skin: float = param(0.5, units="1", doc="neighbour-list skin as a fraction of R: the list "
                        "is rebuilt when an element has moved skin/2", validator=positive)
    neighbour_range: float = param(1.0, units="1", doc="contact range of two never-linked "
                                   "elements of one fragment that lay within "
                                   "neighbour_distance at the start, / 2R. 1: like any other "
                                   "pair (stops material passing through itself, but stiffens "
                                   "large plastic flow: Taylor bar R_max -22 %); 0.25-0.5 "
                                   "recovers the flow within 2-3 % and lets the lattice invert "
                                   "at 350 m/s (docs/validation.md §9.7)",
                                   validator=in_range(0.05, 1.0))
    neighbour_distance: float = param(6.0, units="1", doc="reference centre distance / 2R "
                                      "within which never-linked elements of one fragment take "
                                      "neighbour_range (farther apart: a surface folding onto "
                                      "its own body, full range)", validator=positive)
    steps_per_contact: float = param(10.0, units="1", doc="time steps a two-element impact "
                                     "lasts at least (lowers the step; 30 for restitution "
                                     "within 1 %, docs/validation.md)", validator=positive)

    @classmethod
    def conformance_examples(cls):
        """Instances the conformance kit runs (impactdem.testing.contact)."""
        return [cls(), cls(friction=0.3, restitution=0.5), cls(friction=0.5, normal="hertz")]

    def cutoff(self, ctx) -> float:
        """Contact range between element centres [m]: the elements touch at 2R."""
        return 2.0 * ctx.lattice.section_radius

    def overlap_for_force(self, arrays: dict, pairs: np.ndarray, force: np.ndarray,
                          rng: np.ndarray) -> np.ndarray:
        """Overlap [m] at which the normal spring of each pair (i, j) of ``pairs`` pushes with
        ``force`` >= 0 [N] at its contact range ``rng`` [m], in the current positions: the
        engine starts the contact of a link broken in compression from the link's force
        (docs/theory.md §10.2). Inverts the kernels' k_n delta (Hertz k_n delta^1.5 /
        sqrt(0.01 rng)), k_n the series of the two half-links times the measure."""
        x, kappa = arrays["x"], arrays["contact.kappa"]
        i, j = pairs[:, 0], pairs[:, 1]
        kn = kappa[i] * kappa[j] / (kappa[i] + kappa[j])
        if x.shape[1] == 2:
            params = arrays["contact.params"]
            kn = kn * (np.pi * (x[i, 0] + x[j, 0]) if params[0] > 0.0 else params[5])
        if self.normal == "hertz":
            return (force * np.sqrt(0.01 * rng) / kn) ** (2.0 / 3.0)
        return force / kn

    def setup(self, ctx: SetupContext) -> Setup:
        lat, mat = ctx.lattice, ctx.material
        three_d = lat.positions.shape[1] == 3
        # per element (bodies may have their own material and R: ctx.material then gives
        # per-element arrays, engine/bodies.MaterialField)
        R = lat.radii()
        if three_d:  # the FCC half-link 2 k_n(L = 2R) [N/m] (docs/theory.md §11.8)
            kappa = self.stiffness_factor * fcc_half_link_stiffness(
                mat.youngs_modulus, mat.poisson_ratio, R)
        else:
            area = 2.0 * math.sqrt(3.0) * R * R
            kappa = self.stiffness_factor * half_link_stiffness(mat.youngs_modulus,
                                                                mat.poisson_ratio, area, R)
        kt = self.tangential_ratio if self.tangential_ratio is not None else \
            mindlin_ratio(mat.poisson_ratio)
        params = np.array([1.0 if lat.axisymmetric else 0.0, self.cutoff(ctx),
                           damping_ratio(self.restitution), self.friction, kt, lat.thickness,
                           1.0 if self.normal == "hertz" else 0.0])
        if three_d:
            measure = 1.0
        elif lat.axisymmetric:
            measure = 2.0 * math.pi * lat.positions[:, 0]
        else:
            measure = lat.thickness
        mass = ctx.arrays["mass"]
        # a pair of equal elements: k = kappa w / 2 on m_eff = m / 2; Hertz at 5 % overlap
        # is stiffer by 1.5 sqrt(5). Central difference is stable for dt < 2/omega; a contact
        # lasting pi/omega_c is resolved by pi / (omega_c dt) = N steps when
        # omega >= 2 sf N omega_c / pi (sf the scene's safety factor)
        stiff = 1.5 * math.sqrt(5.0) if self.normal == "hertz" else 1.0
        omega_c2 = float(np.max(kappa * measure / mass)) * stiff if lat.n_elements else 0.0
        sf = ctx.scene.time.safety_factor if ctx.scene is not None else 0.5
        omega2 = max(omega_c2 * (1.0 + kt),
                     (2.0 * sf * self.steps_per_contact / math.pi) ** 2 * omega_c2)
        kernel = Kernel("contact", spring_dashpot_coulomb3 if three_d else spring_dashpot_coulomb,
                        ("x", "v", "f", "mass", "pairs", "pair_range", "pair_state", "self.kappa",
                         "energy", "self.params", "dt", "pair_schedule"),
                        energy="contact_potential")
        arrays = {"kappa": kappa, "params": params}
        kernels = [kernel]
        if lat.axisymmetric:  # ring self-contact at the axis (module docstring)
            arrays["axis_offset"] = np.minimum(R, lat.positions[:, 0])
            arrays["axis_stiffness"] = kappa * measure
            arrays["axis_params"] = np.array([0.0, 0.0, 1.0, 0.0])
            kernels.append(Kernel("contact", wall_forces,
                                  ("x", "f", "self.axis_offset", "self.axis_stiffness",
                                   "self.axis_params"), energy="contact_potential"))
        return Setup(arrays=arrays, kernels=kernels,
                     omega2_bound=omega2, state=(),
                     derived={"contact range (centre distance) [m]": self.cutoff(ctx),
                              "damping ratio": float(params[2]),
                              "tangential / normal stiffness": kt})


def fcc_half_link_stiffness(E, nu, R):
    """Half of an FCC normal link of length L = 2R [N/m]: 2 k_n = E L / (sqrt(2) (1 - 2 nu))
    = sqrt(2) E R / (1 - 2 nu) (docs/theory.md §11.2, §11.8); two in series give the lattice's
    link k_n. E, nu and R may be per-element arrays."""
    return math.sqrt(2.0) * np.asarray(E) * np.asarray(R) / (1.0 - 2.0 * np.asarray(nu))


MODELS = (CoulombContact,)
