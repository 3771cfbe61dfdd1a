"""The row-scheduled ``_parallel`` variants of the internal kernels (hoop terms of ``elastic`` and
``mls-shear``, ``mls-stress-3d``'s stress scatter) against their serial kernels, on a random
banded strain operator whose row schedule has many chunks in two colours: the forces and dE/dF
must be bit-identical at 1 and 2 threads (the chunks of a colour touch disjoint elements and
every element receives its additions in one fixed order), and equal to the serial kernel to
round-off, 1e-12 of the largest force (a few ulps per addition; a missing or doubled term, or a
race, is far larger). The energies are summed per thread: equal to round-off.
tests/test_threads.py runs the whole parallel step of the ring formulation."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from impactdem.engine.schedule import pack_rows_schedule, unpack_rows_schedule
from impactdem.models import plasticity3d
from impactdem.models.links import elastic, mls_shear, mls_stress3d
from impactdem.models.strain import least_squares3d

N = 4000
BAND = 40  # stencil entries within +-BAND elements: chunks of 3 BAND rows
THREADS = sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)})


def _operator(dim: int, rng):
    rows = [np.unique(np.clip(i + rng.integers(-BAND, BAND + 1, 10), 0, N - 1)) for i in range(N)]
    ptr = np.concatenate([[0], np.cumsum([r.size for r in rows])]).astype(np.int64)
    idx = np.concatenate(rows).astype(np.int64)
    grad = rng.standard_normal((idx.size, dim))
    sign = np.where(rng.random(idx.size) < 0.2, -1.0, 1.0)
    sign3 = np.where(rng.random((idx.size, 3)) < 0.2, -1.0, 1.0)
    return ptr, idx, grad, sign, sign3, pack_rows_schedule(ptr, idx)


def _state(dim: int, seed: int):
    rng = np.random.default_rng(seed)
    ptr, idx, grad, sign, sign3, rows = _operator(dim, rng)
    start, order, cptr = unpack_rows_schedule(rows)
    assert start.size - 1 >= 8 and cptr.size - 1 == 2  # many chunks, two colours
    X = np.column_stack([rng.uniform(1e-3, 2e-3, N), rng.uniform(0.0, 1e-2, N)])
    X3 = np.column_stack([X, rng.uniform(0.0, 1e-2, N)])
    return dict(X=X, x=X * (1.0 + 1e-3 * rng.standard_normal((N, 2))), f=np.zeros((N, dim)),
                X3=X3, x3=X3 * (1.0 + 1e-3 * rng.standard_normal((N, 3))),
                flag=np.where(rng.random(N) < 0.05, 2, 0).astype(np.int8),
                sigma=np.zeros((N, 6)), state=np.tile(np.r_[np.eye(3).ravel(), 0.0], (N, 1)),
                energy=np.zeros(9),
                volume=rng.uniform(1e-12, 2e-12, N),
                F=np.eye(dim) + 1e-3 * rng.standard_normal((N, dim, dim)),
                P=1e8 * rng.standard_normal((N, dim, dim)),
                dEdF=1e-3 * rng.standard_normal((N, dim, dim)),
                ep=1e-4 * rng.standard_normal((N, 5)), ptr=ptr, idx=idx, grad=grad, sign=sign,
                sign3=sign3, rows=rows)


CASES = {
    "elastic hoop": (2, lambda s: (s["x"], s["X"], s["f"], s["volume"], s["F"], s["ptr"],
                                   s["idx"], s["grad"], s["sign"], s["dEdF"],
                                   np.array([80e9, 40e9]), s["rows"]),
                     elastic.hoop_forces, elastic.hoop_forces_parallel),
    "mls-shear hoop": (2, lambda s: (s["x"], s["X"], s["f"], s["volume"], s["F"], s["ptr"],
                                     s["idx"], s["grad"], s["sign"], s["dEdF"], s["ep"],
                                     np.array([1.0, 80e9, 40e9]), s["rows"]),
                       mls_shear.mls_shear_elements, mls_shear.mls_shear_elements_parallel),
    "mls-stress-3d scatter": (3, lambda s: (s["f"], s["volume"], s["P"], s["ptr"], s["idx"],
                                            s["grad"], s["sign3"], s["dEdF"], s["rows"]),
                              mls_stress3d.element_stress_forces3,
                              mls_stress3d.element_stress_forces3_parallel),
}

#: element-parallel variants: every output bit for bit (energies to round-off)
ELEMENTWISE = {
    "least-squares-3d gradient": (3, lambda s: (s["x3"], s["X3"], np.zeros((N, 3, 3)), s["ptr"],
                                                s["idx"], s["grad"], s["sign3"]),
                                  least_squares3d.apply_gradient3,
                                  least_squares3d.apply_gradient3_parallel),
    "J2 Hencky 3D": (3, lambda s: (np.eye(3) + 0.02 * np.random.default_rng(5).standard_normal(
                                       (N, 3, 3)), s["volume"], s["flag"], np.zeros((N, 3, 3)),
                                   s["sigma"], s["state"], s["energy"],
                                   np.array([140e9, 45e9, 3e8, 1e9])),
                     plasticity3d.j2_hencky_stress3, plasticity3d.j2_hencky_stress3_parallel),
}


def _call(fn, args, threads):
    mine = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
    numba.set_num_threads(threads)
    try:
        e = fn(*mine)
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return e, mine


@pytest.mark.parametrize("case", sorted(CASES))
def test_parallel_variant_is_thread_count_independent_and_equals_the_serial_kernel(case):
    dim, make, serial, parallel = CASES[case]
    args = make(_state(dim, seed=len(case)))
    e_s, out_s = _call(serial, args, 1)
    runs = [_call(parallel, args, t) for t in THREADS]
    f_s = out_s[2] if dim == 2 else out_s[0]
    scale = np.abs(f_s).max()
    assert scale > 0.0
    for e_p, out_p in runs:
        for a, b in zip(out_p, runs[0][1], strict=True):  # 1 against 2 threads: bit for bit
            if isinstance(a, np.ndarray):
                np.testing.assert_array_equal(a, b)
        f_p = out_p[2] if dim == 2 else out_p[0]
        np.testing.assert_allclose(f_p, f_s, rtol=0.0, atol=1e-12 * scale)
        assert e_p == pytest.approx(e_s, rel=1e-12, abs=1e-300)


@pytest.mark.parametrize("case", sorted(ELEMENTWISE))
def test_elementwise_parallel_variant_equals_the_serial_kernel(case):
    dim, make, serial, parallel = ELEMENTWISE[case]
    args = make(_state(dim, seed=len(case)))
    e_s, out_s = _call(serial, args, 1)
    for threads in THREADS:
        e_p, out_p = _call(parallel, args, threads)
        for a, b, name in zip(out_p, out_s, range(len(args)), strict=True):
            if isinstance(a, np.ndarray) and a.shape != (9,):  # all but the energy buckets
                np.testing.assert_array_equal(a, b, err_msg=f"argument {name}")
        assert e_p == pytest.approx(e_s, rel=1e-12, abs=1e-300)
        if case.startswith("J2"):  # the plastic work bucket, summed per thread
            assert out_s[6][4] > 0.0  # elements yielded
            np.testing.assert_allclose(out_p[6], out_s[6], rtol=1e-12)


# -- the failure checks, the contact pairs and the relaxation damping (session 21) ------------
# Each parallel variant runs the serial kernel's arithmetic in the same order (fixed chunks, the
# pair schedule's colours, the links of an element in link order), so every output must equal
# the serial kernel's bit for bit, at 1 and 2 threads: a race, a lost or reordered addition, a
# break found in another order would show in the last bit.


def _kernel_args(sim, name):
    """The arguments of kernel ``name`` of ``sim`` as the step passes them."""
    from impactdem.engine.schedule import link_schedule
    from impactdem.interfaces import resolve

    for prefix, kern in sim.kernels:
        if kern.name == name:
            named = {"t": sim.time, "dt": sim.dt,
                     "pair_schedule": link_schedule(sim.arrays["pairs"])
                     if "pairs" in sim.arrays else None}
            return [named[s] if s in named else sim.arrays[resolve(prefix, s)]
                    for s in kern.args]
    raise KeyError(name)


def _strained_block(across=60, dim=2):
    """A plane-strain block (``across`` columns; with ``dim`` 3 an FCC box of paper-3d links)
    with max-stress failure, its elements displaced at random by 1e-3 of the link length: link
    stresses of +-200 MPa, so that with strengths of 150 / 250 MPa some elements crush and some
    links open."""
    from impactdem.config import scene_from_dict
    from impactdem.engine import Simulation
    from impactdem.plugins import get_plugins

    data = {"body": {"shape": "rectangle", "width": 0.03, "height": 0.03},
            "lattice": {"elements_across": across}, "link_law": {"model": "elastic"},
            "material": {"model": "elastic", "density": 7800.0, "youngs_modulus": 200e9,
                         "poisson_ratio": 0.2},
            "failure": {"model": "max-stress", "tensile_strength": 150e6,
                        "compressive_strength": 250e6},
            "time": {"end": 1e-6}}
    if dim == 3:
        data |= {"body": {"shape": "box", "lx": 0.01, "ly": 0.01, "lz": 0.02},
                 "lattice": {"model": "fcc", "elements_across": across},
                 "link_law": {"model": "paper-3d"}, "health": {"inversion": "off"}}
    sim = Simulation(scene_from_dict(data, get_plugins().registry))
    a, R = sim.arrays, sim.lattice.section_radius
    a["x"][:] = a["X"] + 2e-3 * R * np.random.default_rng(3).standard_normal(a["X"].shape)
    sim.module.forces(sim.time, 0.0, *sim.args())  # link_f of this state
    return sim


def _same_outputs(serial, parallel, args):
    r_s, out_s = _call(serial, args, 1)
    for threads in THREADS:
        r_p, out_p = _call(parallel, args, threads)
        assert r_p == r_s
        for a, b, k in zip(out_p, out_s, range(len(args)), strict=True):
            if isinstance(a, np.ndarray):
                np.testing.assert_array_equal(a, b, err_msg=f"argument {k}")
    return r_s, out_s


def test_failure_checks_on_the_threads_break_the_same_links():
    """``virial_stress_parallel`` (gathered by element) gives the serial scatter's sigma bit
    for bit; ``element_stress_check_parallel`` breaks the same links with the same modes and
    times, in compression (crushed elements) and tension."""
    from impactdem.models.failure import kernels

    sim = _strained_block()
    args = _kernel_args(sim, "virial_stress")
    _, out = _same_outputs(kernels.virial_stress, kernels.virial_stress_parallel, args)
    sim.arrays["failure.sigma"][:] = out[7]
    assert np.abs(out[7][:, :3]).max() > 150e6  # stresses past the strengths
    args = _kernel_args(sim, "element_stress_check")
    nb, out = _same_outputs(kernels.element_stress_check, kernels.element_stress_check_parallel,
                            args)
    modes = out[6]
    assert nb == np.count_nonzero(modes) and 0 < nb < 0.5 * modes.size
    assert np.any(modes == kernels.TENSION) and np.any(modes == kernels.COMPRESSION)


def test_3d_failure_checks_on_the_threads_break_the_same_links():
    """``virial_stress3_parallel`` and ``element_stress_check3_parallel``: the 3D counterparts
    of the test above, on an FCC box (paper-3d links), bit for bit."""
    from impactdem.models.failure import kernels, kernels3d

    sim = _strained_block(6, dim=3)
    args = _kernel_args(sim, "virial_stress3")
    _, out = _same_outputs(kernels3d.virial_stress3, kernels3d.virial_stress3_parallel, args)
    sim.arrays["failure.sigma"][:] = out[8]
    assert np.abs(out[8][:, :3]).max() > 150e6
    args = _kernel_args(sim, "element_stress_check3")
    nb, out = _same_outputs(kernels3d.element_stress_check3,
                            kernels3d.element_stress_check3_parallel, args)
    modes = out[6]
    assert nb == np.count_nonzero(modes) and 0 < nb < modes.size  # some, not all
    assert np.any(modes == kernels.TENSION) and np.any(modes == kernels.COMPRESSION)


def test_contact_pairs_on_the_threads_equal_the_serial_kernel():
    """``spring_dashpot_coulomb_parallel`` on a crushed block (every link broken, the
    fragments pressed together and sliding: friction 0.3): forces, tangential histories and
    the energy buckets bit for bit, over a pair schedule of many chunks in two colours."""
    from impactdem.bench import crushed_block
    from impactdem.models.contact import kernels

    sim = crushed_block(60, steps=20)
    args = _kernel_args(sim, "spring_dashpot_coulomb")
    start, order, cptr, _ = args[-1]
    assert order.size >= 8 and cptr.size - 1 == 2
    e, out = _same_outputs(kernels.spring_dashpot_coulomb,
                           kernels.spring_dashpot_coulomb_parallel, args)
    assert e > 0.0 and out[8][7] > 0.0  # in contact, and sliding (friction dissipated)


def test_relaxation_damping_on_the_threads_equals_the_serial_kernel():
    from impactdem.models.relaxation import relaxation_damping, relaxation_damping_parallel

    rng = np.random.default_rng(1)
    control = np.zeros(6)
    control[4] = 3e6  # [1/s]
    args = (rng.standard_normal((N + 13, 2)), rng.standard_normal((N + 13, 2)),
            rng.uniform(1e-6, 2e-6, N + 13), control, 1e-9)
    w, out = _same_outputs(relaxation_damping, relaxation_damping_parallel, args)
    assert w > 0.0 and out[3][5] == w


def test_3d_contact_pairs_on_the_threads_equal_the_serial_kernel():
    """``spring_dashpot_coulomb3_parallel`` on a cubic grid of 4,096 elements 1.9 R apart
    (every neighbour pair overlapping by 5 %), with random velocities and tangential springs
    large enough that some pairs slip: forces, histories and energies bit for bit."""
    from impactdem.engine.neighbours import candidate_pairs
    from impactdem.engine.schedule import link_schedule
    from impactdem.models.contact import kernels

    R, n = 1e-3, 16
    rng = np.random.default_rng(7)
    g = np.arange(n) * 1.9 * R
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    none = np.zeros(x.shape[0] + 1, dtype=np.int64)
    pairs = candidate_pairs(x, 2.0 * R, none, np.zeros(0, dtype=np.int64))
    m = pairs.shape[0]
    hist = 0.03 * R * rng.standard_normal((m, 3))  # |k_t xi| > mu f_n for some pairs
    args = (x, rng.standard_normal(x.shape), np.zeros_like(x), np.full(x.shape[0], 1e-3),
            pairs, np.full(m, 2.0 * R), hist, np.full(x.shape[0], 1e8), np.zeros(9),
            np.array([0.0, 2.0 * R, 0.1, 0.3, 0.8, 1.0, 0.0]), 1e-8, link_schedule(pairs))
    start, order, cptr, _ = args[-1]
    assert m > 10_000 and order.size >= 8 and cptr.size - 1 == 2
    e, out = _same_outputs(kernels.spring_dashpot_coulomb3,
                           kernels.spring_dashpot_coulomb3_parallel, args)
    assert e > 0.0 and out[8][7] > 0.0 and out[8][5] > 0.0  # slipping, damped
