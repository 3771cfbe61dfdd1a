"""rigid-wall-3d with the end offset carried by the recovered F (models/wall_end_offset.py,
wall_forces_deformed3), on a quarter cylinder with symmetry planes (mirror ghosts in the strain
operator, so the reflections of the operator entries are exercised).

Checks: (1) the forces are the exact gradient of the stored energy (elastic + wall penalty) on a
randomly deformed quarter bar pressed into the wall, central differences, relative 1e-5 (step
1e-10 m on forces of ~1e3 N: truncation ~1e-9, round-off ~1e-7 of the force); (2) a bar
compressed uniformly along z with its deformed end face exactly on the wall feels no wall force
with the deformed offset, while the rigid reference offset pushes (the Taylor R_max deficit,
docs/validation.md §12, §13.8); (3) the wall's declared stable-step bound is an upper bound of
the largest eigenvalue of M^-1 K_wall (rank one per contact), checked by assembling K_wall.
"""

import numpy as np
import pytest

from impactdem.analysis import scenes


def _scene(end_offset="deformed", n=3):
    return {"name": "q3wall",
            "body": {"shape": "cylinder-3d", "radius": 1.0e-3, "length": 1.5e-3,
                     "symmetry": ["x", "y"]},
            "lattice": {"model": "fcc", "elements_across": n},
            "material": {"model": "elastic", "density": 8930.0, "youngs_modulus": 117e9,
                         "poisson_ratio": 0.3},
            "strain_recovery": {"model": "least-squares-3d"},
            "link_law": {"model": "mls-stress-3d"},
            "boundary": [{"model": "symmetry-plane", "axis": "x"},
                         {"model": "symmetry-plane", "axis": "y"},
                         {"model": "rigid-wall-3d", "axis": "z", "position": 0.0,
                          "end_offset": end_offset}],
            "time": {"end": 1e-7}, "output": {"frames": 1}, "health": {"inversion": "off"}}


def _potential(sim):
    sim.arrays["energy"][:] = 0.0
    sim.compute_forces()
    e = sim.energies()
    return e["elastic"] + e["boundary_potential"]


def _wall_key(sim):
    return next(k for k in sim.arrays if k.endswith(".params") and k.startswith("boundary")
                and sim.arrays[k].size == 4 and sim.arrays[k][0] == 2.0)


def test_wall_forces_are_the_gradient_of_the_energy():
    sim = scenes.make(_scene())
    a = sim.arrays
    X = a["X"]
    R = sim.lattice.section_radius
    rng = np.random.default_rng(5)
    x = X @ np.diag([1.04, 1.03, 0.85]).T + 0.05 * R * rng.standard_normal(X.shape)
    x[:, 2] -= 0.1 * R  # press the wall layer in
    on_x = sim.lattice.faces["symmetry-x"]
    on_y = sim.lattice.faces["symmetry-y"]
    x[on_x, 0] = X[on_x, 0]  # stay on the symmetry planes (their ghosts are mirror images)
    x[on_y, 1] = X[on_y, 1]
    a["x"][:] = x
    _potential(sim)
    assert a[_wall_key(sim)][3] > 0.0  # the wall pushes
    f = a["f"].copy()
    bottom = np.flatnonzero(X[:, 2] < 1.5 * sim.lattice.spacing)
    ptr, idx = a["strain.ptr"], a["strain.idx"]
    neigh = np.unique(np.concatenate([idx[ptr[i]:ptr[i + 1]] for i in bottom]))
    h = 1e-10
    checked = 0
    for i in np.union1d(bottom, neigh):
        for c in range(3):
            a["x"][i, c] = x[i, c] + h
            ep = _potential(sim)
            a["x"][i, c] = x[i, c] - h
            em = _potential(sim)
            a["x"][i, c] = x[i, c]
            fd = -(ep - em) / (2 * h)
            assert f[i, c] == pytest.approx(fd, rel=1e-5, abs=1e-6 * np.abs(f).max())
            checked += 1
    assert checked >= 30


def test_compressed_end_face_on_the_wall_is_force_free():
    """x = diag(1, 1, 0.7) X: the end face of every full cell of the wall layer lies on z = 0.
    The deformed offset leaves only round-off (F_zz = 0.7 to 1e-16: a penetration of ~1e-20 m);
    the rigid offset holds each full cell 0.3 h above its end face and pushes with k 0.3 h."""
    totals = {}
    for end_offset in ("deformed", "reference"):
        sim = scenes.make(_scene(end_offset))
        a = sim.arrays
        a["x"][:] = a["X"] @ np.diag([1.0, 1.0, 0.7]).T
        _potential(sim)
        totals[end_offset] = a[_wall_key(sim)][3]
    assert totals["reference"] > 0.0
    assert totals["deformed"] < 1e-12 * totals["reference"]


def test_stable_step_bound_covers_the_wall_stiffness():
    """omega2_bound3 >= the largest eigenvalue of M^-1 K_wall (K_wall by central differences
    of the wall forces alone, every wall-row element in contact)."""
    from impactdem.models import wall_end_offset as w

    sim = scenes.make(_scene())
    a = sim.arrays
    key = _wall_key(sim)
    pre = key[: -len("params")]
    offset, stiff = a[pre + "offset"], a[pre + "stiffness"]
    n = a["x"].shape[0]
    base = a["X"].copy()
    base[:, 2] -= 0.2 * sim.lattice.spacing  # everything near the face in contact
    eps = 1e-9
    K = np.zeros((n, n))  # the z-z block (the wall acts along z only)
    for i in range(n):
        cols = []
        for s in (1.0, -1.0):
            x = base.copy()
            x[i, 2] += s * eps
            a["x"][:] = x
            sim.module.internal_forces(0.0, 0.0, *sim.args())  # F at x
            f = np.zeros_like(x)
            w.wall_forces_deformed3(x, f, a["F"], offset, stiff, a["strain.ptr"],
                                    a["strain.idx"], a["strain.grad"], a["strain.sign3"],
                                    a[key].copy())
            cols.append(f[:, 2])
        K[:, i] = -(cols[0] - cols[1]) / (2 * eps)
    m = a["mass"]
    lam = np.linalg.eigvals(K / np.sqrt(m)[:, None] / np.sqrt(m)[None, :]).real.max()
    bound = w.omega2_bound3(offset, stiff, m, a["strain.ptr"], a["strain.idx"],
                            a["strain.grad"], a["strain.sign3"], 2)
    assert lam > 0.0
    assert bound >= lam * (1 - 1e-6)


def test_quarter_wall_forces_are_the_whole_bodys_share():
    """Mirror-symmetric deformation pressed into the wall: the quarter's forces (elastic +
    wall, F-carried offsets) equal the whole cylinder's on interior elements and half of them
    per symmetry plane an element lies on (its cell, links and wall footprint are halved), to
    1e-9 of the largest force (round-off of the mirror ghosts' fits)."""
    from impactdem.analysis import three_d

    MM = 1e-3
    whole = _scene()
    whole["body"] = dict(whole["body"], symmetry=[])
    whole["boundary"] = whole["boundary"][2:]
    sims = [scenes.make(whole), scenes.make(_scene())]
    for sim in sims:
        a = sim.arrays
        a["x"][:] = a["X"] + three_d.mirror_symmetric_field(a["X"])
        a["x"][:, 2] -= 0.1 * sim.lattice.spacing
    Xf, Xq = sims[0].lattice.positions, sims[1].lattice.positions
    key = {tuple(np.round(p / MM, 9)): i for i, p in enumerate(Xf)}
    match = np.array([key[tuple(np.round(p / MM, 9))] for p in Xq])
    ff, fq = sims[0].compute_forces()[match], sims[1].compute_forces()
    assert sims[1].arrays[_wall_key(sims[1])][3] > 0.0
    planes = np.sum(np.abs(Xq[:, :2]) < 1e-12, axis=1)
    scale = np.abs(ff).max()
    expect = ff * 0.5 ** planes[:, None]
    free = np.ones_like(fq, dtype=bool)  # the plane-normal components are the constraint's
    free[:, 0] &= np.abs(Xq[:, 0]) > 1e-12
    free[:, 1] &= np.abs(Xq[:, 1]) > 1e-12
    assert np.abs(fq - expect)[free].max() < 1e-9 * scale
