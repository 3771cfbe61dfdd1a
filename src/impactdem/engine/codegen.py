"""Render one numba step module per scene (docs/architecture: generated module per scene).

The module imports exactly the chosen kernels and calls them in phase order; kinds the scene
does not use emit no code and allocate no arrays. The file name is a hash of the rendered source,
of the source of every kernel module it imports *and of every module whose jitted functions
those modules use* (transitively), and of the numba version, so numba's on-disk cache
(``cache=True``) can never serve code compiled against an edited plugin or helper. numba's own
per-function cache only watches the function's file, so a kernel that calls a jitted helper from
another module must not set ``cache=True`` itself: the cached step module contains it.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
from pathlib import Path

import numba

from ..interfaces import ENERGY_BUCKETS, POTENTIAL_BUCKETS, Kernel, resolve

TEMPLATE_VERSION = "2"
CORE_ARRAYS = ("x", "X", "v", "f", "mass", "energy")
SCALARS = ("t", "dt")
FASTMATH = '{"nsz", "arcp", "contract", "reassoc"}'
AXES = "xyz"


def cache_dir() -> Path:
    root = os.environ.get("IMPACTDEM_CACHE_DIR")
    path = Path(root) if root else Path.home() / ".cache" / "impactdem" / "kernels"
    path.mkdir(parents=True, exist_ok=True)
    return path


def ident(name: str) -> str:
    return name.replace(".", "__").replace("-", "_")


def _arglist(prefix: str, kernel: Kernel) -> str:
    return ", ".join(s if s in SCALARS else ident(resolve(prefix, s)) for s in kernel.args)


def _call(k: int, prefix: str, kernel: Kernel) -> str:
    return f"k{k}({_arglist(prefix, kernel)})"


#: Per-link arrays the engine-written loops use when a scene has them: the intact mask, the
#: force record (link_f, for virial stresses), a force/energy scale (link_scale: 1 - damage of
#: softening links) and the unscaled energy record (link_e).
LINK_LOOP_ARRAYS = ("intact", "link_f", "link_scale", "link_e")


def link_loop_params(prefix: str, kern: Kernel, arg_names) -> list[str]:
    """Array names (``arrays`` keys) of the generated loop around a ``link`` body, in order."""
    sig = ["x", "f", "links"] + [a for a in LINK_LOOP_ARRAYS if a in arg_names]
    own = [resolve(prefix, s) for s in kern.args if s not in SCALARS]
    return sig + [a for a in own if a not in sig] + [s for s in kern.args if s in SCALARS]


def _link_loop(k: int, prefix: str, kern: Kernel, dim: int, present: set):
    """The loop over the links around the per-link body of a ``link`` kernel (written once, here).

    The body is called as ``body(l, i, j, dx, dy[, dz], d, *args)`` with the current link vector
    x_j - x_i and its length, and returns the force on i (minus the force on j) and the link's
    energy: ``(fx, fy[, fz], e)``.
    """
    params = [ident(a) for a in link_loop_params(prefix, kern, present)]
    ax = AXES[:dim]
    comps = [f"d{a}" for a in ax]
    fm = f", fastmath={FASTMATH}" if kern.fastmath else ""
    lines = [f"@njit(cache=True{fm})", f"def link_loop{k}({', '.join(params)}):"]
    lines += [f"    {ident(resolve(prefix, z))}.fill(0.0)" for z in kern.zero]
    lines += ["    e = 0.0", "    for l in range(links.shape[0]):"]
    if "intact" in present:
        lines += ["        if intact[l] == 0:", "            continue"]
    lines += ["        i = links[l, 0]", "        j = links[l, 1]"]
    lines += [f"        d{a} = x[j, {c}] - x[i, {c}]" for c, a in enumerate(ax)]
    lines += ["        d = math.sqrt(" + " + ".join(f"{c} * {c}" for c in comps) + ")"]
    outs = [f"f{a}" for a in ax]
    lines += [f"        {', '.join(outs)}, el = k{k}(l, i, j, {', '.join(comps)}, d"
              + "".join(f", {ident(resolve(prefix, s)) if s not in SCALARS else s}"
                        for s in kern.args) + ")"]
    if "link_e" in present:
        lines += ["        link_e[l] += el"]
    if "link_scale" in present:
        lines += ["        s = link_scale[l]", *(f"        f{a} *= s" for a in ax),
                  "        el *= s"]
    for c, a in enumerate(ax):
        lines += [f"        f[i, {c}] += f{a}", f"        f[j, {c}] -= f{a}"]
    if "link_f" in present:  # the force of the link on element i [N], for virial stresses
        lines += [f"        link_f[l, {c}] += f{a}" for c, a in enumerate(ax)]
    lines += ["        e += el", "    return e", "", ""]
    call = f"link_loop{k}({', '.join(params)})"
    return lines, call


def _rebuild_check(dim: int) -> list[str]:
    """Stop the chunk when the contact list may miss a pair by the next step: the largest
    displacement since the build plus the largest speed x dt exceeds half the skin."""
    ax = range(dim)
    return [
        "        dmax = 0.0",
        "        vmax = 0.0",
        "        for i in range(n):",
        "            dd = " + " + ".join(f"(x[i, {c}] - pair_xref[i, {c}]) ** 2" for c in ax),
        "            vv = " + " + ".join(f"v[i, {c}] * v[i, {c}]" for c in ax),
        "            dmax = max(dmax, dd)",
        "            vmax = max(vmax, vv)",
        "        if math.sqrt(dmax) + math.sqrt(vmax) * dt > pair_skin[0]:",
        "            moved = 1",
        "            break",
    ]


def render(kernels: list[tuple[str, Kernel]], arg_names: list[str], dim: int = 2) -> str:
    """Source of the step module. ``kernels``: (model prefix, kernel) in call order; ``dim``: the
    spatial dimension of the position arrays (n, dim)."""
    imports, loops, force_lines, internal_lines, constrain_lines, failure_lines = \
        [], [], [], [], [], []
    present = {a for a in LINK_LOOP_ARRAYS if a in arg_names}
    for k, (prefix, kern) in enumerate(kernels):
        imports.append(f"from {kern.module} import {kern.name} as k{k}")
        if kern.phase == "link":
            loop, call = _link_loop(k, prefix, kern, dim, present)
            loops += loop
        else:
            call = _call(k, prefix, kern)
        bucket = ENERGY_BUCKETS.index(kern.energy)
        line = f"    energy[{bucket}] += {call}"
        if kern.phase == "constrain":
            constrain_lines.append(line)
        elif kern.phase == "failure":
            failure_lines.append(f"    nb += {call}")
        else:
            force_lines.append(line)
            if kern.phase in ("strain", "stress", "link", "internal"):
                internal_lines.append(f"    {call}")
        if kern.phase == "strain" and "hoop_crack" in arg_names:
            # smeared hoop cracking: the crack takes the hoop strain c, the ring material sees
            # F_tt / (1 + c); the failure model's stress-phase kernel maps P back and updates c
            # (docs/theory.md §9)
            hoop = ["    for i in range(hoop_crack.shape[0]):",
                    "        F[i, 2, 2] /= 1.0 + hoop_crack[i]"]
            force_lines += hoop
            internal_lines += hoop
        if kern.phase == "strain" and "free" in arg_names and "F" in arg_names:
            # a free element has no strain: its stored energy stays constant (booked as fracture
            # energy at the event that freed it) and it adds nothing to the hoop terms
            free = ["    for i in range(free.shape[0]):", "        if free[i]:",
                    "            F[i, :, :] = 0.0",
                    *(f"            F[i, {c}, {c}] = 1.0" for c in range(3))]
            force_lines += free
            internal_lines += free
        if kern.phase == "stress" and "free" in arg_names and "P" in arg_names:
            free = ["    for i in range(free.shape[0]):", "        if free[i]:",
                    "            P[i, :, :] = 0.0", "            sigma[i, :] = 0.0"]
            force_lines += free
            internal_lines += free
    args = ", ".join(ident(a) for a in arg_names)
    zero = "\n".join(f"    energy[{ENERGY_BUCKETS.index(b)}] = 0.0"
                     for b in POTENTIAL_BUCKETS)
    ax = range(dim)

    def kick():
        return ["        for i in range(n):", "            a = 0.5 * dt / mass[i]",
                *(f"            v[i, {c}] += a * f[i, {c}]" for c in ax)]

    body = [
        "# generated by impactdem.engine.codegen -- do not edit",
        "import math",
        "",
        "import numpy as np",
        "from numba import njit",
        *imports,
        "",
        "",
        *loops,
        "@njit(cache=True)",
        f"def forces(t, dt, {args}):",
        "    f[:, :] = 0.0",
        *(["    link_f[:, :] = 0.0"] if "link_f" in present else []),
        *(["    link_e[:] = 0.0"] if "link_e" in arg_names else []),
        zero,
        *force_lines,
        "",
        "",
        "@njit(cache=True)",
        f"def internal_forces(t, dt, {args}):",
        '    """Strain, stress, link and internal phases only (used for the stable time step)."""',
        "    f[:, :] = 0.0",
        *(["    link_f[:, :] = 0.0"] if "link_f" in present else []),
        *(["    link_e[:] = 0.0"] if "link_e" in arg_names else []),
        *(internal_lines or ["    pass"]),
        "",
        "",
        "@njit(cache=True)",
        f"def constrain(t, dt, {args}):",
        *(constrain_lines or ["    pass"]),
        "",
        "",
        "@njit(cache=True)",
        f"def failure(t, dt, {args}):",
        '    """Failure criteria after the forces of a step; returns the number of new breaks."""',
        "    nb = 0",
        *failure_lines,
        "    return nb",
        "",
        "",
        "@njit(cache=True)",
        f"def run(n_steps, t, dt, {args}):",
        '    """Up to n_steps velocity-Verlet steps; stops early after a step that broke links.',
        '    Returns (t, steps taken, links broken in the last step, contact list due)."""',
        "    n = x.shape[0]",
        "    taken = 0",
        "    nb = 0",
        "    moved = 0",
        "    for step in range(n_steps):",
        *kick(),
        f"        constrain(t + 0.5 * dt, dt, {args})",
        "        for i in range(n):",
        *(f"            x[i, {c}] += dt * v[i, {c}]" for c in ax),
        "        t += dt",
        f"        forces(t, dt, {args})",
        *kick(),
        f"        constrain(t, dt, {args})",
        "        taken += 1",
        *([f"        nb = failure(t, dt, {args})", "        if nb > 0:", "            break"]
          if failure_lines else []),
        *(_rebuild_check(dim) if "pair_xref" in arg_names else []),
        "    ke = 0.0",
        "    for i in range(n):",
        "        ke += 0.5 * mass[i] * (" + " + ".join(f"v[i, {c}] * v[i, {c}]" for c in ax) + ")",
        "    energy[0] = ke",
        "    return t, taken, nb, moved",
        "",
    ]
    return "\n".join(body)


def _module_source(name: str) -> str:
    module = sys.modules.get(name) or importlib.import_module(name)
    try:
        return inspect.getsource(module)
    except (OSError, TypeError):
        return name


def jit_dependencies(names) -> list[str]:
    """Modules of the given kernel modules and, transitively, of the jitted functions they use."""
    seen, todo = set(), list(names)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        module = sys.modules.get(name) or importlib.import_module(name)
        for value in vars(module).values():
            py_func = getattr(value, "py_func", None)
            if py_func is not None and py_func.__module__ not in seen:
                todo.append(py_func.__module__)
    return sorted(seen)


def build(kernels: list[tuple[str, Kernel]], arg_names: list[str], dim: int = 2):
    """Write (if new) and import the step module; returns the module."""
    source = render(kernels, arg_names, dim)
    h = hashlib.sha256(source.encode())
    for mod in jit_dependencies({k.module for _, k in kernels}):
        h.update(_module_source(mod).encode())
    h.update(numba.__version__.encode())
    h.update(TEMPLATE_VERSION.encode())
    key = h.hexdigest()[:20]
    name = f"impactdem_step_{key}"
    if name in sys.modules:
        return sys.modules[name]
    path = cache_dir() / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(source)
        os.replace(tmp, path)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    module.SOURCE_PATH = path
    return module
