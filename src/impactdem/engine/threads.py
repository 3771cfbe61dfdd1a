"""Thread count of the compiled step (``impactdem run --threads N``, ``IMPACTDEM_THREADS``).

``impactdem run`` applies ``--threads`` (else the variable, else all cores) before it builds the
step; through the Python API numba's own setting counts (``numba.set_num_threads``, or
``IMPACTDEM_THREADS``, applied at the first step build). A count asked for is what every chunk
uses. With none, lattices of ``AUTO_MIN_ELEMENTS`` or more get the parallel step and the run
chooses 1 or all threads between chunks by measured speed (engine/thread_choice.py: the
parallel module moves the elements bit for bit alike at any count); smaller lattices get the
serial step (no ``prange`` overhead, a faster cold compile). Serial and parallel modules add the
forces in the same order (docs/performance.md, "Threads and step cost"): the choice changes
the speed, and the results only at round-off.
"""

from __future__ import annotations

import os

import numba

from ..errors import SceneError
from . import numba_start

ENV = "IMPACTDEM_THREADS"

# OpenMP (numba's threading layer here) lets idle threads spin by default. On a machine shared
# with other jobs a spinning thread takes the core its partner needs, and every parallel region
# of the step then waits a scheduler slice: measured 0.02-0.6x the one-thread speed with spinning,
# 0.95-1.5x with the passive policy (docs/performance.md, "Threads and step cost"). Passive
# unless the user chose; read by libgomp when it loads (at the first parallel region).
os.environ.setdefault("OMP_WAIT_POLICY", "passive")
# ... but a thread that sleeps at once after every region is woken dozens of times a step (the
# step's regions last 20-100 us): on an idle machine that halves the 2-thread speed-up. A bounded
# spin (3e4 iterations, tens of microseconds) covers the gap between the regions of one step and
# still sleeps between chunks: Taylor bar K = 24 on 2 threads 1.79x against 0.93x passive
# (docs/performance.md, "Threads chosen by measurement"); libgomp reads it with the policy.
os.environ.setdefault("GOMP_SPINCOUNT", "30000")
# OpenBLAS worker threads spin for 2^28 cycles (~0.1 s) after they start (at library load) before
# they sleep; on a busy 2-core machine that takes the core the start-up needs. 2^4 cycles: they
# sleep at once (BLAS is not on impactdem's hot path). Read when the library loads: this covers
# SciPy's OpenBLAS, loaded just below; numpy's is loaded before impactdem.engine is imported.
os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")
# before numba's CPU target starts (the first compiled call): spares the warm start the import of
# scipy.linalg (0.3-0.4 s) that numba's BLAS check would pay (engine/numba_start.py)
numba_start.preload_cython_blas()


def available() -> int:
    """Most threads numba can run (``NUMBA_NUM_THREADS``, fixed when numba starts)."""
    return int(numba.config.NUMBA_NUM_THREADS)


def requested(value=None, key: str = "--threads") -> int:
    """Thread count from ``value`` (CLI / scene), else ``IMPACTDEM_THREADS``, else all cores.
    Raises SceneError naming ``key`` (or the variable) for anything but 1..available()."""
    if value is None:
        env = os.environ.get(ENV)
        if env is None or env.strip() == "":
            return available()
        value, key = env, ENV
    try:
        n = int(value)
    except (TypeError, ValueError):
        raise SceneError(key, f"must be a whole number of threads, 1 to {available()}",
                         value=value) from None
    if not 1 <= n <= available():
        raise SceneError(key, f"must be between 1 and {available()} (the threads numba may "
                         f"start here: NUMBA_NUM_THREADS={available()})", value=value)
    return n


#: With no thread count asked for, a lattice of at least this many elements gets the parallel
#: step (and the run's choice of 1 or all threads), a smaller one the serial step. The parallel
#: module at one thread is as fast as the serial one from the default Taylor bar (2,248
#: elements) up (1.08-1.16x, docs/performance.md "Threads chosen by measurement"); below, its
#: compile time is not repaid.
AUTO_MIN_ELEMENTS = 2_000

_ASKED = False


def apply(value=None, key: str = "--threads") -> int:
    """Set numba's thread count for the following runs; returns it. A count given here (CLI,
    scene) or in IMPACTDEM_THREADS is what the step uses; with neither, all cores, and the step
    is parallel only for lattices of AUTO_MIN_ELEMENTS or more (:func:`parallel_for`)."""
    global _ASKED
    if value is not None or os.environ.get(ENV, "").strip():
        _ASKED = True
    n = requested(value, key)
    numba.set_num_threads(n)
    return n


def chosen_by_run() -> bool:
    """Whether the run picks the thread count between chunks (no count was asked for)."""
    return not _ASKED and available() > 1


def parallel_for(n_elements: int) -> bool:
    """Whether the step of a lattice of ``n_elements`` is rendered parallel: when more than one
    thread will run and either a count was asked for or the lattice is large enough."""
    apply_env_once()
    return current() > 1 and (_ASKED or n_elements >= AUTO_MIN_ELEMENTS)


_ENV_APPLIED = False


def apply_env_once() -> None:
    """Honour ``IMPACTDEM_THREADS`` for Python-API users too: applied at the first step build of
    the process (later ``numba.set_num_threads`` calls still win)."""
    global _ENV_APPLIED
    if not _ENV_APPLIED:
        _ENV_APPLIED = True
        if os.environ.get(ENV, "").strip():
            apply()


def current() -> int:
    """Threads the next parallel region will use."""
    return int(numba.get_num_threads())
