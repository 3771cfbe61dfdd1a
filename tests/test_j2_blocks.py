"""The vectorised J2 Hencky update (models/j2_blocks.py, docs/theory.md §6.1) against the
element-at-a-time update with libm's log/exp (models/plasticity.j2_hencky_stress_scalar).

Tolerances: P and sigma to 1e-12 of the largest entry. The Hencky strain of a b_e near I carries
an absolute round-off of ~2e-16 from b_e itself (both updates), which K = 140 GPa turns into
~3e-5 Pa on stresses of ~1e8-1e9 Pa (a few 1e-14 relative, measured 2e-14 on the Taylor bar);
the vector log/exp add at most 1 ulp of the strains. Elastic elements' state is bit-identical
(the plastic commit is selected, not applied with a unit scaling).
"""

from __future__ import annotations

import numpy as np

from impactdem.models.j2_blocks import BLOCK, j2_hencky_stress, j2_hencky_stress_parallel
from impactdem.models.plasticity import j2_hencky_stress_scalar

PARAMS = np.array([140e9, 45e9, 200e6, 300e6])  # K, mu, yield stress, H [Pa]


def _elements(n, seed=3, strain=4e-3):
    rng = np.random.default_rng(seed)
    F = np.zeros((n, 3, 3))
    F[:, :2, :2] = np.eye(2) + rng.uniform(-strain, strain, (n, 2, 2))
    F[:, 2, 2] = 1.0 + rng.uniform(-strain, strain, n)
    state = np.zeros((n, 5))
    g = np.eye(2) + rng.uniform(-strain, strain, (n, 2, 2))
    cp = g @ g.transpose(0, 2, 1)  # C_p^-1, symmetric positive definite
    state[:, 0], state[:, 1], state[:, 2] = cp[:, 0, 0], cp[:, 1, 1], cp[:, 0, 1]
    state[:, 3] = 1.0 + rng.uniform(-strain, strain, n)
    state[:, 4] = rng.uniform(0.0, 1.0, n)
    volume = rng.uniform(1e-9, 2e-9, n)
    return F, state, volume


def _run(kernel, F, state, volume):
    n = F.shape[0]
    P, sigma, st, energy = np.zeros((n, 3, 3)), np.zeros((n, 4)), state.copy(), np.zeros(6)
    e = kernel(F, P, sigma, st, volume, energy, PARAMS)
    return P, sigma, st, e, energy[4]


def _compare(F, state, volume, kernel=j2_hencky_stress):
    new = _run(kernel, F, state, volume)
    old = _run(j2_hencky_stress_scalar, F, state, volume)
    for k in (0, 1, 2):
        scale = np.abs(old[k]).max()
        assert np.abs(new[k] - old[k]).max() <= 1e-12 * scale
    assert abs(new[3] - old[3]) <= 1e-12 * abs(old[3])
    assert abs(new[4] - old[4]) <= 1e-12 * abs(old[4])
    return new, old


def test_random_elements_match_the_scalar_update():
    n = 3 * BLOCK + 17  # a partial last block
    F, state, volume = _elements(n)
    new, old = _compare(F, state, volume)
    plastic = old[2][:, 4] > state[:, 4]
    assert 0.1 < plastic.mean() < 0.9  # both branches of the return map are exercised
    assert (new[2][~plastic] == state[~plastic]).all()  # elastic: state untouched, bit for bit
    assert (new[2][plastic, 4] > state[plastic, 4]).all()


def test_out_of_range_isotropic_and_nan_elements():
    F, state, volume = _elements(2 * BLOCK)
    F[5, :2, :2] = 1.8 * np.eye(2)  # b_e eigenvalue 3.24 > 2√2: libm fall-back
    F[6, 2, 2] = 0.5  # hoop b_e 0.25 < √2/4
    F[7] = np.eye(3)  # isotropic in-plane b_e (d = 0): theta = 0
    state[7, :4] = (1.0, 1.0, 0.0, 1.0)
    new, old = _compare(F, state, volume)
    assert np.abs(new[1][5]).max() > 1e9  # large stretch: a large stress, from the libm path
    assert (new[0][7] == 0.0).all()  # stress-free at F = I, C_p = I
    F[9, 0, 0] = np.nan
    nan = _run(j2_hencky_stress, F, state, volume)
    assert np.isnan(nan[0][9]).any() and np.isnan(nan[3])  # NaN reaches the health check
    assert np.isfinite(nan[0][10:]).all()


def test_parallel_variant_equals_serial():
    F, state, volume = _elements(5 * BLOCK + 3, seed=4)
    ser = _run(j2_hencky_stress, F, state, volume)
    par = _run(j2_hencky_stress_parallel, F, state, volume)
    for k in (0, 1, 2):
        assert (ser[k] == par[k]).all()
    assert abs(ser[3] - par[3]) <= 1e-14 * abs(ser[3])
