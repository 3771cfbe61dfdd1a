"""Body shapes: what region of space the lattice fills (SI units)."""

from __future__ import annotations

import attrs

from ..interfaces import Model
from ..params import finite, param, positive


@attrs.frozen
class Cylinder(Model):
    """Solid cylinder about the z axis, modelled axisymmetrically with ring elements."""

    kind = "shape"
    name = "cylinder"
    space = "axisymmetric"

    radius: float = param(units="m", doc="cylinder radius", validator=positive)
    length: float = param(units="m", doc="cylinder length along z", validator=positive)
    base: float = param(0.0, units="m", doc="z of the bottom end face", validator=finite)

    @property
    def extent(self) -> tuple[float, float]:
        """(across, along): the size the lattice must fill in (r, z)."""
        return self.radius, self.length

    @property
    def origin(self) -> tuple[float, float]:
        return 0.0, self.base


@attrs.frozen
class Rectangle(Model):
    """Rectangle in the (x, y) plane, modelled in plane strain with a unit-free thickness."""

    kind = "shape"
    name = "rectangle"
    space = "plane-strain"

    width: float = param(units="m", doc="size along x", validator=positive)
    height: float = param(units="m", doc="size along y", validator=positive)
    x0: float = param(0.0, units="m", doc="x of the left face", validator=finite)
    y0: float = param(0.0, units="m", doc="y of the bottom face", validator=finite)
    thickness: float = param(1.0, units="m", doc="out-of-plane thickness", validator=positive)

    @property
    def extent(self) -> tuple[float, float]:
        return self.width, self.height

    @property
    def origin(self) -> tuple[float, float]:
        return self.x0, self.y0
MODELS = (Cylinder, Rectangle)
