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
from . import compile_child
from . import threads as _threads  # noqa: F401 (imported first: sets the OpenMP wait policy)

TEMPLATE_VERSION = "10"
CORE_ARRAYS = ("x", "X", "v", "f", "mass", "energy")
SCALARS = ("t", "dt")
#: Schedules a non-link kernel may name in its args (tuples, not arrays): the engine makes them
#: once per call of run (and of forces / internal_forces), from the array named here.
#: ``pair_schedule`` is ``link_schedule(pairs)`` of the contact list, which changes only between
#: chunks: the chunks of a colour touch disjoint elements (a contact law's ``_parallel`` variant
#: runs them on the threads).
SCHEDULES = {"pair_schedule": "pairs"}
FASTMATH = '{"nsz", "arcp", "contract", "reassoc"}'
AXES = "xyz"
#: "No element yet" for the f[i] a link loop holds in a register (pi): no element has this index
NO_ELEMENT = "np.uint64(0xFFFFFFFFFFFFFFFF)"
#: Links per block of a blockwise link loop (Kernel.blockwise): measured fastest of 8-128 on
#: the 1e6-link elastic block (docs/performance.md, "The link loop in three passes").
LINK_BLOCK = 32


def cache_dir() -> Path:
    root = os.environ.get("IMPACTDEM_CACHE_DIR")
    path = Path(root) if root else Path.home() / ".cache" / "impactdem" / "kernels"
    path.mkdir(parents=True, exist_ok=True)
    return path


def ident(name: str) -> str:
    return name.replace(".", "__").replace("-", "_").replace("@", "__at__")


def scoped(name: str, scope: str) -> str:
    """Array name of ``name`` within body group ``scope`` (``x@g1``: the elements of body 1;
    engine/bodies.py); unchanged without a scope."""
    return f"{name}@{scope}" if scope else name


def _arglist(prefix: str, kernel: Kernel) -> str:
    return ", ".join(s if s in SCALARS or s in SCHEDULES else ident(resolve(prefix, s))
                     for s in kernel.args)


def _call(k: int, prefix: str, kernel: Kernel) -> str:
    return f"k{k}({_arglist(prefix, kernel)})"


#: Per-link arrays the engine-written loops use when a scene has them: the intact mask, the
#: force record (link_f, for virial stresses), a force/energy scale (link_scale: 1 - damage of
#: softening links) and the unscaled energy record (link_e).
LINK_LOOP_ARRAYS = ("intact", "link_f", "link_scale", "link_e")


def _loop_core(kern: Kernel, arg_names) -> list[str]:
    """The loop's own arrays in local names: x, f, links and the link-loop arrays present."""
    return ["x", "f", "links"] + [a for a in LINK_LOOP_ARRAYS
                                  if scoped(a, kern.scope) in arg_names]


def link_loop_params(prefix: str, kern: Kernel, arg_names) -> list[str]:
    """Array names (``arrays`` keys) of the generated loop around a ``link`` body, in order
    (the loop's x, f, links, ... of the kernel's body group first)."""
    sig = [scoped(a, kern.scope) for a in _loop_core(kern, arg_names)]
    own = [resolve(prefix, s) for s in kern.args if s not in SCALARS]
    return sig + [a for a in own if a not in sig] + [s for s in kern.args if s in SCALARS]


def _sched(scope: str) -> str:
    return f"lsched_{scope}" if scope else "lsched"


def _link_loop(k: int, prefix: str, kern: Kernel, dim: int, present: set, parallel: bool,
               hold: bool = True):
    """The loop over the links around the per-link body of a ``link`` kernel (written once, here).

    The body is called as ``body(l, i, j, dx, dy[, dz], d, *args)`` with the current link vector
    x_j - x_i and its length, and returns the force on i (minus the force on j) and the link's
    energy: ``(fx, fy[, fz], e)``. A body may write per-link arrays at ``l``, per-element arrays
    at ``i`` and ``j`` only, and ``energy`` (it gets a private row per chunk).

    The links run in the chunks and colours of ``schedule.link_schedule`` (passed in as
    ``lsched``): the chunks of one colour touch disjoint elements and run in parallel
    (``prange``) when ``parallel``; the order of the additions into every element is the same for
    any thread count, and the same in the serial module. Two functions: ``link_loop{k}(...)``
    (the arrays only; computes the schedule) and ``_link_loop{k}(..., lsched)``.

    The loop indexes its own arrays with unsigned copies of l, i, j (``ul``, ``ui``, ``uj``):
    numba then emits no negative-index wraparound per access (0.85-0.94 of the loop's time on
    the elastic block, bit-identical; docs/performance.md, "The link loop in blocks"). The body
    still gets l, i, j as int64, so its arithmetic on them keeps numba's signed typing.

    A ``blockwise`` body (it reads its arrays at l only and writes nothing) runs in three passes
    over blocks of ``LINK_BLOCK`` links: the link vectors into a buffer, the body over the
    buffer (contiguous: LLVM vectorises it), then the same additions as the per-link loop in
    the same order; broken links are evaluated too and dropped in pass 3. A law's ``gather``
    runs in pass 1 (its values go to the body after d), its ``scatter`` in pass 3 (the body's
    values after the energy); the per-link loop calls them around the body. Bit-identical to the
    per-link loop without fastmath, to round-off with it (tests/test_link_blocks.py); 0.65-0.7
    of its time on the elastic block and on Mode H's (docs/performance.md, "The link loop in
    three passes").
    """
    names = link_loop_params(prefix, kern, present)
    core = _loop_core(kern, present)
    call_params = [ident(a) for a in names]
    params = core + call_params[len(core):]  # the loop's own arrays under local names
    present = set(core)
    ax = AXES[:dim]
    comps = [f"d{a}" for a in ax]
    fm = f", fastmath={FASTMATH}" if kern.fastmath else ""
    par = ", parallel=True" if parallel else ""
    # blockwise: no zero test before the body's divisions (it would keep LLVM from vectorising
    # pass 2); a zero length then gives inf/NaN, which the health check stops on
    em = ', error_model="numpy"' if kern.blockwise else ""
    rng = "prange" if parallel else "range"
    uses_energy = "energy" in kern.args
    if kern.blockwise and uses_energy:
        raise ValueError(f"link kernel {kern.name}: a blockwise body writes nothing, so it "
                         "cannot take 'energy' (set blockwise=False)")
    lines = [f"@njit(cache=True{fm}{par}{em})", f"def _link_loop{k}({', '.join(params)}, lsched):"]
    lines += ["    start, order, cptr, echunk = lsched"]
    for z in kern.zero:
        name = ident(resolve(prefix, z))
        if parallel:  # by element halves, as the other element loops: a serial fill would pull
            # the other thread's half of the array across the cores every step
            lines += [f"    for e in prange({name}.shape[0]):", f"        {name}[e, ...] = 0.0"]
        else:
            lines += [f"    {name}[:] = 0.0"]  # (numba's .fill: 8-13x slower)
    if uses_energy:  # a private energy row per chunk, added in chunk order afterwards
        lines += ["    ebuf = np.zeros((echunk.shape[0], energy.shape[0]))"]
    lines += ["    for col in range(cptr.shape[0] - 1):",
              f"        for q in {rng}(cptr[col], cptr[col + 1]):",
              "            c = order[q]",
              "            ec = 0.0"]
    # f[i] of a run of links with the same i (the link list is sorted by i) is added in a
    # register and stored once: the same additions in the same order (no link has j == i), but
    # no store-to-load chain through memory per link (0.9 of the loop; "The link loop in three
    # passes"). Not when the body takes f itself.
    held = hold and "f" not in kern.args
    if held:
        lines += [f"            pi = {NO_ELEMENT}",
                  *(f"            fi{c} = 0.0" for c in range(dim))]

    def arg(s):
        if s in SCALARS:
            return s
        if s == "energy":
            return "ebuf[c]"
        return ident(resolve(prefix, s))

    outs = [f"f{a}" for a in ax]
    args = "".join(f", {arg(s)}" for s in kern.args)
    ng = kern.gather.width if kern.gather else 0
    ns = kern.scatter.width if kern.scatter else 0
    gs = [f"g{n}" for n in range(ng)]
    ss = [f"s{n}" for n in range(ns)]
    gather = f"{', '.join(gs)}, = k{k}g(i, j{args})" if ng else ""
    scatter = f"k{k}s(i, j, {', '.join(ss)}{args})" if ns else ""
    body = (f"{', '.join(outs + ['el'] + ss)} = k{k}(l, i, j, {', '.join(comps)}, d"
            + "".join(f", {g}" for g in gs) + args + ")")
    length = "d = math.sqrt(" + " + ".join(f"{c} * {c}" for c in comps) + ")"
    ends = ["i = links[ul, 0]", "j = links[ul, 1]", "ui = np.uint64(i)", "uj = np.uint64(j)"]
    if kern.blockwise:
        ind = " " * 20
        nd = dim + ng  # pass 1's values per link: the link vector, then the gathered ones
        lines += [f"            bd = np.empty(({nd}, {LINK_BLOCK}))",
                  f"            bf = np.empty(({dim + 1 + ns}, {LINK_BLOCK}))",
                  "            end = np.uint64(start[c + 1])",
                  f"            blk = np.uint64({LINK_BLOCK})",
                  "            for ub in range(np.uint64(start[c]), end, blk):",
                  "                nb = min(blk, end - ub)",
                  "                for b in range(nb):  # pass 1: link vectors, gathered values",
                  ind + "ul = ub + b"]
        lines += [ind + e for e in ends]  # (i, j unused without a gather: dead code)
        lines += [ind + f"bd[{c}, b] = x[uj, {c}] - x[ui, {c}]" for c in range(dim)]
        if ng:
            lines += [ind + gather, *(ind + f"bd[{dim + n}, b] = g{n}" for n in range(ng))]
        lines += ["                for b in range(nb):  # pass 2: the body (vectorised)",
                  ind + "ul = ub + b", ind + "l = np.int64(ul)",
                  ind + "i = links[ul, 0]", ind + "j = links[ul, 1]"]
        lines += [ind + f"d{a} = bd[{c}, b]" for c, a in enumerate(ax)]
        lines += [ind + f"g{n} = bd[{dim + n}, b]" for n in range(ng)]
        lines += [ind + length, ind + body]
        lines += [ind + f"bf[{c}, b] = f{a}" for c, a in enumerate(ax)]
        lines += [ind + f"bf[{dim}, b] = el"]
        lines += [ind + f"bf[{dim + 1 + n}, b] = s{n}" for n in range(ns)]
        lines += ["                for b in range(nb):  # pass 3: into f and the records",
                  ind + "ul = ub + b", ind + "l = np.int64(ul)"]
        if "intact" in present:  # (read at l: tests/test_failure.py looks for this line)
            lines += [ind + "if intact[l] == 0:", ind + "    continue"]
        lines += [ind + e for e in ends]
        lines += [ind + f"f{a} = bf[{c}, b]" for c, a in enumerate(ax)]
        lines += [ind + f"el = bf[{dim}, b]"]
        if ns:
            lines += [ind + f"s{n} = bf[{dim + 1 + n}, b]" for n in range(ns)]
            lines += [ind + scatter]
    else:
        ind = " " * 16
        lines += ["            for ul in range(np.uint64(start[c]), np.uint64(start[c + 1])):",
                  ind + "l = np.int64(ul)"]
        if "intact" in present:  # (read at l: tests/test_failure.py looks for this line)
            lines += [ind + "if intact[l] == 0:", ind + "    continue"]
        lines += [ind + e for e in ends]
        lines += [ind + f"d{a} = x[uj, {c}] - x[ui, {c}]" for c, a in enumerate(ax)]
        lines += [ind + length] + [ind + gather] * bool(ng) + [ind + body]
        lines += [ind + scatter] * bool(ns)
    if "link_e" in present:
        lines += [ind + "link_e[ul] += el"]
    if "link_scale" in present:
        lines += [ind + "s = link_scale[ul]", *(ind + f"f{a} *= s" for a in ax),
                  ind + "el *= s"]
    if held:
        lines += [ind + "if ui != pi:", ind + f"    if pi != {NO_ELEMENT}:",
                  *(ind + f"        f[pi, {c}] = fi{c}" for c in range(dim)),
                  *(ind + f"    fi{c} = f[ui, {c}]" for c in range(dim)), ind + "    pi = ui"]
        lines += [ind + f"fi{c} += f{a}" for c, a in enumerate(ax)]
        lines += [ind + f"f[uj, {c}] -= f{a}" for c, a in enumerate(ax)]
    else:
        for c, a in enumerate(ax):
            lines += [ind + f"f[ui, {c}] += f{a}", ind + f"f[uj, {c}] -= f{a}"]
    if "link_f" in present:  # the force of the link on element i [N], for virial stresses
        lines += [ind + f"link_f[ul, {c}] += f{a}" for c, a in enumerate(ax)]
    lines += [ind + "ec += el"]
    if held:
        lines += [f"            if pi != {NO_ELEMENT}:",
                  *(f"                f[pi, {c}] = fi{c}" for c in range(dim))]
    lines += ["            echunk[c] = ec"]
    lines += ["    e = 0.0", "    for c in range(echunk.shape[0]):", "        e += echunk[c]"]
    if uses_energy:
        lines += ["        for b in range(energy.shape[0]):",
                  "            energy[b] += ebuf[c, b]"]
    lines += ["    return e", "", ""]
    lines += ["@njit(cache=True)", f"def link_loop{k}({', '.join(params)}):",
              '    """The link loop alone (benchmarks, tests): computes the schedule."""',
              f"    return _link_loop{k}({', '.join(params)}, link_schedule(links))", "", ""]
    call = f"_link_loop{k}({', '.join(call_params)}, {_sched(kern.scope)})"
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


def _variant(kern: Kernel, parallel: bool) -> str:
    """Name of the kernel function to import: ``<name>_parallel`` when the parallel module is
    rendered and the kernel's module defines one (an element-parallel ``prange`` version of the
    same source), else the kernel itself."""
    name = kern.name
    if parallel and kern.phase != "link":
        module = sys.modules.get(kern.module) or importlib.import_module(kern.module)
        if getattr(module, f"{name}_parallel", None) is not None:
            return f"{name}_parallel"
    return name


def render(kernels: list[tuple[str, Kernel]], arg_names: list[str], dim: int = 2,
           parallel: bool = False, fuse: bool = True, hold: bool = True) -> str:
    """Source of the step module. ``kernels``: (model prefix, kernel) in call order; ``dim``: the
    spatial dimension of the position arrays (n, dim); ``parallel``: the engine-written loops
    (links, kicks, drift) use ``prange`` (numba ``parallel=True``). The serial and the parallel
    module add the forces in the same order (bit-identical forces). ``fuse``: a step's last
    half-kick, the next step's first and its drift in one pass where nothing runs between them
    (False: separate loops, for benchmarks; the results are the same bit for bit). ``hold``:
    the link loops add f[i] of a run of links with the same i in a register (False: into f per
    link, for tests and benchmarks; bit for bit the same)."""
    imports, loops, force_lines, internal_lines, constrain_lines, failure_lines = \
        [], [], [], [], [], []
    present = set(arg_names)
    schedules = sorted({s for _, kern in kernels for s in kern.args if s in SCHEDULES})
    for _, kern in kernels:
        named = [s for s in kern.args if s in SCHEDULES]
        if named and kern.phase in ("link", "constrain", "failure"):
            raise ValueError(f"kernel {kern.module}.{kern.name} ({kern.phase} phase) names "
                             f"{named}: schedules are given to the force phases only "
                             f"(strain, stress, free, internal, boundary, contact)")
    for k, (prefix, kern) in enumerate(kernels):
        imports.append(f"from {kern.module} import {_variant(kern, parallel)} as k{k}")
        for tag, pp in (("g", kern.gather), ("s", kern.scatter)):
            if pp is not None:
                imports.append(f"from {pp.module} import {pp.name} as k{k}{tag}")
        if kern.phase == "link":
            loop, call = _link_loop(k, prefix, kern, dim, present, parallel, hold)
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

    # the per-link force and energy records are rebuilt by every force evaluation (the
    # global arrays or, for body groups, their views)
    zero_records = [f"    {ident(n)}[{':, :' if n.split('@')[0] == 'link_f' else ':'}] = 0.0"
                    for n in arg_names if n.split("@")[0] in ("link_f", "link_e")]
    scopes = sorted({kern.scope for _, kern in kernels if kern.phase == "link"})
    # the link schedule (one per body group with link kernels): computed once per call of run
    # (up to a chunk of steps), or per call of forces / internal_forces from Python
    sched = "".join(f"{_sched(sc)}, " for sc in scopes) + "".join(f"{s}, " for s in schedules)
    make_sched = [f"    {_sched(sc)} = link_schedule({ident(scoped('links', sc))})"
                  for sc in scopes]
    make_sched += [f"    {s} = link_schedule({ident(SCHEDULES[s])})" for s in schedules]
    par = ", parallel=True" if parallel else ""
    rng = "prange" if parallel else "range"

    def kick(kicks=1, drift=False, ind="        "):
        """The loop of ``kicks`` half-kicks (v += dt f / 2m) and, with ``drift``, the drift that
        also zeroes the forces (x += dt v, f = 0), element by element in one pass. Unsigned
        element index: no negative-index wraparound per access, which ``prange``'s chunk bounds
        would otherwise cost (docs/performance.md, "Unsigned indices")."""
        return [f"{ind}for e in {rng}(n):", f"{ind}    i = np.uint64(e)",
                *([f"{ind}    a = 0.5 * dt / mass[i]"] if kicks else []),
                *(f"{ind}    v[i, {c}] += a * f[i, {c}]" for _ in range(kicks) for c in ax),
                *(f"{ind}    x[i, {c}] += dt * v[i, {c}]" for c in ax if drift),
                *(f"{ind}    f[i, {c}] = 0.0" for c in ax if drift)]

    # Nothing between a step's second half-kick and the next step's first (no constraint,
    # failure or contact check): one pass does both and the drift (fewer passes over v and f,
    # one parallel region instead of three). The same operations on every element, in the same
    # order: bit-identical to the separate loops.
    fused = fuse and not constrain_lines and not failure_lines and "pair_xref" not in arg_names
    if fused:
        steps = ["    if n_steps > 0:", *kick(drift=True, ind="        "),
                 "    for step in range(n_steps):",
                 "        t += dt",
                 f"        _forces(t, dt, {sched}{args})",
                 "        if step + 1 < n_steps:  # this step's last half-kick, the next's first",
                 *kick(kicks=2, drift=True, ind="            "),
                 "        else:",
                 *kick(ind="            "),
                 "        taken += 1"]
    else:
        steps = [
            "    for step in range(n_steps):",
            *kick(),
            f"        constrain(t + 0.5 * dt, dt, {args})",
            *kick(kicks=0, drift=True),  # drift, and zero the forces (one pass, one region)
            "        t += dt",
            f"        _forces(t, dt, {sched}{args})",
            *kick(),
            f"        constrain(t, dt, {args})",
            "        taken += 1",
            *([f"        nb = failure(t, dt, {args})", "        if nb > 0:", "            break"]
              if failure_lines else []),
            *(_rebuild_check(dim) if "pair_xref" in arg_names else [])]

    def wrapper(name, doc):
        return ["@njit(cache=True)", f"def {name}(t, dt, {args}):", f'    """{doc}"""',
                "    f[:, :] = 0.0", *make_sched, f"    return _{name}(t, dt, {sched}{args})",
                "", ""]

    body = [
        "# generated by impactdem.engine.codegen -- do not edit",
        "import math",
        "",
        "import numpy as np",
        "from numba import njit, prange",
        "",
        "from impactdem.engine.schedule import link_schedule",
        *imports,
        "",
        f"PARALLEL = {parallel}",
        "",
        "",
        *loops,
        "@njit(cache=True)",  # calls only (the parallel loops are in the callees)
        f"def _forces(t, dt, {sched}{args}):",
        '    """All forces; f must be zero on entry (run zeroes it in the drift loop)."""',
        *zero_records,
        zero,
        *force_lines,
        "",
        "",
        *wrapper("forces", "All forces at the current state."),
        "@njit(cache=True)",
        f"def _internal_forces(t, dt, {sched}{args}):",
        *zero_records,
        *(internal_lines or ["    pass"]),
        "",
        "",
        *wrapper("internal_forces",
                 "Strain, stress, link and internal phases only (used for the stable time step)."),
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
        f"@njit(cache=True{par})",
        f"def run(n_steps, t, dt, {args}):",
        '    """Up to n_steps velocity-Verlet steps; stops early after a step that broke links.',
        '    Returns (t, steps taken, links broken in the last step, contact list due)."""',
        "    n = x.shape[0]",
        *make_sched,
        "    taken = 0",
        "    nb = 0",
        "    moved = 0",
        *steps,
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


def build(kernels: list[tuple[str, Kernel]], arg_names: list[str], dim: int = 2,
          parallel: bool | None = None):
    """Write (if new) and import the step module; returns the module. ``parallel``: render the
    parallel loops (default: when numba will run more than one thread, engine/threads.py).

    The cache key hashes the rendered source (which carries the parallel and fastmath settings
    in its decorators), the kernel modules and their jitted helpers (the schedule module
    included), the numba version, the template version and, explicitly, the parallel flag and
    the fastmath flag set."""
    from . import threads

    if parallel is None:
        threads.apply_env_once()
        parallel = threads.current() > 1
    source = render(kernels, arg_names, dim, parallel=parallel)
    h = hashlib.sha256(source.encode())
    modules = {m.module for _, k in kernels for m in (k, k.gather, k.scatter) if m is not None}
    for mod in jit_dependencies(modules | {__package__ + ".schedule"}):
        h.update(_module_source(mod).encode())
    h.update(numba.__version__.encode())
    h.update(TEMPLATE_VERSION.encode())
    h.update(f"parallel={bool(parallel)};fastmath={FASTMATH}".encode())
    key = h.hexdigest()[:20]
    name = f"impactdem_step_{key}"
    if name in sys.modules:
        return sys.modules[name]
    path = cache_dir() / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(source)
        os.replace(tmp, path)
    module = compile_child.exec_file(name, path)
    module.SOURCE_PATH = path
    # every run executes the step's machine code as loaded from numba's cache, the first run
    # after a change included: what is not cached is compiled by a child process
    compile_child.install(module)
    return module
