"""The scene: what to simulate. Sections that are not models are plain frozen attrs classes."""

from __future__ import annotations

from typing import Any

import attrs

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


@attrs.frozen
class Health:
    """Self-checks of the run at every frame."""

    energy_growth: float = param(0.02, doc="stop if total energy grows by more than this fraction "
                                            "of the largest energy seen", validator=positive)


@attrs.frozen
class Scene:
    """A complete, validated scene. Model sections hold instances of registered model classes."""

    name: str
    shape: Any
    lattice: Any
    material: Any
    link_law: Any
    time: Time
    strain_recovery: Any = None
    failure: Any = None
    contact: Any = None
    boundary: tuple = ()
    initial: Initial = Initial()
    output: Output = Output()
    health: Health = Health()
    allow_unstable: bool = False
    plugins: tuple[str, ...] = ()
    description: str = ""
    source: str = ""
    raw: dict = attrs.field(factory=dict, eq=False, repr=False)

    @property
    def space(self) -> str:
        return self.shape.space
