"""Shape ``bodies``: several bodies in one scene (a projectile and a target, stacked blocks).

Each part is a shape table (``shape = "..."`` and that shape's keys) with an optional ``name``
(default ``body<k>``) and initial ``velocity`` [m/s] (default: ``initial.velocity``). Every part
is filled with the scene's lattice at one section radius R (that of the first part, or
``lattice.section_radius``); the bodies are joined by no links and interact only through the
scene's contact law. Faces are named ``<body>.<face>`` (e.g. ``target.bottom``). Elements are
discs (rings) of radius R: two bodies touch when element centres come within 2R, and the centres
of end-row elements lie on the body's end faces, so place facing end faces more than 2R apart;
bodies closer than that at t = 0 are refused. All bodies share the material and the link law
(one per scene in this release).
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from ..errors import SceneError
from ..interfaces import LatticeData, Model
from ..params import ParamError, param

PART_KEYS = ("name", "velocity")


def _tables(value):
    if not isinstance(value, list | tuple) or not value or \
            not all(isinstance(v, dict) for v in value):
        raise ParamError("parts", value, "must be a non-empty array of tables, each with "
                         "shape = \"...\" and that shape's keys")
    return tuple(dict(v) for v in value)


def _part_shape(k: int, part: dict):
    from ..config.loader import coerce, structure
    from ..plugins import get_plugins

    key = f"body.parts.{k}"
    if "shape" not in part:
        raise SceneError(f"{key}.shape", "required key is missing",
                         allowed=get_plugins().registry.names("shape"))
    entry = get_plugins().registry.get("shape", part["shape"], f"{key}.shape")
    if entry.cls is Assembly:
        raise SceneError(f"{key}.shape", "a part cannot itself be a 'bodies' shape")
    shape = structure(entry.cls, part, key, skip=("shape", *PART_KEYS))
    velocity = coerce(part["velocity"], tuple[float, float], f"{key}.velocity") \
        if "velocity" in part else None
    if velocity is not None and not all(math.isfinite(c) for c in velocity):
        raise SceneError(f"{key}.velocity", "must be finite [m/s]", value=list(velocity))
    name = coerce(part.get("name", f"body{k}"), str, f"{key}.name")
    return name, shape, velocity


@attrs.frozen
class Assembly(Model):
    """Several bodies, each its own shape and initial velocity, interacting through contact."""

    kind = "shape"
    name = "bodies"

    parts: tuple = param(doc="array of tables: shape = \"...\" with that shape's keys, "
                         "optional name and velocity [m/s]", converter=_tables)
    _resolved: tuple = attrs.field(init=False, default=(), repr=False, eq=False)

    def __attrs_post_init__(self):
        resolved = tuple(_part_shape(k, p) for k, p in enumerate(self.parts))
        names = [r[0] for r in resolved]
        if len(set(names)) != len(names):
            raise SceneError("body.parts", "body names must be unique", value=names)
        spaces = {r[1].space for r in resolved}
        if len(spaces) != 1:
            raise SceneError("body.parts", "all bodies must be in the same space",
                             value=sorted(spaces))
        object.__setattr__(self, "_resolved", resolved)

    @property
    def space(self) -> str:
        return self._resolved[0][1].space

    @property
    def shapes(self) -> tuple:
        return tuple(r[1] for r in self._resolved)

    @property
    def origin(self) -> tuple[float, float]:
        lo = np.min([s.origin for s in self.shapes], axis=0)
        return float(lo[0]), float(lo[1])

    @property
    def extent(self) -> tuple[float, float]:
        hi = np.max([np.add(s.origin, s.extent) for s in self.shapes], axis=0)
        lo = self.origin
        return float(hi[0] - lo[0]), float(hi[1] - lo[1])

    @property
    def thickness(self) -> float:
        return getattr(self.shapes[0], "thickness", 1.0)

    def initial_velocity(self, lattice: LatticeData, default) -> np.ndarray:
        """(n, 2) initial velocities [m/s]: each body's own, or ``default``."""
        v = np.empty((lattice.n_elements, 2))
        v[:] = default
        for k, (_, _, vel) in enumerate(self._resolved):
            if vel is not None:
                v[lattice.body == k] = vel
        return v

    def build_lattice(self, lattice_model) -> LatticeData:
        """Fill every body with the lattice at one R and join them (no links between bodies)."""
        R = lattice_model.section_radius_for(self.shapes[0])
        parts = []
        for k, shape in enumerate(self.shapes):
            model = attrs.evolve(lattice_model, section_radius=R,
                                 seed=lattice_model.seed + k) \
                if attrs.has(type(lattice_model)) and "seed" in attrs.fields_dict(
                    type(lattice_model)) else lattice_model
            parts.append(model.build(shape))
        lat = concatenate(parts, [r[0] for r in self._resolved])
        _refuse_overlap(lat)
        return lat


def concatenate(parts: list[LatticeData], names: list[str]) -> LatticeData:
    """One LatticeData from several (same space and R); faces become ``<name>.<face>``."""
    offsets = np.cumsum([0] + [p.n_elements for p in parts])
    faces = {}
    for name, p, off in zip(names, parts, offsets, strict=False):
        faces.update({f"{name}.{f}": idx + off for f, idx in p.faces.items()})
    first = parts[0]
    return LatticeData(
        space=first.space, positions=np.concatenate([p.positions for p in parts]),
        section_radius=first.section_radius,
        volume=np.concatenate([p.volume for p in parts]),
        cell_area=np.concatenate([p.cell_area for p in parts]),
        links=np.concatenate([p.links + off for p, off in zip(parts, offsets, strict=False)]),
        faces=faces, surface_offset=np.concatenate([p.surface_offset for p in parts]),
        thickness=first.thickness, axis_names=first.axis_names,
        body=np.concatenate([np.full(p.n_elements, k, dtype=np.int64)
                             for k, p in enumerate(parts)]),
        body_names=tuple(names))


def _refuse_overlap(lat: LatticeData) -> None:
    """Elements of different bodies closer than 2R (touching or overlapping) at t = 0."""
    from ..engine.neighbours import candidate_pairs, exclusion_csr

    pairs = candidate_pairs(lat.positions, 2.0 * lat.section_radius * (1.0 - 1e-9),
                            *exclusion_csr(lat.n_elements, lat.links))
    cross = pairs[lat.body[pairs[:, 0]] != lat.body[pairs[:, 1]]]
    if cross.size:
        a, b = lat.body[cross[0]]
        raise SceneError("body.parts", f"bodies {lat.body_names[a]!r} and {lat.body_names[b]!r} "
                         f"overlap at t = 0 ({cross.shape[0]} element pairs closer than 2R = "
                         f"{2 * lat.section_radius:.4g} m); move them apart")


MODELS = (Assembly,)
