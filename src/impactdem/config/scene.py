"""The scene: what to simulate. Sections that are not models are plain frozen attrs classes."""

from __future__ import annotations

from typing import Any

import attrs

from ..interfaces import KIND_TABLE
from ..params import ParamError, in_range, non_negative, param, positive


def _dt(inst, attribute, value):
    if value == "auto":
        return
    if not (isinstance(value, int | float) and not isinstance(value, bool) and value > 0):
        raise ParamError(attribute.name, value, 'must be "auto" or a time step > 0 [s]')


@attrs.frozen
class Initial:
    """Initial conditions of the whole body."""

    velocity: tuple[float, float] = param((0.0, 0.0), units="m/s",
                                          doc="initial velocity (axis 0, axis 1) of every element")


@attrs.frozen
class Time:
    """Time span and step."""

    end: float = param(units="s", doc="end time", validator=positive)
    dt: float | str = param("auto", units="s",
                            doc='"auto" (safety_factor x stable limit) or a fixed step',
                            validator=_dt)
    safety_factor: float = param(0.5, doc="dt / dt_crit when dt = auto",
                                 validator=in_range(0.0, 1.0, lo_open=True))


@attrs.frozen
class Output:
    """What is written, where and how often."""

    path: str = param("", doc="netCDF file; empty: <scene name>.nc in the working directory")
    interval: float = param(0.0, units="s", doc="time between frames; 0: use `frames`",
                            validator=non_negative)
    frames: int = param(50, doc="number of frames after the initial one when interval = 0",
                        validator=positive)
    fields: tuple[str, ...] = param(("position", "velocity", "strain", "plastic_strain",
                                     "stress"),
                                    doc="per-element fields per frame: position, velocity, strain, "
                                        "force, and those the models declare (plastic_strain, "
                                        "stress)")
    strain_measure: str = param("small", doc="strain written from F",
                                choices=("small", "green-lagrange", "hencky"))
    checkpoint_every: int = param(1, doc="write the full state (RUN.nc.ckpt.npz, for --restart) "
                                  "every this many frames; 0: never", validator=non_negative)


@attrs.frozen
class Health:
    """Self-checks of the run at every frame."""

    energy_growth: float = param(0.02, doc="stop if total energy grows by more than this fraction "
                                            "of the largest energy seen", validator=positive)
    inversion: str = param("stop", doc="a lattice triangle (three mutually linked elements) "
                           "turned inside out means material passed through itself: stop the "
                           "run, warn once and go on, or do not check",
                           choices=("stop", "warn", "off"))


class _SceneBase:
    @property
    def space(self) -> str:
        return self.shape.space

    def models(self):
        """(KindSpec, scene key, model) of every model the scene uses, in step order."""
        for spec in KIND_TABLE:
            value = getattr(self, _field(spec))
            if spec.many:
                yield from ((spec, f"{spec.section}.{i}", m) for i, m in enumerate(value))
            elif value is not None:
                yield spec, spec.section, value


def _field(spec) -> str:
    """Scene attribute of a kind: the kind name (``shape`` for the ``body`` section)."""
    return spec.kind


def _scene_fields() -> dict:
    required = [s for s in KIND_TABLE if not s.many and s.default != ""]
    optional = [s for s in KIND_TABLE if s not in required]
    fields = {"name": attrs.field(type=str)}
    fields.update({_field(s): attrs.field(type=Any) for s in required})
    fields["time"] = attrs.field(type=Time)
    fields.update({_field(s): attrs.field(default=() if s.many else None, type=Any)
                   for s in optional})
    fields.update({
        "initial": attrs.field(default=Initial(), type=Initial),
        "output": attrs.field(default=Output(), type=Output),
        "health": attrs.field(default=Health(), type=Health),
        "allow_unstable": attrs.field(default=False, type=bool),
        # threads of the compiled step for `impactdem run` (--threads wins; None: the
        # IMPACTDEM_THREADS variable, else by lattice size, engine/threads.py); changes speed,
        # results only at round-off
        "threads": attrs.field(default=None, type=Any),
        "plugins": attrs.field(default=(), type=tuple),
        "description": attrs.field(default="", type=str),
        "source": attrs.field(default="", type=str),
        "raw": attrs.field(factory=dict, eq=False, repr=False, type=dict),
    })
    return fields


#: A complete, validated scene: one attribute per model kind of ``interfaces.KIND_TABLE`` (holding
#: instances of registered model classes, a tuple for kinds that take a list), plus the plain
#: sections.
Scene = attrs.make_class("Scene", _scene_fields(), bases=(_SceneBase,), frozen=True)
Scene.__module__ = __name__
