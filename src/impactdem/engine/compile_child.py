"""The step module is compiled by a child process, so that every run executes machine code loaded
from numba's cache (docs/performance.md, "The same machine code in every run").

Why: a step module compiled in the process that runs it and the same module loaded from numba's
cache by a later process do not round alike. Measured on the K = 8 Taylor bar: the forces of the
first step differ by 2.6e-26 N, the positions after 6 us by 1e-17 m (the plane-strain alumina
example, elastic links, happened to agree bit for bit). Each kernel alone rounds alike in both
kinds of process; the difference appears where numba links the kernels into the step's functions
(not investigated further). So the first run after a change of the step did not reproduce bit
for bit the later runs of the same scene, nor did a restart across such processes.

How: :func:`install` replaces each entry point the engine and the analyses call (``ENTRIES``)
by a thin wrapper. At its first call the wrapper asks numba's cache for the signature of the
arguments and loads it if it is there; if not, one long-lived child process (``python -m
impactdem.engine.compile_child``, started at the first need and reused for the rest of the
process, reading one request per line on stdin) imports the module from its file and compiles
that signature, which writes it to the cache, and the parent then loads it like any later run.
The wrapper then puts the dispatcher back in the module (later calls go straight to it). Only
what is called is compiled, as before. If the child cannot (a kernel module it cannot import, a
numba without the cache interface used here), the entry point compiles in-process as before,
with a RuntimeWarning; ``IMPACTDEM_COMPILE_IN_PROCESS=1`` switches the child off.
"""

from __future__ import annotations

import atexit
import importlib.util
import json
import os
import re
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import numba
import numpy as np
from numba.core import types
from numba.core.compiler_lock import global_compiler_lock

ENV_IN_PROCESS = "IMPACTDEM_COMPILE_IN_PROCESS"
#: starts every reply line of the child (anything else a kernel module prints is skipped)
_REPLY = "impactdem-compile-child: "

#: entry points of a step module called from Python (the engine, the analyses, the testing kits)
#: and by no other compiled function of the module (a wrapper in the module's namespace would be
#: what an in-process compile of a caller finds): not ``failure``, which ``run`` calls
ENTRIES = ("run", "forces", "internal_forces")


def arg_spec(args) -> list:
    """JSON-able description of call arguments: [dtype, ndim, layout, readonly] for an array,
    the numba type's name (int64, float64, ...) for a scalar."""
    spec = []
    for a in args:
        t = numba.typeof(a)
        if isinstance(t, types.Array):
            spec.append([np.dtype(a.dtype).str, t.ndim, t.layout, not t.mutable])
        elif isinstance(t, (types.Integer, types.Float, types.Boolean)):
            spec.append(str(t))
        else:
            raise TypeError(f"step arguments are arrays and numbers, got {type(a).__name__}")
    return spec


def signature(spec: list) -> tuple:
    """The numba argument types described by :func:`arg_spec`."""
    return tuple(getattr(types, s) if isinstance(s, str) else
                 types.Array(numba.from_dtype(np.dtype(s[0])), s[1], s[2], readonly=s[3])
                 for s in spec)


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


def _cached(dispatcher, sig) -> bool:
    with global_compiler_lock:  # as Dispatcher.compile: another thread may compile meanwhile
        return _load_cached(dispatcher, sig)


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
            self.proc.kill()  # still busy (a compile under way): reaped, so no zombie is left
            self.proc.wait()
        self.proc.stdout.close()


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


def ensure_cached(module, name: str, dispatcher, args) -> str | None:
    """Make entry point ``name`` (its numba ``dispatcher``) of the step ``module`` for ``args``
    load from numba's cache, compiled by the child process first if it is not there. Returns
    None, or why it will be compiled in this process instead (its round-off may then differ from
    later runs')."""
    try:
        spec = arg_spec(args)
        sig = signature(spec)
        if _cached(dispatcher, sig):
            return None
    except (AttributeError, TypeError) as exc:  # a numba without this cache interface
        return f"{exc}"
    if os.environ.get(ENV_IN_PROCESS, "").strip() not in ("", "0"):
        return f"{ENV_IN_PROCESS} is set"
    request = {"path": str(module.SOURCE_PATH), "name": module.__name__, "entry": name,
               "arrays": spec, "local": _local_modules(module)}
    with _LOCK:
        try:
            reply = _child().ask(request)
        except (OSError, RuntimeError, ValueError) as exc:
            reply = {"ok": False, "error": str(exc)}
    if not reply.get("ok"):
        return f"the compiling child failed: {reply.get('error')}"
    if not _cached(dispatcher, sig):
        return "the child's cache entry did not load here"
    return None


def _local_modules(module) -> dict[str, str]:
    """Kernel modules of the step that the child cannot import by name: local plugin files
    (plugins.py loads them as ``impactdem_local_<hash>``), by file."""
    out = {}
    for name in re.findall(r"^from (\S+) import", Path(module.SOURCE_PATH).read_text(), re.M):
        mod = sys.modules.get(name)
        if name.startswith("impactdem_local_") and getattr(mod, "__file__", None):
            out[name] = mod.__file__
    return out


def install(module) -> None:
    """Wrap the entry points of a freshly imported step module (see the module docstring)."""
    for name in ENTRIES:
        setattr(module, name, _first_call(module, name, getattr(module, name)))


def _first_call(module, name, dispatcher):
    def first_call(*args):
        why = ensure_cached(module, name, dispatcher, args)
        if why is not None:
            warnings.warn(f"step {module.__name__}.{name} compiled in this process ({why}): "
                          "its round-off may differ from a run that loads it from the cache",
                          RuntimeWarning, stacklevel=2)
        setattr(module, name, dispatcher)
        return dispatcher(*args)

    first_call.__name__ = name
    first_call.__doc__ = dispatcher.__doc__
    first_call.__wrapped__ = dispatcher
    return first_call


def exec_file(name: str, path) -> object:
    """Import the Python file ``path`` as module ``name`` (registered in sys.modules): a step
    module (codegen.build, and the child) or a local plugin file (plugins.py, and the child)."""
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"no loader for {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _serve() -> None:
    """Child side: compile the requested entry points of step modules read from their files."""
    from . import threads  # noqa: F401 - the same OpenMP settings as the parent

    modules = {}
    for line in sys.stdin:
        try:
            req = json.loads(line)
            for name, path in req.get("local", {}).items():
                if name not in sys.modules:
                    exec_file(name, path)
            module = modules.get(req["path"])
            if module is None:
                module = modules[req["path"]] = exec_file(req["name"], req["path"])
            getattr(module, req["entry"]).compile(signature(req["arrays"]))
            reply = {"ok": True}
        except Exception as exc:  # noqa: BLE001 - reported to the parent, which falls back
            reply = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
        sys.stdout.write(_REPLY + json.dumps(reply) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    _serve()
