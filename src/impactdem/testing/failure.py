"""Conformance checks for failure criteria (kind ``failure``), run through the engine on a small
plane-strain bar of the paper's elastic links (the law every failure model must accept).

Checks (:func:`failure_checks`):

- ``no-break-below-threshold`` (models with a ``tensile_strength``): a uniform uniaxial stress
  of 0.9 sigma_t (affine state, all links): the failure pass changes no failure state (the
  mask, break times, the model's own arrays); at 1.1 sigma_t it changes some;
- ``monotone-damage``: pulled to twice the failure strain and pushed back, a broken link never
  heals (the intact mask only loses links), break times never change once set, and every
  element's damage never decreases;
- ``dissipation-non-negative``: the fracture energy bucket never decreases from frame to frame
  and the energy balance closes within 2 % (the bookkeeping the models feed).
"""

from __future__ import annotations

import attrs
import numpy as np

from .checks import Check

E, RHO, NU = 200e9, 8000.0, 0.2  # Pa, kg/m^3
W, H = 2e-3, 8e-3  # m


def bar_scene(model, *, end_factor: float = 1.0, reverse: bool = False) -> dict:
    """The bar, with ``model`` (an instance) as its failure criterion; pulled to twice the
    failure strain of ``tensile_strength`` (100 MPa if the model has none) over 40 transits."""
    st = float(getattr(model, "tensile_strength", 100e6))
    T = 40 * H / (E / RHO) ** 0.5
    v = 2 * st / E * H / T
    table = {"model": model.name}
    table.update({f.name: getattr(model, f.name) for f in attrs.fields(type(model))
                  if f.init and not f.name.startswith("_")})
    bcs = [{"model": "fixed", "face": "bottom", "components": ["y"]},
           {"model": "velocity", "face": "top", "velocity": [0.0, v], "components": ["y"],
            "ramp_time": 0.2 * T}]
    return {"name": "kit-failure", "body": {"shape": "rectangle", "width": W, "height": H},
            "lattice": {"elements_across": 4},
            "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                         "poisson_ratio": NU},
            "link_law": {"model": "elastic"}, "failure": table, "boundary": bcs,
            "time": {"end": end_factor * T}, "output": {"frames": 10}}


def _sim(model, **kw):
    from ..analysis import scenes

    return scenes.make(bar_scene(model, **kw))


def check_no_break_below_threshold(model) -> None:
    st = getattr(model, "tensile_strength", None)
    if st is None or getattr(model, "weibull_modulus", 0.0):
        return  # no deterministic threshold to test
    for factor, expect in ((0.9, False), (1.1, True)):
        sim = _sim(model)
        a = sim.arrays
        eps = factor * st / E * (1 - NU * NU)  # plane-strain uniaxial stress: (1 - nu^2) s / E
        a["x"][:, 1] = a["X"][:, 1] * (1 + eps)
        a["x"][:, 0] = a["X"][:, 0] * (1 - NU / (1 - NU) * eps)
        sim.compute_forces()
        watched = [k for k in a if k in ("intact", "break_time", "link_scale")
                   or k.startswith("failure.") and k != "failure.sigma"]
        before = {k: a[k].copy() for k in watched}
        sim.module.failure(0.0, 0.0, *sim.args())
        changed = [k for k in watched
                   if not np.array_equal(a[k], before[k], equal_nan=a[k].dtype.kind == "f")]
        assert bool(changed) == expect, (f"uniform uniaxial stress {factor} sigma_t: the "
                                         f"failure pass changed {changed or 'nothing'}")


def check_monotone_damage(model) -> None:
    sim = _sim(model)
    a = sim.arrays
    sim.compute_forces()
    T = sim.scene.time.end
    seen_intact = a["intact"].copy()
    seen_time = a["break_time"].copy()
    seen_damage = a["damage"].copy()
    steps = 20
    dt = 0.5 * sim.dt_crit
    v_top = [b for b in sim.scene.boundary if b.name == "velocity"][0]
    key = [k for k in a if k.endswith(".params") and k.startswith("boundary1")][0]
    while sim.time < 1.5 * T:
        if sim.time > T:  # push back
            a[key][3] = -abs(v_top.velocity[1])
        sim.advance(steps, dt)
        assert np.all(a["intact"] <= seen_intact), "a broken link healed"
        was = np.isfinite(seen_time)
        assert np.array_equal(a["break_time"][was], seen_time[was]), "a break time changed"
        assert np.all(a["damage"] >= seen_damage - 1e-15), "damage decreased"
        seen_intact, seen_time, seen_damage = (a["intact"].copy(), a["break_time"].copy(),
                                               a["damage"].copy())


def check_dissipation_non_negative(model) -> None:
    sim = _sim(model, end_factor=1.5)
    last = [0.0]

    class Watch:
        def write_frame(self, s, e):
            assert e["fracture"] >= last[0] - 1e-12 * max(1.0, abs(last[0])), \
                "the fracture energy decreased"
            last[0] = e["fracture"]

    summary = sim.run(writer=Watch())
    assert summary["energy"]["fracture"] >= 0.0
    assert abs(summary["energy_balance_error"]) < 0.02, summary["energy_balance_error"]


def failure_checks(model, **_):
    """The checks that apply to ``model`` (module docstring), as :class:`Check` records."""
    yield Check("no-break-below-threshold", check_no_break_below_threshold)
    yield Check("monotone-damage", check_monotone_damage)
    yield Check("dissipation-non-negative", check_dissipation_non_negative)
