"""Thread count of the compiled step (``impactdem run --threads N``, ``IMPACTDEM_THREADS``).

``impactdem run`` applies ``--threads`` (else the variable, else all cores) before it builds the
step; through the Python API numba's own setting counts (``numba.set_num_threads``, or
``IMPACTDEM_THREADS``, applied at the first step build). Default: every thread numba may start
(``NUMBA_NUM_THREADS``, by default the number of cores). With one thread the engine renders the
serial step module (no ``prange`` overhead, a faster cold compile); with more, the parallel one.
Both add the forces in the same order (docs/performance.md, "Threads and step cost"): the choice
changes the speed, and the results only at round-off.
"""

from __future__ import annotations

import os

import numba

from ..errors import SceneError

ENV = "IMPACTDEM_THREADS"

# OpenMP (numba's threading layer here) lets idle threads spin by default. On a machine shared
# with other jobs a spinning thread takes the core its partner needs, and every parallel region
# of the step then waits a scheduler slice: measured 0.02-0.6x the one-thread speed with spinning,
# 0.95-1.5x with the passive policy (docs/performance.md, "Threads and step cost"). Passive
# unless the user chose; read by libgomp when it loads (at the first parallel region).
os.environ.setdefault("OMP_WAIT_POLICY", "passive")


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


def apply(value=None, key: str = "--threads") -> int:
    """Set numba's thread count for the following runs; returns it."""
    n = requested(value, key)
    numba.set_num_threads(n)
    return n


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
