"""The 3D lattice-inversion check (engine/inversion3d.py): tetrahedra of mutually linked
elements whose signed volume changed sign. Exact geometry: no tolerance beyond the sign of a
triple product (the deformed states below keep every volume far from zero or flip it)."""

import math

import numpy as np
import pytest

from impactdem.analysis import scenes, three_d
from impactdem.engine.inversion3d import (
    TetrahedronCheck,
    inverted_elements,
    lattice_tetrahedra,
    signed_volumes6,
)


@pytest.fixture(scope="module")
def box():
    return scenes.make(three_d.box_scene("mls-stress-3d", 0.3, size=(2, 2, 2)))


def _rotation(angle, axis=(1.0, 2.0, -0.5)):
    a = np.asarray(axis) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def test_the_tetrahedra_are_the_fcc_tetrahedral_holes(box):
    """Every 4-clique of the FCC links is a regular tetrahedron of volume h^3/3; they fill a
    third of the interior (tetrahedral holes 1/3, octahedral 2/3 of space)."""
    lat = box.lattice
    tets, tl = lattice_tetrahedra(lat.n_elements, lat.links)
    v6 = np.empty(len(tets))
    signed_volumes6(lat.positions, tets, v6)
    assert np.allclose(np.abs(v6) / 6.0, lat.spacing ** 3 / 3.0, rtol=1e-12)
    box_volume = 8e-9  # 2 mm cube
    assert np.abs(v6).sum() / 6.0 == pytest.approx(box_volume / 3.0, rel=1e-12)
    # the six links of each tetrahedron join its corners
    ends = np.sort(lat.links[tl], axis=2)
    pairs = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)])
    assert np.array_equal(ends, tets[:, pairs])


@pytest.mark.parametrize("angle", [0.4, 2.5, math.pi])
def test_rotated_and_stretched_lattice_is_not_inverted(box, angle):
    check = TetrahedronCheck.build(box.lattice.positions, box.lattice.links)
    X = box.lattice.positions
    F = _rotation(angle) @ np.diag([1.3, 0.7, 1.1])
    assert check.count(X @ F.T + 1e-3) == (0, -1)


def test_a_mirror_image_inverts_every_tetrahedron(box):
    check = TetrahedronCheck.build(box.lattice.positions, box.lattice.links)
    x = box.lattice.positions * np.array([-1.0, 1.0, 1.0])
    n, first = check.count(x)
    assert n == check.size and first >= 0


def test_a_fold_inverts_the_folded_part_only(box):
    """Folding the upper half (z > z_mid) down through the plane z = z_mid + h/4: the
    tetrahedra entirely above flip (mirror), those entirely below do not."""
    X = box.lattice.positions
    check = TetrahedronCheck.build(X, box.lattice.links)
    h = box.lattice.spacing
    zf = 0.5 * (X[:, 2].min() + X[:, 2].max()) + 0.25 * h
    x = X.copy()
    up = X[:, 2] > zf
    x[up, 2] = 2 * zf - X[up, 2]
    n, first = check.count(x)
    above = up[check.tets].all(axis=1)
    below = (~up[check.tets]).all(axis=1)
    assert n >= above.sum() > 0
    assert not check.flipped[below].any()
    assert check.flipped[above].all()
    assert up[first] or first in check.tets[check.flipped].ravel()


def _centre_element(lat):
    X = lat.positions
    return int(np.argmin(np.linalg.norm(X - X.mean(axis=0), axis=1)))


def test_an_element_pushed_through_its_neighbours_is_caught_where_det_f_is_not(box):
    """One interior element moved 1.5 h along [111], through the face x + y + z = 2 h of one of
    its tetrahedra (at 2/sqrt(3) h = 1.15 h): that tetrahedron flips, but the element's recovered
    F, a least-squares fit over a centred star, stays I (det F = 1): the F-based signal misses
    it."""
    lat = box.lattice
    X = lat.positions
    check = TetrahedronCheck.build(X, lat.links)
    i = _centre_element(lat)
    box.arrays["x"][:] = X
    box.arrays["x"][i] += 1.5 * lat.spacing * np.ones(3) / math.sqrt(3.0)
    n, first = check.count(box.arrays["x"])
    assert n > 0 and i in check.tets[check.flipped].ravel()
    box.compute_forces()
    F, flag = box.arrays["F"], box.arrays["strain.flag"]
    assert np.abs(F[i] - np.eye(3)).max() < 1e-12
    assert inverted_elements(F, flag) == 0
    box.arrays["x"][:] = X


def test_the_documented_miss_an_element_inside_the_octahedral_hole(box):
    """The limitation the module states: moved 1.5 h along [100] the element sits inside the
    octahedral hole centred at (h, 0, 0) (corners 0, 2h e_x, h e_x +- h e_y, h e_x +- h e_z, no
    4-clique): no tetrahedron flips although it has passed its four neighbours at x = h."""
    lat = box.lattice
    check = TetrahedronCheck.build(lat.positions, lat.links)
    x = lat.positions.copy()
    i = _centre_element(lat)
    x[i, 0] += 1.5 * lat.spacing
    assert check.count(x) == (0, -1)
    x[i, 0] += 1.0 * lat.spacing  # 2.5 h: out through the far side, into the next tetrahedra
    assert check.count(x)[0] > 0


def test_broken_links_exclude_their_tetrahedra(box):
    X = box.lattice.positions
    check = TetrahedronCheck.build(X, box.lattice.links)
    x = X * np.array([-1.0, 1.0, 1.0])
    intact = np.ones(box.lattice.n_links, bool)
    intact[check.tet_links[0, 3]] = False  # one link of the first tetrahedron
    n, _ = check.count(x, intact)
    broken = (~intact[check.tet_links]).any(axis=1)
    assert n == check.size - broken.sum() and broken.sum() >= 1
    assert not check.flipped[broken].any()


def test_inverted_elements_counts_det_f_of_fitted_elements_only():
    F = np.tile(np.eye(3), (3, 1, 1))
    F[1, 2, 2] = -0.5
    F[2, 0, 0] = -1.0
    assert inverted_elements(F, np.array([0, 0, 2])) == 1


def test_the_engine_health_check_stops_a_3d_run_on_inverted_tetrahedra():
    """Wired into the engine's health check: a 3D scene with the default ``health.inversion``
    set up as is passes; mirrored, the check stops with a message naming the tetrahedra."""
    from impactdem.engine.simulation import HealthMonitor
    from impactdem.errors import HealthError

    data = three_d.box_scene("mls-stress-3d", 0.3, size=(2, 2, 2))
    data["health"] = {"inversion": "stop"}
    sim = scenes.make(data)
    health = HealthMonitor(0.05, "stop", sim)
    health.check_inversion(sim, 0.0)
    assert health.inverted == 0
    sim.arrays["x"][:, 0] *= -1.0
    with pytest.raises(HealthError, match="lattice tetrahedra are inverted"):
        health.check_inversion(sim, 1e-6)
