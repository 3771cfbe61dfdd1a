"""Bodies with their own models: one group of step models per body (docs/theory.md §10.3).

A ``bodies`` shape whose parts set their own lattice, material, strain recovery, link law or
failure tables runs every one of these models once per body, on that body's own lattice (local
element and link indices), exactly as it would run on a scene of that body alone. The engine
hands each body group *views* of the global arrays (the body's elements and links are contiguous,
models/assembly.concatenate), so no model needs to know about bodies: its kernels are called
with ``x@g1`` (rows of body 1) where they asked for ``x``. The scene-level models (contact,
body forces, boundaries) act on all elements and read each element's material through
:class:`MaterialField`.

Shared arrays a group's models create (``F``, ``P``, ``sigma``, ``link_scale``, ...) become
global arrays with the group's rows as views, so outputs, the health checks and the scene-level
models see one array; the strain operator's CSR arrays (``strain.ptr`` ...) stay the group's own.
"""

from __future__ import annotations

import attrs
import numpy as np

from .codegen import LINK_LOOP_ARRAYS

#: per-link arrays (the rest of the shared arrays are per element): the link loop's and the
#: break records
PER_LINK = (*LINK_LOOP_ARRAYS, "break_time", "break_mode")
#: arrays a group shares unsliced
UNSLICED = ("energy",)
#: the body's own lattice arrays, made once per group
CORE = ("x", "X", "v", "f", "mass", "volume")
#: group kinds: the models that run once per body
GROUP_KINDS = ("strain_recovery", "material", "link_law", "failure")
#: value of a global per-element / per-link array on the rows of groups that do not set it
FILL = {"F": "identity", "link_scale": 1.0}


@attrs.define
class BodyGroup:
    """One body's slice of the scene: its elements [e0, e1), links [l0, l1), own lattice and
    the scene as that body sees it (its own models in place of the scene's)."""

    index: int
    name: str
    e0: int
    e1: int
    l0: int
    l1: int
    lattice: object
    scene: object
    keys: dict = attrs.field(factory=dict)
    """section -> scene key of the body's model (body.parts.K.section when the part sets it)"""

    @property
    def scope(self) -> str:
        return f"g{self.index}"

    @property
    def n(self) -> int:
        return self.e1 - self.e0

    @property
    def m(self) -> int:
        return self.l1 - self.l0

    def view(self, name: str, array: np.ndarray) -> np.ndarray:
        """The group's rows of a global array (its links for the per-link ones)."""
        if name in PER_LINK:
            return array[self.l0:self.l1]
        return array[self.e0:self.e1]


def body_groups(scene, lattice) -> list[BodyGroup]:
    """One group per body when the shape's parts set models of their own; [] otherwise (every
    body then shares the scene's models, as in a one-body scene)."""
    shape = scene.shape
    if not getattr(shape, "heterogeneous", False):
        return []
    from ..models.assembly import BODY_SECTIONS  # their sections are named as their kinds

    groups, e0, l0 = [], 0, 0
    for k, (name, part, lat) in enumerate(zip(shape.names, shape.shapes, lattice.parts,
                                              strict=True)):
        own = shape.body_models(k)
        sections = shape.own_sections(k)
        sub = attrs.evolve(scene, shape=part, contact=None, body_force=(), boundary=(),
                           **{kind: own[kind] for kind in own})
        keys = {sec: (f"body.parts.{k}.{sec}" if sec in sections else sec)
                for sec in BODY_SECTIONS}
        groups.append(BodyGroup(k, name, e0, e0 + lat.n_elements, l0, l0 + lat.n_links, lat,
                                sub, keys))
        e0 += lat.n_elements
        l0 += lat.n_links
    return groups


class MaterialField:
    """The bodies' materials seen per element: ``field.youngs_modulus`` is the (n,) array of
    every element's body's value (scene-level models read the material through it)."""

    def __init__(self, groups: list[BodyGroup], n: int):
        self._groups = groups
        self._n = n
        self.name = "+".join(dict.fromkeys(g.scene.material.name for g in groups))

    def __getattr__(self, attr: str) -> np.ndarray:
        if attr.startswith("_"):
            raise AttributeError(attr)
        out = np.empty(self._n)
        for g in self._groups:
            value = getattr(g.scene.material, attr)
            if callable(value):
                raise AttributeError(f"{attr} is a method of the bodies' materials; "
                                     "call it on each body's material")
            out[g.e0:g.e1] = value
        return out


def group_local(name: str) -> bool:
    """Whether a shared array stays the group's own: the strain operator's CSR arrays (their
    length is the body's stencil count, not its element count), and the unsliced ones."""
    return name in UNSLICED or (name.startswith("strain.") and name != "strain.flag")


def global_shared(groups: list[BodyGroup], shared: list[dict], n: int, m: int) -> dict:
    """Merge the groups' shared arrays: per-element (and per-link) ones into one global array
    each; returns {name: global array}. The CSR arrays of a strain operator stay per group."""
    out = {}
    names = dict.fromkeys(k for s in shared for k in s)
    for name in names:
        if group_local(name):
            continue
        per_link = name in PER_LINK
        first = next(s[name] for s in shared if name in s)
        rows = m if per_link else n
        full = np.zeros((rows,) + first.shape[1:], dtype=first.dtype)
        fill = FILL.get(name)
        if fill == "identity":
            full[:] = np.eye(first.shape[-1])
        elif fill is not None:
            full[:] = fill
        for g, s in zip(groups, shared, strict=True):
            if name not in s:
                continue
            arr = s[name]
            own = g.m if per_link else g.n
            if arr.shape[0] != own or arr.shape[1:] != first.shape[1:]:
                raise ValueError(f"shared array {name!r} of body {g.name!r} has shape "
                                 f"{arr.shape}; the other bodies' rows are {first.shape[1:]}")
            g.view(name, full)[...] = arr
        out[name] = full
    return out


#: the strain operator's CSR arrays (per body; joined for the scene-level models)
OPERATOR = ("strain.ptr", "strain.idx", "strain.grad", "strain.sign")


def joined_operator(groups: list[BodyGroup], group_arrays: list[dict], n: int) -> dict:
    """One strain operator over the whole scene from the bodies' own (global indices; a body
    without one has empty rows), for scene-level models that read it (a wall's end offset
    carried by F); {} when no body has one."""
    if not any("strain.ptr" in ga for ga in group_arrays):
        return {}
    counts = np.zeros(n, dtype=np.int64)
    idx, grad, sign = [], [], []
    for g, ga in zip(groups, group_arrays, strict=True):
        if "strain.ptr" not in ga:
            continue
        counts[g.e0:g.e1] = np.diff(ga["strain.ptr"])
        idx.append(ga["strain.idx"] + g.e0)
        grad.append(ga["strain.grad"])
        sign.append(ga["strain.sign"])
    ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return {"strain.ptr": ptr, "strain.idx": np.concatenate(idx).astype(np.int64),
            "strain.grad": np.concatenate(grad), "strain.sign": np.concatenate(sign)}
