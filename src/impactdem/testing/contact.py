"""Conformance checks for contact laws (kind ``contact``), run through the engine on two
single-element plane-strain bodies (a pair with nothing but contact between them).

Checks (:func:`contact_checks`):

- ``no-force-when-apart``: two elements a quarter R beyond touching, at rest: no force, no
  contact potential;
- ``coulomb-cone`` (models with a ``friction`` coefficient): an oblique impact; at every step of
  the contact the tangential force on each element is at most mu times the normal force
  (relative 1e-9);
- ``dissipation-non-negative``: the damping and friction buckets never decrease over the impact
  and the energy balance closes within 1 %; momentum is conserved to 1e-12 relative.
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from .checks import Check

R = 0.5e-3  # m
E, RHO, NU = 200e9, 8000.0, 0.25


def pair_scene(model, *, gap: float, velocity=(0.0, 0.0)) -> dict:
    """Two one-element bodies, ``b`` above ``a`` with surfaces ``gap`` R apart, ``b`` moving at
    ``velocity`` [m/s]."""
    cell = {"shape": "rectangle", "width": math.sqrt(3.0) * R, "height": 2 * R}
    table = {"model": model.name}
    table.update({f.name: getattr(model, f.name) for f in attrs.fields(type(model))
                  if f.init and not f.name.startswith("_")})
    parts = [dict(cell, name="a", y0=0.0),
             dict(cell, name="b", y0=2 * R + gap * R, velocity=list(velocity))]
    return {"name": "kit-contact", "body": {"shape": "bodies", "parts": parts},
            "lattice": {"section_radius": R},
            "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                         "poisson_ratio": NU},
            "link_law": {"model": "elastic"}, "contact": table, "time": {"end": 1e-6}}


def _sim(model, **kw):
    from ..analysis import scenes

    return scenes.make(pair_scene(model, **kw))


def check_no_force_when_apart(model) -> None:
    sim = _sim(model, gap=0.25)
    f = sim.compute_forces()
    assert np.abs(f).max() == 0.0, f"force {np.abs(f).max():.3g} N between separated elements"
    assert sim.energies()["contact_potential"] == 0.0


def _impact(model, check_step=None):
    sim = _sim(model, gap=0.05, velocity=(1.5, -2.0))
    a = sim.arrays
    sim.compute_forces()
    dt = 0.25 * sim.dt_crit
    p0 = (a["mass"][:, None] * a["v"]).sum(0)
    last = {"dissipated": 0.0, "friction": 0.0}
    for _ in range(4000):
        sim.advance(1, dt)
        e = sim.energies()
        for k in last:
            assert e[k] >= last[k] - 1e-15, f"the {k} energy decreased"
            last[k] = e[k]
        if check_step is not None:
            check_step(sim)
        d = a["x"][1] - a["x"][0]
        if np.linalg.norm(d) > 2.2 * R and np.dot(a["v"][1] - a["v"][0], d) > 0 \
                and last["dissipated"] + last["friction"] + e["kinetic"] > 0:
            break
    p1 = (a["mass"][:, None] * a["v"]).sum(0)
    scale = float(np.abs(a["mass"][:, None] * a["v"]).sum()) or 1.0
    assert np.abs(p1 - p0).max() <= 1e-12 * scale, "momentum not conserved"
    return sim


def check_coulomb_cone(model) -> None:
    mu = getattr(model, "friction", None)
    if not mu:
        return

    def cone(sim):
        a = sim.arrays
        d = a["x"][1] - a["x"][0]
        n = d / np.linalg.norm(d)
        f = a["f"][1]
        fn = float(np.dot(f, n))
        ft = float(np.linalg.norm(f - fn * n))
        assert ft <= mu * max(fn, 0.0) * (1 + 1e-9) + 1e-300, \
            f"tangential {ft:.6g} N above mu f_n = {mu * fn:.6g} N"

    _impact(model, cone)


def check_dissipation_non_negative(model) -> None:
    sim = _impact(model)
    a = sim.arrays
    ke0 = 0.5 * a["mass"][1] * (1.5 ** 2 + 2.0 ** 2)
    assert abs(sim.energies()["total"] - ke0) <= 0.01 * ke0, "energy balance off by > 1 %"


def contact_checks(model, **_):
    """The checks that apply to ``model`` (module docstring), as :class:`Check` records."""
    yield Check("no-force-when-apart", check_no_force_when_apart)
    yield Check("coulomb-cone", check_coulomb_cone)
    yield Check("dissipation-non-negative", check_dissipation_non_negative)
