"""Failure criterion ``cohesive``: the max-stress onset with linear softening and a fracture
energy G_c [J/m^2], so that the energy dissipated per unit crack area is G_c whatever the
element size (Hillerborg's fictitious crack, on the links; docs/theory.md §9).

Onset (``tension = "crack"``, the default): a link starts softening when the largest principal
stress of its two elements' mean stress reaches its strength and it lies within 60 degrees of
that direction e1, so that all the links a crack plane cuts (but those nearly along it) start
together; with the normal stress across the link (``"normal"``), the links at 60 degrees to the
load reach the onset only after the others have softened and bridge a crack normal to a link
family meanwhile, and rows beside the crack soften too (docs/validation.md §9.2). Each link owns
a share a_l of the area of the crack that cuts it, normal to e1 at the link's onset:
a_l = (2/sqrt(3)) R w_l |n_l . e1| (w_l the out-of-plane measure), so that the links a straight
crack cuts share exactly its area whatever its direction (``crack_share = "uniform"``:
(sqrt(3)/2) R w_l, exact only for a crack normal to a link family). Softening
works on the link forces, so it needs a link-force law (``elastic``, ``paper``, ``mls-shear``
or a plugin link body); the stress-based ``mls-stress`` carries its stress in the elements and
is refused. The element must be small enough for softening: 2R < 2 E G_c / sigma_t^2 (twice
Hillerborg's characteristic length), else a link snaps back and breaks brittle at the onset
(``check`` prints the limit).
"""

from __future__ import annotations

import attrs
import numpy as np

from ...errors import ModelError
from ...interfaces import Kernel, Setup, SetupContext
from ...params import param, positive
from ..strain.operator import neighbour_csr_links
from .kernels import cohesive_check
from .max_stress import MaxStress, link_area

#: Onset rules of ``Cohesive.tension``; the index is the kernel's code (params[2]).
TENSION_RULES = ("normal", "principal", "crack")


@attrs.frozen
class Cohesive(MaxStress):
    """Max-stress onset, then linear softening of the links with fracture energy G_c."""

    name = "cohesive"

    tension: str = param("crack", doc="onset: crack (default: the largest principal stress "
                         "sigma_1 reaches the strength and the link lies within 60 degrees of its "
                         "direction, i.e. every link the crack plane cuts but those nearly along "
                         "it starts together), normal (the normal stress across the link: the "
                         "links at 60 degrees to the load start late and bridge a crack normal "
                         "to a link family, 1.4-1.6 G_c per unit crack area measured) or "
                         "principal (sigma_1, links within 30 degrees: the 60-degree links never "
                         "start, and the links along the load soften out in a wide zone); "
                         "docs/validation.md §9.2",
                         choices=TENSION_RULES)
    crack_share: str = param("isotropic", doc="a_l, the link's share of the crack area: "
                             "isotropic (default): (2/sqrt(3)) R w_l |n . e1|, e1 the largest "
                             "principal direction at the link's onset, so that the links a "
                             "straight crack cuts share exactly its area whatever its direction; "
                             "uniform: (sqrt(3)/2) R w_l for every link, exact for a crack "
                             "normal to a link family and 13 % short for one along a family",
                             choices=("isotropic", "uniform"))
    fracture_energy: float = param(units="J/m^2", doc="G_c: work of separation per unit crack "
                                   "area (K_IC^2 (1 - nu^2) / E in plane strain)",
                                   validator=positive, kw_only=True)

    @classmethod
    def conformance_examples(cls):
        return [cls(tensile_strength=100e6, compressive_strength=1e9, fracture_energy=50.0)]

    def validate(self, scene) -> None:
        super().validate(scene)
        if getattr(scene.shape, "space", "") == "3d":
            raise ModelError("failure.model", "'cohesive' is written for the 2D lattices (its "
                             "crack-area shares and link geometry are hexagonal); in 3D use "
                             "'max-stress'", value=self.name, allowed=["max-stress"])
        if getattr(scene.link_law, "needs_stress", False):
            raise ModelError("failure.model", f"'cohesive' softens the links, but link law "
                             f"{scene.link_law.name!r} carries the stress in the elements; use "
                             f"a link-force law ('elastic', 'paper', 'mls-shear') or "
                             f"'max-stress'", value=self.name)

    def setup(self, ctx: SetupContext) -> Setup:
        lat, mat = ctx.lattice, ctx.material
        R = lat.section_radius
        strength = self.link_strengths(lat)
        eptr, _, elid = neighbour_csr_links(lat.n_elements, lat.links)
        # per link: energy and normal stretch at the onset, rho_c, the crack-area share a_l
        # ((sqrt(3)/2) R w_l, made isotropic at the onset), the energy it has dissipated [J]
        onset = np.zeros((lat.n_links, 5))
        onset[:, 3] = 0.5 * link_area(lat)
        arrays = {"strength": strength, "eptr": eptr, "elid": elid, "onset": onset,
                  "params": np.array([self.compressive_strength, self.fracture_energy,
                                      float(TENSION_RULES.index(self.tension)),
                                      1.0 if self.crack_share == "isotropic" else 0.0])}
        shared = {"link_scale": np.ones(lat.n_links), "link_e": np.zeros(lat.n_links)}
        kernels = [
            self.virial_kernel(ctx, arrays),
            Kernel("failure", cohesive_check,
                   ("t", "x", "X", "f", "links", "intact", "break_time", "break_mode",
                    "self.sigma", "free", "self.eptr", "self.elid", "self.strength", "link_f",
                    "link_e", "link_scale", "self.onset", "energy", "self.params")),
        ]
        limit = 2.0 * mat.youngs_modulus * self.fracture_energy / self.tensile_strength ** 2
        derived = {"link strength (min/median/max) [Pa]": self.strength_summary(strength),
                   "link length 2R / softening limit 2 E G_c / sigma_t^2": (2.0 * R, limit),
                   "onset / crack share": f"{self.tension} / {self.crack_share}"}
        if 2.0 * R >= limit:
            derived["warning"] = ("links longer than the softening limit snap back: they break "
                                  "brittle at the onset (refine the lattice)")
        return Setup(arrays=arrays, shared=shared, kernels=kernels, derived=derived,
                     state=("onset",))

MODELS = (Cohesive,)
