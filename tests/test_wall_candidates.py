"""The walls' parallel variants (models/wall_candidates.py): they find the elements at the wall on
the threads and run the serial body over them, so every output (forces, the normal-force total,
the energies, the friction history) must equal the serial kernel's bit for bit, at 1 and at 2
threads. The states are random, with elements in contact, elements clear of the wall, and
(friction) elements whose spring must unload on lift-off, so a candidate pass that missed any of
them would change an output."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from impactdem.models import boundaries, boundaries3d, wall_end_offset
from impactdem.models.wall_candidates import no_deformation, no_history, touching

N = 3000  # more than wall_candidates.CHUNKS elements per chunk, several chunks in contact
THREADS = sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)})


def _state(dim: int, seed: int):
    rng = np.random.default_rng(seed)
    x = rng.random((N, dim))
    offset = rng.uniform(0.0, 0.01, N)
    offset[rng.random(N) < 0.2] = 0.0  # end half cells: no offset
    F = np.eye(dim) + 0.2 * rng.standard_normal((N, dim, dim))
    ptr = np.arange(0, 6 * N + 1, 6, dtype=np.int64)
    idx = rng.integers(0, N, 6 * N)
    grad = rng.standard_normal((6 * N, dim))
    sign = np.where(rng.random(6 * N) < 0.3, -1.0, 1.0)
    sign3 = np.where(rng.random((6 * N, dim)) < 0.3, -1.0, 1.0)
    return dict(x=x, v=rng.standard_normal((N, dim)), f=rng.standard_normal((N, dim)),
                offset=offset, stiffness=rng.uniform(1e6, 2e6, N), F=F, ptr=ptr, idx=idx,
                grad=grad, sign=sign, sign3=sign3, rng=rng)


def _params(axis: int, sign: float):
    # the wall at 0.05 on its axis (sign +1: the body above it), mu = 0.3, tangential ratio 0.5
    return np.array([axis, 0.05 if sign > 0 else 0.95, sign, 0.0, 0.3, 0.5])


def _slip(s, shape):
    slip = np.zeros(shape)
    held = s["rng"].random(N) < 0.1  # a history on 10 % of the elements, most of them clear
    slip[held] = 1e-4 * s["rng"].standard_normal(slip[held].shape)
    return slip


CASES = {
    "rigid-wall": (2, lambda s: (s["x"], s["f"], s["offset"], s["stiffness"], _params(1, 1.0)),
                   boundaries.wall_forces, boundaries.wall_forces_parallel),
    "rigid-wall friction": (
        2, lambda s: (s["x"], s["v"], s["f"], s["offset"], s["stiffness"], _slip(s, N),
                      np.zeros(9), _params(1, 1.0), 1e-7),
        boundaries.wall_forces_friction, boundaries.wall_forces_friction_parallel),
    "deformed end offset": (
        2, lambda s: (s["x"], s["f"], s["F"], s["offset"], s["stiffness"], s["ptr"], s["idx"],
                      s["grad"], s["sign"], _params(1, -1.0)),
        wall_end_offset.wall_forces_deformed, wall_end_offset.wall_forces_deformed_parallel),
    "deformed end offset 3D": (
        3, lambda s: (s["x"], s["f"], s["F"], s["offset"], s["stiffness"], s["ptr"], s["idx"],
                      s["grad"], s["sign3"], _params(2, 1.0)),
        wall_end_offset.wall_forces_deformed3, wall_end_offset.wall_forces_deformed3_parallel),
    "rigid-wall friction 3D": (
        3, lambda s: (s["x"], s["v"], s["f"], s["offset"], s["stiffness"], _slip(s, (N, 2)),
                      np.zeros(9), _params(0, 1.0), 1e-7),
        boundaries3d.wall_forces_friction3, boundaries3d.wall_forces_friction3_parallel),
}


@pytest.mark.parametrize("threads", THREADS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_parallel_wall_equals_the_serial_kernel_bit_for_bit(case, threads):
    dim, make, serial, parallel = CASES[case]
    args = make(_state(dim, seed=len(case)))
    mine = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
    e_serial = serial(*args)
    numba.set_num_threads(threads)
    try:
        e_parallel = parallel(*mine)
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert e_serial > 0.0  # some elements are in contact
    assert e_parallel == e_serial
    for a, b in zip(args, mine, strict=True):
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(b, a)


def test_candidates_are_the_touching_elements_and_the_held_histories():
    s = _state(2, seed=1)
    x, offset, F = s["x"], s["offset"], s["F"]
    axis, pos, sign = 1, 0.05, 1.0
    gap = sign * (pos - x[:, axis])
    rigid = np.flatnonzero(gap + offset > 0.0)
    deformed = np.flatnonzero(gap + np.where(offset > 0.0,
                                             offset * np.maximum(F[:, axis, axis], 0.0),
                                             offset) > 0.0)
    assert 0 < rigid.size < N // 10 and not np.array_equal(rigid, deformed)
    np.testing.assert_array_equal(touching(x, offset, no_deformation(x), no_history(), axis, pos,
                                           sign), rigid)
    np.testing.assert_array_equal(touching(x, offset, F, no_history(), axis, pos, sign), deformed)
    slip = _slip(s, (N, 2))
    held = np.union1d(rigid, np.flatnonzero(np.any(slip != 0.0, axis=1)))
    np.testing.assert_array_equal(touching(x, offset, no_deformation(x), slip, axis, pos, sign),
                                  held)
