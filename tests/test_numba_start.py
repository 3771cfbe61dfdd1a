"""Warm start: numba's CPU target starts without importing scipy.linalg (engine/numba_start.py).

Each check runs in a fresh interpreter (the preload only acts before scipy.linalg is imported).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

CHILD = r"""
import json, sys
import numpy as np
import impactdem.engine  # noqa: F401 (engine/threads.py runs the preload)
from numba import njit

@njit
def dot(a, b):
    return np.dot(a, b)

a = np.arange(12.0).reshape(3, 4)
b = np.arange(8.0).reshape(4, 2)
before = "scipy.linalg" in sys.modules
ok_dot = bool(np.array_equal(dot(a, b), a @ b))  # compiles: starts the CPU target, uses BLAS
after_target = "scipy.linalg" in sys.modules
import scipy.linalg
m = np.array([[4.0, 1.0], [2.0, 3.0]])
ok_inv = bool(np.allclose(scipy.linalg.inv(m) @ m, np.eye(2), rtol=0, atol=1e-14))
same = scipy.linalg.cython_blas is sys.modules["scipy.linalg.cython_blas"]
print(json.dumps({"before": before, "after_target": after_target, "dot": ok_dot,
                  "inv": ok_inv, "attribute": same}))
"""


def _child(**env) -> dict:
    full = dict(os.environ, NUMBA_NUM_THREADS="1", **env)
    full.pop("IMPACTDEM_NO_BLAS_PRELOAD", None)
    full.update(env)
    out = subprocess.run([sys.executable, "-c", CHILD], env=full, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_target_starts_without_scipy_linalg_and_blas_still_works():
    r = _child()
    assert not r["before"]
    assert not r["after_target"], "numba's BLAS check imported scipy.linalg despite the preload"
    assert r["dot"], "a jitted np.dot must still reach BLAS through the preloaded module"
    assert r["inv"] and r["attribute"], "a later import scipy.linalg must see the same submodule"


def test_switch_off_restores_numba_importing_scipy():
    r = _child(IMPACTDEM_NO_BLAS_PRELOAD="1")
    assert r["after_target"], "without the preload numba's BLAS check imports scipy.linalg"
    assert r["dot"] and r["inv"] and r["attribute"]
