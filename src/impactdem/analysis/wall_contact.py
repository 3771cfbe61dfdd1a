"""Contact time of a body bouncing off a penalty rigid wall, against the wall's stiffness.

The penalty wall (``rigid-wall``) adds the compliance of its springs to the body's: the contact
lasts longer than with a kinematic (infinitely stiff) wall. ``contact_time`` runs a scene with a
given ``stiffness_factor`` and measures the first contact interval from the wall's total normal
force (boundary params[3], > 0 while any element presses on the wall), sampled every step: from
the first step with a force to the last one (a stiff wall makes single end elements chatter, so
the force drops to zero for a few steps inside the contact; the body has left when the run ends,
which the caller ensures by the end time and checks by the centre-of-mass velocity). The stable
step shrinks as the wall stiffens (the wall declares its stiffness to the time step).
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import attrs

from . import scenes


@attrs.frozen
class WallContact:
    """One run: the wall's stiffness factor, the stable and used step [s], the contact time [s]
    and the number of steps."""

    stiffness_factor: float
    dt_crit: float
    dt: float
    contact_time: float
    steps: int


def scene_dict(path, **overrides) -> dict:
    """The TOML scene at ``path`` as a dict (``overrides`` as in :func:`scenes.make`)."""
    return scenes.apply_overrides(tomllib.loads(Path(path).read_text()), **overrides)


def contact_time(data: dict, stiffness_factor: float, wall: int = 0,
                 max_time: float | None = None) -> WallContact:
    """Run ``data`` (a scene dict with a rigid wall ``boundary[wall]``) to its end time with the
    wall's ``stiffness_factor``; the contact time is from the start of the first step with a wall
    force to the end of the last one [s] (resolved to one step). Raises if the body is still
    moving towards the wall or on it at the end."""
    data = copy.deepcopy(data)
    data["boundary"][wall]["stiffness_factor"] = float(stiffness_factor)
    sim = scenes.make(data)
    params = sim.arrays[f"boundary{wall}.params"]
    end = max_time if max_time is not None else sim.scene.time.end
    dt = sim.dt
    sim.compute_forces()
    t_in = t_out = None
    steps = 0
    while sim.time < end:
        sim.advance(1, dt)
        steps += 1
        if params[3] > 0.0:
            if t_in is None:
                t_in = sim.time - dt  # the force acts from the start of this step
            t_out = sim.time
    a = sim.arrays
    axis = int(params[0])
    v = float((a["mass"] * a["v"][:, axis]).sum() / a["mass"].sum()) * params[2]
    if t_in is None or params[3] > 0.0 or v <= 0.0:
        raise RuntimeError(f"no completed rebound by t = {sim.time:.3e} s (wall force "
                           f"{params[3]:.3e} N, rebound speed {v:.3e} m/s)")
    return WallContact(float(stiffness_factor), sim.dt_crit, dt, t_out - t_in, steps)
