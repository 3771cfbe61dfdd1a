"""Warm start (issue 12): let numba initialise its CPU target without importing ``scipy.linalg``.

When numba loads its first compiled function (from the cache, in a warm start) it initialises
the CPU target, whose ``numba.np.arraymath`` checks for BLAS by importing
``scipy.linalg.cython_blas`` (``numba.np.linalg.ensure_blas``). Importing that extension the
usual way first runs the package ``scipy.linalg/__init__.py``, the whole of SciPy's linear
algebra and, through its array-API layer, ``numpy.f2py``: 0.3-0.4 s of a 1.1-1.5 s warm start
(benchmarks/bench_startup.py), for a module numba only needs to exist.

:func:`preload_cython_blas` loads the same extension module file directly and registers it under
its own name, so numba's check finds it in ``sys.modules``. It is the real module: a jitted
``np.dot`` still takes its BLAS pointers from it (``numba.extending.get_cython_function_address``
reads its ``__pyx_capi__``), and a later ``import scipy.linalg`` runs the package as usual (a
one-shot finder then sets the package's ``cython_blas`` attribute, as a normal submodule import
would have). Nothing is done when ``scipy.linalg`` is already imported, and any failure leaves
numba to import SciPy itself (the old behaviour). Set ``IMPACTDEM_NO_BLAS_PRELOAD=1`` to switch
it off.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import sys
from pathlib import Path

NAME = "scipy.linalg.cython_blas"
PARENT = "scipy.linalg"
ENV_OFF = "IMPACTDEM_NO_BLAS_PRELOAD"


class _AttachLoader:
    """Loader of ``scipy.linalg`` that runs the real one, then binds the preloaded submodule as
    its attribute; everything else is forwarded to the real loader."""

    def __init__(self, inner):
        self._inner = inner

    def __getattr__(self, name):
        return getattr(self._inner, name)

    def create_module(self, spec):
        return self._inner.create_module(spec)

    def exec_module(self, module):
        self._inner.exec_module(module)
        module.__loader__ = module.__spec__.loader = self._inner
        if NAME in sys.modules:
            module.cython_blas = sys.modules[NAME]


class _AttachFinder:
    """One-shot meta-path finder for ``scipy.linalg`` (removes itself on first use)."""

    @classmethod
    def find_spec(cls, name, path=None, target=None):
        if name != PARENT:
            return None
        if cls in sys.meta_path:
            sys.meta_path.remove(cls)
        spec = importlib.machinery.PathFinder.find_spec(name, path, target)
        if spec is not None and spec.loader is not None:
            spec.loader = _AttachLoader(spec.loader)
        return spec


def preload_cython_blas() -> bool:
    """Load ``scipy.linalg.cython_blas`` without its package; True if this call loaded it."""
    if os.environ.get(ENV_OFF) or NAME in sys.modules or "scipy.linalg" in sys.modules:
        return False
    try:
        scipy_spec = importlib.util.find_spec("scipy")
        if scipy_spec is None or not scipy_spec.submodule_search_locations:
            return False
        linalg = Path(next(iter(scipy_spec.submodule_search_locations))) / "linalg"
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            path = linalg / f"cython_blas{suffix}"
            if path.is_file():
                break
        else:
            return False
        loader = importlib.machinery.ExtensionFileLoader(NAME, str(path))
        spec = importlib.util.spec_from_file_location(NAME, path, loader=loader)
        module = importlib.util.module_from_spec(spec)
        sys.modules[NAME] = module
        loader.exec_module(module)
    except Exception:  # noqa: BLE001 -- any trouble: numba imports SciPy itself, as before
        sys.modules.pop(NAME, None)
        return False
    sys.meta_path.insert(0, _AttachFinder)
    return True
