"""The branch-free log/exp of models/vector_math.py (docs/theory.md §6.1) against libm.

Measured over the stated ranges (2e5 random arguments, the end points, and arguments within
1e-6 and 1e-2 of 1 and 0, where the Hencky strains of metals live): both differ from
``math.log`` / ``math.exp`` by at most 1 ulp of the result (fdlibm's bound is < 1 ulp against
the exact value; libm is within 0.5-1 ulp of it). The test fails at 1 ulp exceeded.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from impactdem.models.vector_math import LOG_HI, LOG_LO, exp_small, log_in_range, log_near1

FLAGS = {"nsz", "contract"}  # the caller's flags in models/j2_blocks.py


@njit(fastmath=FLAGS, error_model="numpy")
def _log(x, out, ok):
    for i in range(x.size):  # vectorised by LLVM, as in the J2 kernel
        out[i] = log_near1(x[i])
        ok[i] = log_in_range(x[i])


@njit(fastmath=FLAGS, error_model="numpy")
def _exp(x, out):
    for i in range(x.size):
        out[i] = exp_small(x[i])


def _ulps(got, ref):
    return np.abs(got - ref) / np.spacing(np.abs(ref))


def test_log_within_one_ulp_of_libm():
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(LOG_LO, LOG_HI, 200_000), 1 + rng.uniform(-1e-2, 1e-2, 50_000),
                        1 + rng.uniform(-1e-6, 1e-6, 10_000),
                        [LOG_LO, LOG_HI, math.sqrt(0.5), math.sqrt(2.0), 0.5, 2.0]])
    x = x[x != 1.0]  # ln 1 = 0 exactly (checked below): no ulp of 0
    got = np.empty_like(x)
    ok = np.empty(x.size, dtype=np.bool_)
    _log(x, got, ok)
    ref = np.array([math.log(v) for v in x])
    assert ok.all()
    assert _ulps(got, ref).max() <= 1.0
    one = np.ones(4)
    _log(one, got[:4], ok[:4])
    assert (got[:4] == 0.0).all()


def test_log_range_flag():
    x = np.array([LOG_LO * (1 - 1e-15), LOG_HI * (1 + 1e-15), 0.0, -1.0, np.nan, np.inf, 1.0])
    got = np.empty_like(x)
    ok = np.empty(x.size, dtype=np.bool_)
    _log(x, got, ok)
    assert ok.tolist() == [False] * 6 + [True]


def test_exp_within_one_ulp_of_libm():
    rng = np.random.default_rng(2)
    r = np.concatenate([rng.uniform(-1.5 * math.log(2), 1.5 * math.log(2), 200_000),
                        rng.uniform(-1e-3, 1e-3, 50_000), [0.0, math.log(LOG_LO), math.log(LOG_HI),
                                                           0.5 * math.log(2), -0.5 * math.log(2)]])
    got = np.empty_like(r)
    _exp(r, got)
    ref = np.array([math.exp(v) for v in r])
    assert _ulps(got, ref).max() <= 1.0
    assert got[-5] == 1.0
