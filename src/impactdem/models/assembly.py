"""Shape ``bodies``: several bodies in one scene (a projectile and a target, stacked blocks).

Each part is a shape table (``shape = "..."`` and that shape's keys) with an optional ``name``
(default ``body<k>``) and initial ``velocity`` [m/s] (default: ``initial.velocity``; a 3D part's
``velocity`` (x, y, z) is its shape's own key). 2D and 3D (FCC) parts alike. A part may
also carry its own ``lattice``, ``material``, ``strain_recovery``, ``link_law`` and ``failure``
tables (the body's own resolution, material and formulation): such a table is laid over the
scene's section of the same name (its keys replace the scene's), unless it names another model,
which then takes only the part's keys; ``model = "none"`` switches the scene's failure criterion
(or strain recovery) off for that body. Parts without their own ``lattice`` are filled at the
section radius R of the first part (or ``lattice.section_radius``). The bodies are joined by no
links and interact only through the scene's contact law (docs/theory.md §10.3). Faces are named
``<body>.<face>`` (e.g. ``target.bottom``). Elements are discs (rings) of radius R_i: two touch
when their centres come within R_i + R_j, and the centres of end-row elements lie on the body's
end faces, so place facing end faces more than R_i + R_j apart; bodies closer than that at
t = 0 are refused.
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from ..errors import SceneError
from ..interfaces import LatticeData, Model
from ..params import ParamError, param

#: scene sections a part may set for its own body (laid over the scene's, see above)
BODY_SECTIONS = ("lattice", "material", "strain_recovery", "link_law", "failure")
PART_KEYS = ("name", "velocity", *BODY_SECTIONS)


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
    # a 3D shape carries its own velocity (x, y, z); a 2D part's is the part's (two components)
    own_velocity = attrs.has(entry.cls) and "velocity" in attrs.fields_dict(entry.cls)
    skip = ("shape", *(k for k in PART_KEYS if not (own_velocity and k == "velocity")))
    shape = structure(entry.cls, part, key, skip=skip)
    velocity = None
    if "velocity" in part and not own_velocity:
        velocity = coerce(part["velocity"], tuple[float, float], f"{key}.velocity")
    if velocity is not None and not all(math.isfinite(c) for c in velocity):
        raise SceneError(f"{key}.velocity", "must be finite [m/s]", value=list(velocity))
    name = coerce(part.get("name", f"body{k}"), str, f"{key}.name")
    own = {sec: part[sec] for sec in BODY_SECTIONS if sec in part}
    for sec, table in own.items():
        if not isinstance(table, dict):
            raise SceneError(f"{key}.{sec}", "must be a table (laid over the scene's "
                             f"[{sec}] section)", value=table)
    return name, shape, velocity, own


@attrs.frozen
class Assembly(Model):
    """Several bodies, each its own shape and initial velocity, interacting through contact."""

    kind = "shape"
    name = "bodies"

    parts: tuple = param(doc="array of tables: shape = \"...\" with that shape's keys, "
                         "optional name, velocity [m/s] and the body's own lattice, material, "
                         "strain_recovery, link_law and failure tables", converter=_tables)
    _resolved: tuple = attrs.field(init=False, default=(), repr=False, eq=False)
    #: per part: {kind: model} of the body's own models (set by the loader, with_body_models)
    _body_models: tuple = attrs.field(init=False, default=(), repr=False, eq=False)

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
    def names(self) -> tuple[str, ...]:
        return tuple(r[0] for r in self._resolved)

    @property
    def heterogeneous(self) -> bool:
        """Whether any part has its own lattice, material or formulation."""
        return any(r[3] for r in self._resolved)

    def own_sections(self, k: int) -> dict:
        """The raw tables part ``k`` sets for its own body (section -> table)."""
        return dict(self._resolved[k][3])

    def with_body_models(self, body_models) -> Assembly:
        """Copy holding ``body_models`` (per part: {kind: model}, the scene's where the part
        sets nothing), resolved by the loader (config/loader.resolve_body_models)."""
        new = attrs.evolve(self)
        object.__setattr__(new, "_body_models", tuple(dict(m) for m in body_models))
        return new

    def body_models(self, k: int) -> dict:
        return dict(self._body_models[k]) if self._body_models else {}

    @property
    def shapes(self) -> tuple:
        return tuple(r[1] for r in self._resolved)

    @property
    def origin(self) -> tuple[float, ...]:
        """Lower corner of the bodies' bounding box [m] (2 or 3 components)."""
        return tuple(float(c) for c in np.min([s.origin for s in self.shapes], axis=0))

    @property
    def extent(self) -> tuple[float, ...]:
        hi = np.max([np.add(s.origin, s.extent) for s in self.shapes], axis=0)
        return tuple(float(h - lo) for h, lo in zip(hi, self.origin, strict=True))

    @property
    def thickness(self) -> float:
        return getattr(self.shapes[0], "thickness", 1.0)

    def initial_velocity(self, lattice: LatticeData, default) -> np.ndarray:
        """(n, d) initial velocities [m/s]: each body's own, or ``default`` (2D); in 3D each
        body's shape carries its ``velocity`` (x, y, z) and ``default`` must be zero."""
        d = lattice.positions.shape[1]
        v = np.empty((lattice.n_elements, d))
        if d == 3:
            for k, shape in enumerate(self.shapes):
                sub = lattice.parts[k]
                v[lattice.body == k] = shape.initial_velocity(sub, default)
            return v
        v[:] = default
        for k, (_, _, vel, _) in enumerate(self._resolved):
            if vel is not None:
                v[lattice.body == k] = vel
        return v

    def build_lattice(self, lattice_model) -> LatticeData:
        """Fill every body with its lattice and join them (no links between bodies): the
        scene's lattice at the first part's R, or the part's own."""
        R = lattice_model.section_radius_for(self.shapes[0])
        parts = []
        for k, shape in enumerate(self.shapes):
            own = self.body_models(k).get("lattice") if "lattice" in self.own_sections(k) \
                else None
            if own is not None:
                model = own
            elif attrs.has(type(lattice_model)) and "seed" in attrs.fields_dict(
                    type(lattice_model)):
                model = attrs.evolve(lattice_model, section_radius=R,
                                     seed=lattice_model.seed + k)
            else:
                model = lattice_model
            parts.append(model.build(shape))
        lat = concatenate(parts, list(self.names))
        _refuse_overlap(lat)
        return lat


def concatenate(parts: list[LatticeData], names: list[str]) -> LatticeData:
    """One LatticeData from several (same space); faces become ``<name>.<face>``; with several
    section radii, ``section_radius`` is the smallest and ``element_radius`` holds each one."""
    offsets = np.cumsum([0] + [p.n_elements for p in parts])
    faces = {}
    for name, p, off in zip(names, parts, offsets, strict=False):
        faces.update({f"{name}.{f}": idx + off for f, idx in p.faces.items()})
    first = parts[0]
    radii = np.concatenate([p.radii() for p in parts])
    uniform = radii.size == 0 or bool(np.all(radii == radii[0]))
    extra = {}
    if getattr(first, "surface_offsets", None) is not None:  # 3D (LatticeData3D)
        extra = {"link_weight": np.concatenate([p.link_weight for p in parts]),
                 "surface_offsets": np.concatenate([p.surface_offsets for p in parts]),
                 "spacing": min(p.spacing for p in parts)}
    return type(first)(
        **extra, space=first.space, positions=np.concatenate([p.positions for p in parts]),
        section_radius=float(radii.min()) if radii.size else first.section_radius,
        element_radius=None if uniform else radii, parts=tuple(parts),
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

    radii = lat.radii()
    pairs = candidate_pairs(lat.positions, 2.0 * float(radii.max()) * (1.0 - 1e-9),
                            *exclusion_csr(lat.n_elements, lat.links))
    d = np.linalg.norm(lat.positions[pairs[:, 1]] - lat.positions[pairs[:, 0]], axis=1)
    touch = d < (radii[pairs[:, 0]] + radii[pairs[:, 1]]) * (1.0 - 1e-9)
    cross = pairs[touch & (lat.body[pairs[:, 0]] != lat.body[pairs[:, 1]])]
    if cross.size:
        a, b = lat.body[cross[0]]
        raise SceneError("body.parts", f"bodies {lat.body_names[a]!r} and {lat.body_names[b]!r} "
                         f"overlap at t = 0 ({cross.shape[0]} element pairs closer than "
                         f"R_i + R_j, e.g. {radii[cross[0]].sum():.4g} m); move them apart")


MODELS = (Assembly,)
