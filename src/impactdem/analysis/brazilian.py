"""Brazilian disc (diametral compression, plane strain): scene and measurements.

A disc of radius ``radius`` [m] lies between two platen bodies of the same material (the
scene's contact law joins them): the lower platen is held, the upper one driven down at a
constant speed after a ramp. The platens are placed so that their nearest element centres
are 2.001 R from the disc's (R the section radius; contact at 2R), so they touch after a short
approach. The load P [N] is the reaction on the held platen's bottom face; the splitting
stress is 2P / (pi D t), t the thickness. The builders give the platens no failure criterion
(``failure = {model = "none"}`` on their parts: their contact stresses are ~40x the disc's
centre stress, one element carries the load); examples/brazilian_disc.toml leaves them
breakable with a high compressive strength.
"""

from __future__ import annotations

import math

import numpy as np

from . import scenes


def _centres(shape: dict, section_radius: float) -> np.ndarray:
    """(n, 2) element centres [m] of one shape on the lattice of this section radius."""
    sim = scenes.make({"name": "probe", "body": shape,
                       "lattice": {"section_radius": section_radius},
                       "material": {"model": "elastic", "density": 1.0, "youngs_modulus": 1.0,
                                    "poisson_ratio": 0.2},
                       "link_law": {"model": "elastic"}, "time": {"end": 1e-9}})
    return sim.lattice.positions


def _touching_offset(disc: np.ndarray, platen: np.ndarray, gap: float, sign: float,
                     axis: int = 1) -> float:
    """Shift [m] along ``axis`` (direction ``sign``) that puts the platen's nearest element
    centre ``gap`` [m] from the disc's (bisection; the platen starts clear of the disc)."""
    step = np.zeros(2)
    step[axis] = sign

    def dmin(s):
        p = platen + s * step
        return float(np.min(np.linalg.norm(p[:, None, :] - disc[None, :, :], axis=2)))
    lo, hi = 0.0, gap
    while dmin(hi) >= gap:
        lo, hi = hi, hi + gap
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if dmin(mid) >= gap else (lo, mid)
    return lo


def brazilian(radius: float = 5e-3, section_radius: float = 0.2e-3, *, law: str = "elastic",
              E: float = 200e9, nu: float = 0.2, rho: float = 8000.0,
              tensile_strength: float = 100e6, speed: float = 0.5, end: float = 600e-6,
              ramp: float = 20e-6, friction: float = 0.3, frames: int = 40,
              platen_columns: int = 9) -> dict:
    """Scene dict: disc (body ``disc``) between platens ``lower`` (held) and ``upper`` (driven
    down at ``speed`` [m/s] after a linear ramp over ``ramp`` [s]); platens ``platen_columns``
    lattice columns wide and 4 R high."""
    R = section_radius
    disc = {"shape": "disc", "radius": radius}
    centres = _centres(disc, R)
    w = platen_columns * math.sqrt(3.0) * R
    h = 4 * R  # three element rows per column parity
    plate = {"shape": "rectangle", "width": w, "height": h, "x0": -w / 2}
    clear = radius + 4 * R  # platen rows start more than 2.001 R from every disc element
    top = _centres(dict(plate, y0=clear), R)
    bottom = _centres(dict(plate, y0=-clear - h), R)
    up = clear - _touching_offset(centres, top, 2.001 * R, -1.0)
    down = -clear - h + _touching_offset(centres, bottom, 2.001 * R, 1.0)
    rigid = {"failure": {"model": "none"}}  # the platens do not break
    parts = [dict(disc, name="disc"), dict(plate, name="lower", y0=down, **rigid),
             dict(plate, name="upper", y0=up, **rigid)]
    return {"name": "brazilian", "body": {"shape": "bodies", "parts": parts},
            "lattice": {"section_radius": R},
            "material": {"model": "elastic", "density": rho, "youngs_modulus": E,
                         "poisson_ratio": nu},
            "link_law": {"model": law},
            "failure": {"model": "max-stress", "tensile_strength": tensile_strength,
                        "compressive_strength": 1e4 * tensile_strength},
            "contact": {"model": "coulomb", "friction": friction,
                        "steps_per_contact": 2.0},  # quasi-static: no impact to resolve
            "boundary": [{"model": "fixed", "face": "lower.bottom"},
                         {"model": "velocity", "face": "upper.top", "velocity": [0.0, -speed],
                          "ramp_time": ramp}],
            "time": {"end": end}, "output": {"frames": frames}}


def brazilian_x(radius: float = 5e-3, section_radius: float = 0.2e-3, *,
                law: str = "mls-stress", E: float = 200e9, nu: float = 0.2, rho: float = 8000.0,
                tensile_strength: float = 100e6, speed: float = 0.5, end: float = 600e-6,
                ramp: float = 20e-6, friction: float = 0.3, frames: int = 40,
                platen_height: float = 3.1e-3) -> dict:
    """The disc loaded along x (platen ``held`` on the left, ``driven`` on the right, two
    lattice columns thick and ``platen_height`` [m] tall): the splitting tension is then along
    y, the direction of the lattice's vertical links, which the link criterion (normal stress
    across a link) reads directly. Loaded along y, the tension is along x, where the lattice
    has no links (they lie at 30, 90 and 150 degrees): the normal stress across the 30 degree
    links, 0.75 sigma_xx + 0.25 sigma_yy, is negative at the centre (sigma_yy ~ -3 sigma_xx)
    and the disc cannot split there."""
    R = section_radius
    disc = {"shape": "disc", "radius": radius}
    centres = _centres(disc, R)
    w = 2 * math.sqrt(3.0) * R
    plate = {"shape": "rectangle", "width": w, "height": platen_height,
             "y0": -platen_height / 2}
    clear = radius + 4 * R
    right = _centres(dict(plate, x0=clear), R)
    left = _centres(dict(plate, x0=-clear - w), R)
    x_right = clear - _touching_offset(centres, right, 2.001 * R, -1.0, axis=0)
    x_left = -clear - w + _touching_offset(centres, left, 2.001 * R, 1.0, axis=0)
    rigid = {"failure": {"model": "none"}}  # the platens do not break
    parts = [dict(disc, name="disc"), dict(plate, name="held", x0=x_left, **rigid),
             dict(plate, name="driven", x0=x_right, **rigid)]
    data = brazilian(radius, R, law=law, E=E, nu=nu, rho=rho,
                     tensile_strength=tensile_strength, speed=speed, end=end, ramp=ramp,
                     friction=friction, frames=frames)
    data["body"]["parts"] = parts
    data["boundary"] = [{"model": "fixed", "face": "held.left"},
                        {"model": "velocity", "face": "driven.right",
                         "velocity": [-speed, 0.0], "ramp_time": ramp}]
    return data


def split_record(sim, radius: float, steps: int = 20, after: int = 400,
                 held: str = "lower.bottom", axis: int = 1):
    """Run until well after the first break in the disc; returns a dict with the time series
    (t [s], P [N], kinetic and elastic energy [J]), the load and time at the first break, the
    peak load, and the broken disc links' midpoints [m]."""
    a, lat = sim.arrays, sim.lattice
    held = lat.faces[held]
    disc_links = np.all(lat.body[lat.links] == 0, axis=1)
    t, P, ke, ee = [], [], [], []
    first = None
    sim.compute_forces()
    dt = sim.dt
    n_after = 0
    while sim.time < sim.scene.time.end:
        sim.advance(steps, dt)
        e = sim.energies()
        t.append(sim.time)
        P.append(-float(a["f"][held, axis].sum()))
        ke.append(e["kinetic"])
        ee.append(e["elastic"])
        broken = (a["intact"] == 0) & disc_links
        if first is None and broken.any():
            first = len(t) - 1
        if first is not None:
            n_after += 1
            if n_after > after:
                break
    broken = np.flatnonzero((a["intact"] == 0) & disc_links)
    mid = 0.5 * (a["X"][lat.links[broken, 0]] + a["X"][lat.links[broken, 1]])
    bt = a["break_time"][broken]
    return {"t": np.array(t), "P": np.array(P), "kinetic": np.array(ke),
            "elastic": np.array(ee), "first": first, "mid": mid,
            "first_mid": mid[bt == bt.min()] if bt.size else mid}
