"""Uniaxial tension and compression of a 3D box bar to failure (``max-stress`` on the FCC
lattice; docs/validation.md §13.12).

The bar (lx = ly = W, lz = 4 W) has its end faces z = 0 and z = lz driven axially in opposite
directions (``velocity-3d``, z component only, ramped): an FCC end face is one plane of element
centres, so moving it rigidly in z and leaving it free in x and y is the uniform uniaxial field
at the ends (the 2D zig-zag faces needed an affine grip for that). The sides are free. Nominal
stress = axial internal force on the top face over the mean cross-section V / L (V the cell
volumes, L the lattice's length; the box is tiled exactly, so V / L = W^2).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import scenes

#: The scene file of this bar (K = 6, paper-3d), for `impactdem run`.
EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "tension_failure_3d.toml"

SIGMA_T = 100e6  # Pa
E, RHO, NU = 200e9, 8000.0, 0.2
W = 2e-3  # m


def bar(law: str = "paper-3d", across: int = 4, transits: float = 40.0, sign: float = 1.0,
        strength: float = SIGMA_T, compressive: float | None = None, width: float = W,
        **failure) -> dict:
    """Scene data of the bar (side ``width`` [m], default W, length 4 x width; ``across`` grid
    steps h over the side) pulled (sign +1) or pushed (-1) to twice the failure strain of
    ``strength`` over ``transits`` axial wave transits L / c0 (velocity ramped over the first
    fifth), both end faces driven at +-v/2 in z."""
    length = 4.0 * width
    c0 = (E / RHO) ** 0.5
    T = transits * length / c0
    v = 2.0 * strength / E * length / T
    data = {"name": "tension_3d", "body": {"shape": "box", "lx": width, "ly": width, "lz": length},
            "lattice": {"model": "fcc", "elements_across": across},
            "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                         "poisson_ratio": NU},
            "link_law": {"model": law},
            "failure": {"model": "max-stress", "tensile_strength": SIGMA_T,
                        "compressive_strength": compressive or 10 * SIGMA_T, **failure},
            "boundary": [{"model": "velocity-3d", "face": "zmin",
                          "velocity": [0.0, 0.0, -0.5 * sign * v], "components": ["z"],
                          "ramp_time": 0.2 * T},
                         {"model": "velocity-3d", "face": "zmax",
                          "velocity": [0.0, 0.0, 0.5 * sign * v], "components": ["z"],
                          "ramp_time": 0.2 * T}],
            "time": {"end": T}, "output": {"frames": 20}, "health": {"inversion": "off"}}
    if law == "mls-stress-3d":
        data["strain_recovery"] = {"model": "least-squares-3d"}
    return data


def first_break(data: dict, steps: int = 10, safety: float = 0.5) -> dict:
    """Load the bar of ``data`` until the first link breaks. Returns ``peak``: the largest
    |nominal stress| [Pa] sampled every ``steps`` steps before the break, ``heights``: the
    reference z of the broken links' midpoints [m], ``normals``: their reference directions,
    ``modes`` of the links broken first (at the earliest break time), ``area`` [m^2] and the
    simulation (to run on)."""
    sim = scenes.make(data)
    a, lat = sim.arrays, sim.lattice
    top = lat.faces["zmax"]
    z = a["X"][:, 2]
    area = float(a["volume"].sum()) / float(z.max() - z.min())
    T = data["time"]["end"]
    sim.compute_forces()
    nominal = [0.0]
    while not (a["intact"] == 0).any():
        sim.advance(steps, safety * sim.dt_crit)
        nominal.append(abs(float(np.sum(a["f"][top, 2]))) / area)
        if sim.time > T:
            raise RuntimeError("no break before the end of the loading")
    # advance() runs its steps through the break events: the first break is the earliest
    bt = a["break_time"]
    broken = np.flatnonzero((a["intact"] == 0) & (bt == np.nanmin(bt)))
    ends = a["X"][lat.links[broken]]
    d = ends[:, 1] - ends[:, 0]
    return {"peak": max(nominal[:-1]), "heights": 0.5 * (ends[:, 0, 2] + ends[:, 1, 2]),
            "normals": d / np.linalg.norm(d, axis=1)[:, None],
            "modes": a["break_mode"][broken].copy(), "sim": sim, "area": area}
