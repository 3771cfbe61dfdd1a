"""Conformance checks for link laws (kind ``link_law``) on a small free plane-strain patch.

The law runs in a real :class:`impactdem.engine.Simulation` (its own kernels, the strain
recovery it asks for, an elastic material with nu inside its declared ``stable_nu`` range), no
boundary conditions. Displacements are drawn from a seeded generator (``SEEDS``). Checks
(:func:`link_law_checks`), with f_ref the largest force under a uniform 1e-3 stretch:

- ``zero-force-at-reference``: |f(X)| <= ``REFERENCE_TOL`` f_ref;
- ``rigid-translation``: x = X + c (|c| up to 10 x the body size): |f| <= ``RIGID_TOL`` f_ref;
- ``rigid-rotation`` (laws that do not declare ``objective = False``): x = Q X + c for angles up to
  pi: |f| <= ``RIGID_TOL`` f_ref;
- ``energy-consistency``: f = -dE/dx along random directions, E the potential the kernels
  return, by central differences with h = 1e-6 R at a random state of strain ~1e-4, to
  ``ENERGY_TOL`` relative (O(h^2) truncation ~1e-10, round-off ~1e-12);
- ``total-force-zero``: |sum f| <= ``BALANCE_TOL`` sum |f| at random states;
- ``symmetric-stiffness``: the assembled stiffness at the reference (central differences,
  :func:`impactdem.analysis.stability.assembled_stiffness`) has asymmetry < ``SYMMETRY_TOL``;
- ``stable-nu-census``: inside ``stable_nu`` the free patch has no negative stiffness eigenvalue
  and exactly the rigid zero modes (3; 2 for a law with ``objective = False``); if the range
  ends below nu = 0.49, there is a negative eigenvalue at nu = 0.49 (the claim is not too
  modest... nor too bold: the census decides).
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from ..analysis import scenes, stability
from ..config import scene_from_dict
from ..engine import Simulation
from ..plugins import get_plugins
from .checks import Check

SEEDS = (0, 1, 2)
REFERENCE_TOL = 1e-10
RIGID_TOL = 1e-8
ENERGY_TOL = 1e-6
BALANCE_TOL = 1e-10
SYMMETRY_TOL = 1e-6
ACROSS, ROWS = 6, 3
NU_OUTSIDE = 0.49


def nu_inside(law) -> float:
    lo, hi = getattr(law, "stable_nu", (-1.0, 0.5))
    return min(0.2, hi - 0.02) if hi > lo + 0.04 else 0.5 * (lo + hi)


def simulation(law, nu: float | None = None, material: dict | None = None) -> Simulation:
    """A free plane-strain patch running ``law`` (an instance; need not be registered)."""
    nu = nu_inside(law) if nu is None else nu
    data = scenes.patch("elastic", nu, across=ACROSS, rows=ROWS, material=material)
    scene = scene_from_dict(data, get_plugins().registry, source="<link-law kit>")
    needs = getattr(law, "needs_strain_recovery", lambda space: False)
    strain = scene.strain_recovery
    if strain is None and needs(scene.lattice.build(scene.shape).space):
        strain = get_plugins().registry.get("strain_recovery", "least-squares").cls()
    return Simulation(attrs.evolve(scene, link_law=law, strain_recovery=strain))


def _forces(sim, x) -> tuple[np.ndarray, float]:
    """(f, potential energy) at positions x; the state is restored afterwards."""
    a = sim.arrays
    saved = {k: v.copy() for k, v in a.items()}
    a["x"][:] = x
    a["energy"][:] = 0.0
    sim.module.forces(0.0, 0.0, *sim.args())
    f, e = a["f"].copy(), float(a["energy"][1] + a["energy"][2])
    for k, v in saved.items():
        a[k][...] = v
    return f, e


def force_scale(sim) -> float:
    X = sim.arrays["X"]
    c = X.mean(axis=0)
    return float(np.abs(_forces(sim, c + (X - c) * (1.0 + 1e-3))[0]).max())


def _random_state(sim, seed: int, strain: float = 1e-4) -> np.ndarray:
    rng = np.random.default_rng(seed)
    X = sim.arrays["X"]
    G = strain * rng.standard_normal((2, 2))
    R = sim.lattice.section_radius
    return X + (X - X.mean(axis=0)) @ G.T + strain * R * rng.standard_normal(X.shape)


def check_zero_force_at_reference(law) -> None:
    sim = simulation(law)
    f, _ = _forces(sim, sim.arrays["X"])
    err = float(np.abs(f).max()) / force_scale(sim)
    assert err <= REFERENCE_TOL, f"force at the reference state: {err:.3g} f_ref"


def check_rigid_translation(law) -> None:
    sim = simulation(law)
    X, scale = sim.arrays["X"], force_scale(sim)
    size = float(np.ptp(X, axis=0).max())
    for seed in SEEDS:
        c = 10.0 * size * np.random.default_rng(seed).uniform(-1, 1, 2)
        err = float(np.abs(_forces(sim, X + c)[0]).max()) / scale
        assert err <= RIGID_TOL, f"rigid translation by {c} m: force {err:.3g} f_ref"


def check_rigid_rotation(law) -> None:
    sim = simulation(law)
    X, scale = sim.arrays["X"], force_scale(sim)
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        th = rng.uniform(-math.pi, math.pi)
        Q = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        x = X @ Q.T + rng.uniform(-1, 1, 2) * 1e-3
        err = float(np.abs(_forces(sim, x)[0]).max()) / scale
        assert err <= RIGID_TOL, f"rigid rotation by {th:.3f} rad: force {err:.3g} f_ref"


def check_energy_consistency(law) -> None:
    sim = simulation(law)
    h = 1e-6 * sim.lattice.section_radius
    for seed in SEEDS:
        x = _random_state(sim, seed)
        f, _ = _forces(sim, x)
        d = np.random.default_rng(seed + 100).standard_normal(x.shape)
        d /= np.linalg.norm(d)
        ep, em = _forces(sim, x + h * d)[1], _forces(sim, x - h * d)[1]
        dE = (ep - em) / (2 * h)
        work = -float(np.sum(f * d))
        err = abs(dE - work) / max(abs(work), 1e-300)
        assert err <= ENERGY_TOL, f"f . d = {work:.6g} N but -dE/dd = {-dE:.6g} N ({err:.2g})"


def check_total_force_zero(law) -> None:
    sim = simulation(law)
    for seed in SEEDS:
        f, _ = _forces(sim, _random_state(sim, seed))
        err = float(np.abs(f.sum(axis=0)).max() / np.abs(f).sum())
        assert err <= BALANCE_TOL, f"net force {f.sum(axis=0)} N ({err:.3g} of sum |f|)"


def check_symmetric_stiffness(law) -> None:
    census = stability.eigen_census(stability.assembled_stiffness(simulation(law)))
    assert census["asymmetry"] < SYMMETRY_TOL, f"stiffness asymmetry {census['asymmetry']:.3g}"


def check_stable_nu_census(law) -> None:
    lo, hi = getattr(law, "stable_nu", (-1.0, 0.5))
    zero = 3 if getattr(law, "objective", True) else 2
    nu = nu_inside(law)
    c = stability.eigen_census(stability.assembled_stiffness(simulation(law, nu)))
    assert c["negative"] == 0, f"declared stable for {lo} < nu <= {hi}, but at nu = {nu} the " \
        f"free patch has {c['negative']} negative stiffness eigenvalues"
    assert c["zero"] == zero, f"{c['zero']} zero modes at nu = {nu}, expected {zero} rigid modes"
    if hi < NU_OUTSIDE:
        c = stability.eigen_census(stability.assembled_stiffness(simulation(law, NU_OUTSIDE)))
        assert c["negative"] > 0, f"declared unstable above nu = {hi}, but the census at nu = " \
            f"{NU_OUTSIDE} finds no negative eigenvalue: widen stable_nu"


def link_law_checks(law, **_):
    """The checks that apply to ``law`` (module docstring), as :class:`Check` records."""
    yield Check("zero-force-at-reference", check_zero_force_at_reference)
    yield Check("rigid-translation", check_rigid_translation)
    if getattr(law, "objective", True):
        yield Check("rigid-rotation", check_rigid_rotation)
    yield Check("energy-consistency", check_energy_consistency)
    yield Check("total-force-zero", check_total_force_zero)
    yield Check("symmetric-stiffness", check_symmetric_stiffness)
    yield Check("stable-nu-census", check_stable_nu_census)
