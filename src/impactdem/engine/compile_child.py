"""The step module is compiled by a child process, so that every run executes machine code loaded
from numba's cache (docs/performance.md, "The same machine code in every run").

Why: a step module compiled in the process that runs it and the same module loaded from numba's
cache by a later process do not round alike. Measured on the K = 8 Taylor bar: the forces of the
first step differ by 2.6e-26 N, the positions after 6 us by 1e-17 m (the plane-strain alumina
example, elastic links, happened to agree bit for bit). Each kernel alone rounds alike in both
kinds of process; the difference appears where numba links the kernels into the step's functions
(not investigated further). So the first run after a change of the step did not reproduce bit
for bit the later runs of the same scene, nor did a restart across such processes.

How: after building the step module the engine calls :func:`ensure_cached` with the run's
arguments. For every entry point the engine calls (``ENTRIES``) it asks numba's cache for the
signature of these arguments, and loads what is there. If anything is missing, one long-lived
child process (``python -m impactdem.engine.compile_child``, started at the first need and
reused for the rest of the process, reading one request per line on stdin) imports the module
from its file and compiles the missing signatures, which writes them to the cache; the parent
then loads them like any later run. If the child cannot (a kernel module it cannot import, a
numba without the cache interface used here), the parent compiles in-process as before and says
so in the returned note. ``IMPACTDEM_COMPILE_IN_PROCESS=1`` switches the child off.
"""

from __future__ import annotations

import atexit
import importlib.util
import json
import os
import subprocess
import sys
import threading

import numba
import numpy as np
from numba.core import types
from numba.core.compiler_lock import global_compiler_lock

ENV_IN_PROCESS = "IMPACTDEM_COMPILE_IN_PROCESS"
#: starts every reply line of the child (anything else a kernel module prints is skipped)
_REPLY = "impactdem-compile-child: "

#: entry points of a step module the engine calls from Python, with the types of their leading
#: scalars (n_steps, t [s], dt [s]); the arrays follow (Simulation.args)
ENTRIES = {
    "run": ("int64", "float64", "float64"),
    "forces": ("float64", "float64"),
    "internal_forces": ("float64", "float64"),
    "failure": ("float64", "float64"),
}


def arg_spec(args) -> list:
    """JSON-able description of the array arguments: [dtype, ndim, layout, readonly] each."""
    spec = []
    for a in args:
        t = numba.typeof(a)
        if not isinstance(t, types.Array):
            raise TypeError(f"step arguments are arrays, got {type(a).__name__}")
        spec.append([np.dtype(a.dtype).str, t.ndim, t.layout, not t.mutable])
    return spec


def signatures(arrays_spec: list) -> dict[str, tuple]:
    """Numba signature (argument types) of every entry point for arrays described by
    :func:`arg_spec`."""
    arrays = tuple(types.Array(numba.from_dtype(np.dtype(d)), ndim, layout, readonly=ro)
                   for d, ndim, layout, ro in arrays_spec)
    return {name: tuple(getattr(types, s) for s in scalars) + arrays
            for name, scalars in ENTRIES.items()}


def _load_cached(dispatcher, sig) -> bool:
    """Load ``sig`` of ``dispatcher`` from numba's cache if it is there (what
    ``Dispatcher.compile`` does before it would compile); True when loaded or already there."""
    if tuple(sig) in dispatcher.overloads:
        return True
    cres = dispatcher._cache.load_overload(sig, dispatcher.targetctx)
    if cres is None:
        return False
    if not cres.objectmode:
        dispatcher.targetctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
    dispatcher.add_overload(cres)
    return True


def _missing(module, sigs) -> list[str]:
    """Entry points whose signature numba's cache does not have (the others are loaded)."""
    with global_compiler_lock:  # as Dispatcher.compile: another thread may compile meanwhile
        return [name for name, sig in sigs.items()
                if not _load_cached(getattr(module, name), sig)]


class _Child:
    """The compiling child process: one JSON request per line, one JSON reply per line."""

    def __init__(self):
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        if numba.config.CACHE_DIR:  # the parent's numba cache, even if os.environ changed since
            env["NUMBA_CACHE_DIR"] = numba.config.CACHE_DIR
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "impactdem.engine.compile_child"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env, text=True, bufsize=1)

    def ask(self, request: dict) -> dict:
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        for line in self.proc.stdout:
            if line.startswith(_REPLY):
                return json.loads(line[len(_REPLY):])
        raise RuntimeError(f"the compiling child ended (exit status {self.proc.wait()})")

    def close(self) -> None:
        try:
            self.proc.stdin.close()
            self.proc.wait(timeout=5)
        except Exception:  # noqa: BLE001 - at exit: never raise
            self.proc.kill()


_LOCK = threading.Lock()
_CHILD: _Child | None = None
#: child processes started in this process (tests read it)
started = 0


def _child() -> _Child:
    global _CHILD, started
    if _CHILD is None or _CHILD.proc.poll() is not None:
        _CHILD = _Child()
        started += 1
        atexit.register(_CHILD.close)
    return _CHILD


def ensure_cached(module, args) -> str | None:
    """Make the step ``module``'s entry points for ``args`` load from numba's cache, compiling
    the missing ones in the child process first. Returns None, or a note when the step had to
    be compiled in this process (its round-off may then differ from later runs')."""
    try:
        spec = arg_spec(args)
        sigs = signatures(spec)
        missing = _missing(module, sigs)
    except (AttributeError, TypeError) as exc:  # a numba without this cache interface
        return f"step compiled in this process ({exc})"
    if not missing:
        return None
    if os.environ.get(ENV_IN_PROCESS, "").strip() not in ("", "0"):
        return f"step compiled in this process ({ENV_IN_PROCESS} is set)"
    request = {"path": str(module.SOURCE_PATH), "name": module.__name__, "entries": missing,
               "arrays": spec}
    with _LOCK:
        try:
            reply = _child().ask(request)
        except (OSError, RuntimeError, ValueError) as exc:
            reply = {"ok": False, "error": str(exc)}
    if not reply.get("ok"):
        return f"step compiled in this process (the compiling child failed: {reply.get('error')})"
    still = _missing(module, {k: sigs[k] for k in missing})
    if still:
        return (f"step compiled in this process (the child's cache entries for {still} did not "
                f"load here)")
    return None


def _serve() -> None:
    """Child side: compile the requested entry points of step modules read from their files."""
    from . import threads  # noqa: F401 - the same OpenMP settings as the parent

    modules = {}
    for line in sys.stdin:
        try:
            req = json.loads(line)
            module = modules.get(req["path"])
            if module is None:
                spec = importlib.util.spec_from_file_location(req["name"], req["path"])
                module = importlib.util.module_from_spec(spec)
                sys.modules[req["name"]] = module
                spec.loader.exec_module(module)
                modules[req["path"]] = module
            sigs = signatures(req["arrays"])
            for name in req["entries"]:
                getattr(module, name).compile(sigs[name])
            reply = {"ok": True}
        except Exception as exc:  # noqa: BLE001 - reported to the parent, which falls back
            reply = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
        sys.stdout.write(_REPLY + json.dumps(reply) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    _serve()
