"""Failure criterion ``max-stress``: the paper's maximum tensile / maximum compressive stress.

A link breaks in tension when the normal stress across it exceeds its tensile strength; in
compression (paper: the element's minimum principal stress below -sigma_c) an element loses all
its links. The normal stress across link l is n . ½(sigma_i + sigma_j) . n (n the current link
direction). For the stress-based formulations (``mls-stress``) sigma is the elements' Cauchy
stress; for link-force laws (``elastic``, ``paper``, ``mls-shear``, plugins with link bodies) it is
the virial stress of the element's links, which is the continuum stress for an affine deformation
(docs/theory.md §9). physics.md §1.6 suggests f_n / A_ij with the hexagon face 2R/sqrt(3): on the
regular lattice in uniaxial stress that fails at 0.67-0.93 sigma_t depending on nu and on the
space (measured), because the shear springs carry part of the load; the virial does not.

Strength scatter: Weibull-distributed link strengths, sigma_l = sigma_t (V0/V_l)^(1/m)
(-ln U_l)^(1/m) with U_l uniform (seeded), V_l = A_l L the link's volume and V0 the reference
volume (default: the mean link volume): sigma_t is the characteristic strength (63 % failure
probability) at V0, and smaller links are stronger (weakest-link size effect).

3D (FCC lattice; docs/theory.md §11.7, kernels3d.py): the same rules on the full 3 x 3 stress
(xx, yy, zz, xy, yz, xz): the link law's Cauchy stress for stress-based laws
(``mls-stress-3d``: its ``stress_array``), else the 3D virial stress of the links (``paper-3d``;
a cell halved by planar faces reads its mirror-completed star). The principal rule takes links
within 45 degrees of the largest principal direction: FCC's six link axes <110> cover every
direction within 45 degrees (<100> is at exactly 45 degrees of four of them; <111> at 35.3
degrees of three), so a smaller cone leaves directions with no link to break. Link areas
A_l = 2 sqrt(2) R^2 w_l. Hoop cracking is axisymmetric only (off in 3D).
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from ...engine.schedule import pack_link_schedule
from ...errors import ModelError
from ...interfaces import Kernel, Model, Setup, SetupContext
from ...params import non_negative, param, positive
from ..strain.operator import neighbour_csr_links
from .kernels import (
    COMPRESSION,
    TENSION,
    element_stress_check,
    hoop_crack_check,
    hoop_crack_onset,
    virial_stress,
)
from .kernels3d import element_stress_check3, virial_stress3
from .virial3d import surface_correction


def is_3d(lattice) -> bool:
    """A 3D (FCC) lattice: positions with three components."""
    return lattice.positions.shape[1] == 3


def link_area(lattice) -> np.ndarray:
    """A_l = (V_cell / L) w_l [m^2]: each link's share of a cross-section normal to it (one link
    of each family per cell, so a family's links fill the body once: sum A_l L over a family
    is the body's volume). Hexagonal: V_cell / L = 2 sqrt(3) R^2 / 2R = sqrt(3) R per unit of
    the out-of-plane measure w_l; FCC: 4 sqrt(2) R^3 / 2R = 2 sqrt(2) R^2, w_l the link weight
    (1/2 in a planar face; docs/theory.md §11.7)."""
    R = lattice.section_radius
    if is_3d(lattice):
        w = getattr(lattice, "link_weight", None)
        w = np.ones(lattice.n_links) if w is None else np.asarray(w, dtype=float)
        return 2.0 * math.sqrt(2.0) * R * R * w
    return math.sqrt(3.0) * R * lattice.link_ring_factor()


def halved_axes(lattice) -> np.ndarray:
    """(n,) int64 bit masks of a 3D lattice: bit a set for a cell cut through its centre by a
    planar face normal to axis a (the lattice's surface offset along a is zero there)."""
    off = getattr(lattice, "surface_offsets", None)
    if off is None:
        return np.zeros(lattice.n_elements, dtype=np.int64)
    cut = np.asarray(off) == 0.0
    return (cut * (1 << np.arange(3))).sum(axis=1).astype(np.int64)


def weibull_strengths(scale: float, modulus: float, volume: np.ndarray, reference_volume: float,
                      seed: int) -> np.ndarray:
    """Link strengths [Pa]: ``scale`` everywhere for modulus 0, else Weibull (see module doc)."""
    if modulus <= 0.0:
        return np.full(volume.shape, float(scale))
    u = np.random.default_rng(seed).random(volume.shape)
    return scale * (reference_volume / volume) ** (1.0 / modulus) \
        * (-np.log1p(-u)) ** (1.0 / modulus)


@attrs.frozen
class MaxStress(Model):
    """Maximum tensile (links) / maximum compressive (elements) stress criterion."""

    kind = "failure"
    name = "max-stress"
    modes = {TENSION: "tension", COMPRESSION: "compression"}

    tensile_strength: float = param(units="Pa", doc="sigma_t: a link breaks when the normal "
                                    "stress across it exceeds this", validator=positive)
    compressive_strength: float = param(units="Pa", doc="sigma_c: an element whose smallest "
                                        "principal stress is below -sigma_c loses its links",
                                        validator=positive)
    weibull_modulus: float = param(0.0, units="1", doc="Weibull modulus m of the link "
                                   "strengths; 0: every link has sigma_t", validator=non_negative)
    reference_volume: float = param(0.0, units="m^3", doc="V0 of the Weibull scaling; 0: the "
                                    "mean link volume of this lattice, so every resolution "
                                    "draws the same per-link distribution and a finer lattice "
                                    "is weaker (more links); set a fixed V0 for strengths "
                                    "consistent across resolutions (weakest-link size effect)",
                                    validator=non_negative)
    seed: int = param(0, doc="random seed of the strength scatter")
    tension: str = param("principal", doc="principal: a link breaks when the largest principal "
                         "stress exceeds its strength and it lies within 30 degrees (3D: 45) of "
                         "that direction (isotropic); normal: when the normal stress across it "
                         "does (the paper's link criterion; up to 25 % stronger between link "
                         "families, 2x along a cube axis in 3D)", choices=("principal", "normal"))
    hoop_cracking: bool = param(True, doc="axisymmetry, stress-based link laws: a ring whose "
                                "hoop stress exceeds sigma_t cracks along its meridians "
                                "(smeared: no hoop tension from then on)")

    @classmethod
    def conformance_examples(cls):
        """Instances the conformance kit runs (impactdem.testing.failure)."""
        return [cls(tensile_strength=100e6, compressive_strength=1e9),
                cls(tensile_strength=100e6, compressive_strength=1e9, tension="normal")]

    def validate(self, scene) -> None:
        if self.compressive_strength < self.tensile_strength:
            raise ModelError("failure.compressive_strength", "must not be below "
                             "tensile_strength (brittle solids are stronger in compression)",
                             value=self.compressive_strength)

    def link_strengths(self, lattice) -> np.ndarray:
        """Per-link tensile strengths [Pa] (Weibull-scaled by the link volumes A_l 2R)."""
        volume = link_area(lattice) * 2.0 * lattice.section_radius
        v0 = self.reference_volume or (float(volume.mean()) if volume.size else 1.0)
        return weibull_strengths(self.tensile_strength, self.weibull_modulus, volume, v0,
                                 self.seed)

    @staticmethod
    def virial_kernel(ctx: SetupContext, arrays: dict) -> Kernel:
        """The failure-phase kernel that writes the virial stress of the links into the model's
        ``sigma`` (link-force laws); adds the arrays it needs to ``arrays``."""
        lat, mat = ctx.lattice, ctx.material
        arrays["sigma"] = np.zeros((lat.n_elements, 4))
        arrays["virial"] = np.array([mat.lame_lambda, mat.shear_modulus,
                                     1.0 if lat.axisymmetric else 0.0])
        if "F" not in ctx.arrays:  # plane strain without a strain recovery: F unused
            arrays["F"] = np.tile(np.eye(3), (1, 1, 1))
        F = "F" if "F" in ctx.arrays else "self.F"
        # the links' race-free schedule (the list is fixed: made once)
        arrays["virial_schedule"] = pack_link_schedule(np.ascontiguousarray(lat.links))
        return Kernel("failure", virial_stress, ("x", "X", "links", "intact", "link_f",
                                                 "volume", F, "self.sigma", "self.virial",
                                                 "self.virial_schedule"))

    @staticmethod
    def strength_summary(strength: np.ndarray) -> tuple:
        if not strength.size:
            return 0.0, 0.0, 0.0
        return float(strength.min()), float(np.median(strength)), float(strength.max())

    @staticmethod
    def element_stress_3d(ctx: SetupContext, arrays: dict) -> tuple[str, list, str]:
        """(sigma array name, kernels, what it is) of a 3D scene: for a stress-based link law
        (``stress_based``, e.g. ``mls-stress-3d``) the element Cauchy stress (n, 6) it names in
        ``stress_array``; else the virial stress of the links, written by a failure-phase kernel
        into the model's own ``sigma`` (``paper-3d`` and other link-force laws)."""
        lat = ctx.lattice
        law = ctx.models.get("link_law")
        if getattr(law, "stress_based", False):
            name = getattr(law, "stress_array", None)
            sigma = ctx.arrays.get(name) if name else None
            if sigma is None or sigma.shape != (lat.n_elements, 6):
                raise ModelError("failure.model", f"'max-stress' in 3D reads the element "
                                 f"Cauchy stress (n, 6: xx, yy, zz, xy, yz, xz) that a "
                                 f"stress-based link law names in stress_array, and link law "
                                 f"{law.name!r} provides none", value="max-stress")
            return name, [], "element Cauchy stresses (3D)"
        arrays["sigma"] = np.zeros((lat.n_elements, 6))
        arrays["halved"] = halved = halved_axes(lat)
        affine = getattr(law, "affine_link_forces", None)
        what = "virial stress of the links (3D)"
        if affine is not None:  # curved-surface cells read a uniform strain as the bulk does
            arrays["T"], arrays["use_T"], n_fixed = surface_correction(ctx, affine, halved)
            what += f", {n_fixed} surface cells corrected for their partial stars"
        else:
            arrays["T"], arrays["use_T"] = np.zeros((1, 6, 6)), np.zeros(lat.n_elements,
                                                                          dtype=np.int64)
            what += " (the link law gives no affine_link_forces: surface cells uncorrected)"
        arrays["virial_schedule"] = pack_link_schedule(np.ascontiguousarray(lat.links))
        kernel = Kernel("failure", virial_stress3, ("x", "links", "intact", "link_f", "volume",
                                                    "self.halved", "self.T", "self.use_T",
                                                    "self.sigma", "self.virial_schedule"))
        return "self.sigma", [kernel], what

    def setup(self, ctx: SetupContext) -> Setup:
        lat = ctx.lattice
        if is_3d(lat):
            return self.setup_3d(ctx)
        strength = self.link_strengths(lat)
        params = np.array([self.compressive_strength, 1.0 / ctx.material.youngs_modulus,
                           1.0 if self.tension == "principal" else 0.0])
        stress_based = getattr(ctx.models.get("link_law"), "needs_stress", False)
        eptr, _, elid = neighbour_csr_links(lat.n_elements, lat.links)
        arrays = {"strength": strength, "params": params, "eptr": eptr, "elid": elid}
        kernels = []
        sigma = "sigma"
        if not stress_based:
            kernels.append(self.virial_kernel(ctx, arrays))
            sigma = "self.sigma"
        hoop = stress_based and lat.axisymmetric and self.hoop_cracking
        if hoop:
            mat = ctx.material
            arrays["hoop"] = np.array([self.tensile_strength,
                                       mat.lame_lambda + 2.0 * mat.shear_modulus,
                                       mat.lame_lambda])
            kernels.append(Kernel("stress", hoop_crack_check,
                                  ("sigma", "free", "F", "P", "volume", "hoop_crack",
                                   "hoop_time", "self.hoop")))
            kernels.append(Kernel("failure", hoop_crack_onset,
                                  ("t", "sigma", "free", "hoop_time", "self.hoop")))
        kernels.append(Kernel("failure", element_stress_check,
                              ("t", "x", "X", "links", "intact", "break_time", "break_mode", sigma,
                               "free", "self.eptr", "self.elid", "self.strength",
                               "self.params")))
        derived = {"link strength (min/median/max) [Pa]": self.strength_summary(strength),
                   "criterion": "element stresses" if stress_based
                   else "virial stress of the links",
                   "hoop cracking": "smeared (stress-based law, axisymmetry)" if hoop else "off"}
        return Setup(arrays=arrays, kernels=kernels, derived=derived, state=())

    def setup_3d(self, ctx: SetupContext) -> Setup:
        """FCC lattice: the same criterion on the full 3 x 3 stress (kernels3d.py); hoop
        cracking has no meaning (a 3D body opens its own meridional cracks)."""
        lat = ctx.lattice
        strength = self.link_strengths(lat)
        params = np.array([self.compressive_strength, 1.0 / ctx.material.youngs_modulus,
                           1.0 if self.tension == "principal" else 0.0])
        eptr, _, elid = neighbour_csr_links(lat.n_elements, lat.links)
        arrays = {"strength": strength, "params": params, "eptr": eptr, "elid": elid}
        sigma, kernels, what = self.element_stress_3d(ctx, arrays)
        kernels.append(Kernel("failure", element_stress_check3,
                              ("t", "x", "X", "links", "intact", "break_time", "break_mode",
                               sigma, "free", "self.eptr", "self.elid", "self.strength",
                               "self.params")))
        derived = {"link strength (min/median/max) [Pa]": self.strength_summary(strength),
                   "criterion": what,
                   "tension": "largest principal stress, links within 45 degrees of its "
                   "direction" if self.tension == "principal" else "normal stress across the "
                   "link (2 sigma_t along a cube axis: no link lies along <100>)",
                   "hoop cracking": "off (3D)"}
        return Setup(arrays=arrays, kernels=kernels, derived=derived, state=())


MODELS = (MaxStress,)
