"""The link loop in blocks (issue 12, session 18): the loop before, as is, and in blocks.

The step module of a scene is rendered (``codegen.render``, serial) and turned into variants of
its link loop, imported from throw-away files and timed side by side, interleaved in one process
(best of ``--repeat`` short samples):

- ``before``: the link loop and link law of commit ec3d0eb (int64 indices l, i, j for every
  access: numba emits a negative-index wraparound per access), obtained from the rendered loop
  and the law's source by making their unsigned index copies signed again (``signed``);
- ``as is``: the loop the engine renders and the law as it is (unsigned copies ul, ui, uj of
  the indices for the arrays' accesses);
- ``B=...``: the rendered loop in blocks of B links (``blocked``): a first pass over the block
  calls the link law and keeps fx, fy(, fz), e in buffers of the chunk (L1-resident), a second
  adds them into f (and the link records) in link order. Not in the engine: measured slower
  (docs/performance.md, "The link loop in blocks");
- ``numpy errors``: the loop as is compiled with ``error_model="numpy"`` (not kept), and the
  middle block size of ``--blocks`` compiled so (``B=..., np.err.``: no zero test before the
  divisions, which alone would keep LLVM from vectorising the first pass);
- on the elastic block also the levers one at a time: ``unsigned`` (the unsigned indices with
  the table row-major as before; ``as is`` also reads it column-major), ``fastmath`` and
  ``int32 links`` (measured, not kept).

Scenes: the elastic block of ``impactdem bench`` at each of ``--links`` (link loop in ns per
link and as a fraction of the triad bound, ``BYTES_PER_LINK`` (77 B) per link at the STREAM triad
bandwidth measured in the same run, one thread; the whole step, ``run`` of 20 steps, in ns per
element-step) and the Taylor bar (examples/taylor_bar.toml at ``--across`` columns, 3 us into
the impact: its stabilisation link loop and the whole step, 40 steps per call); all CPU time
(``time.process_time``). Every variant's link forces and link energy, and the positions and
velocities after the timed number of steps, are compared with ``before`` ("bit-identical" or
the largest differences relative to the largest value). ``--asm`` counts packed (vector) and
scalar square roots and divisions in each variant's link loop (``inspect_asm``), and in two
one-line loops: dx / |d| over contiguous arrays and gathered through a link list
(``gather_probe``: what LLVM vectorises on this CPU).

Since session 19 the engine runs the elastic law blockwise (``bench_link_passes.py``); this
benchmark renders every link loop per link, as in session 18, and the elastic law reads X0 from
its table (no unsigned copies of i, j left to make signed: ``before`` differs from ``as is``
there by the loop's indices only).

    NUMBA_NUM_THREADS=1 taskset -c 1 python benchmarks/bench_link_blocks.py \\
        [--links 1e4 1e5 1e6] [--across 24] [--blocks 64 128 256] [--repeat 30] [--asm]
"""

from __future__ import annotations

import argparse
import inspect
import math
import os
import re
import sys
import tempfile
import time

import attrs
import numba
import numpy as np

from impactdem.bench import (
    bench_simulation,
    cpu_seconds_per_step,
    import_source,
    plastic_taylor,
    stream_triad,
)
from impactdem.engine import codegen
from impactdem.engine.schedule import link_schedule

#: The elastic link's bytes in session 18 (5 table columns, X gathered): this benchmark's yardstick.
BYTES_PER_LINK = 56 + 64 / 3
ASM = ("vsqrtpd", "vdivpd", "vsqrtsd", "vdivsd", "vgatherqpd", "vgatherdpd")


LOOP = "for ul in range(np.uint64(start[c]), np.uint64(start[c + 1])):"


UNSIGNED = "ul, ui, uj = np.uint64(l), np.uint64(i), np.uint64(j)"


def signed(src: str, sim, tmp, tag: str) -> str:
    """The rendered step with the link loop and link law of ec3d0eb: int64 l, i, j for every
    access of the loop, and the law's own unsigned copies made signed again (the law's
    function, a copy of its source with that one line changed, in a throw-away module)."""
    src = (src.replace(LOOP, "for ul in range(start[c], start[c + 1]):")
           .replace("ui = np.uint64(i)", "ui = i").replace("uj = np.uint64(j)", "uj = j")
           .replace(codegen.NO_ELEMENT, "-1"))
    for _, kern in sim.kernels:
        body = inspect.getsource(kern.function.py_func)
        if kern.phase != "link" or UNSIGNED not in body:
            continue
        name = kern.name
        import_source("import math\n\nimport numpy as np\nfrom numba import njit\n\n\n"
                      + body.replace(UNSIGNED, "ul, ui, uj = l, i, j"), tmp, f"s18_{tag}_law")
        src = src.replace(f"from {kern.module} import {name} as",
                          f"from s18_{tag}_law import {name} as")
    return src


def blocked(src: str, B: int) -> str:
    """The rendered link loops in blocks of ``B`` links: pass 1 over a block runs the loop body
    up to the link law's call and stores its results in buffers; pass 2 runs the rest of the
    body (records, scale, the additions into f, the energy) from the buffers, in link order."""
    lines, out, k = src.split("\n"), [], 0
    while k < len(lines):
        line = lines[k]
        k += 1
        if line.strip() != LOOP:
            out.append(line)
            continue
        ind = line[:len(line) - len(line.lstrip())]
        body = []
        while lines[k].startswith(ind + "    "):
            body.append(lines[k][len(ind) + 4:])  # the body, its own indentation kept
            k += 1
        call = next(n for n, b in enumerate(body) if "(l, i, j, " in b)
        outs = [o.strip() for o in body[call].split(" = ")[0].split(",")]
        k0 = next((n for n, b in enumerate(body) if b.startswith("if intact")), None)
        skip = ["l = np.int64(ul)", *(body[k0:k0 + 2] if k0 is not None else [])]
        inner = ind + "        "
        rng = f"{ind}    for ul in range(l0, min(l0 + np.uint64({B}), np.uint64(start[c + 1]))):"
        index = ["i = links[ul, 0]", "j = links[ul, 1]", "ui = np.uint64(i)", "uj = np.uint64(j)"]
        out += [*(f"{ind}b{o} = np.empty({B})" for o in outs),
                f"{ind}for l0 in range(np.uint64(start[c]), np.uint64(start[c + 1]), "
                f"np.uint64({B})):",
                rng, *(inner + b for b in body[:call + 1]),
                *(f"{inner}b{o}[ul - l0] = {o}" for o in outs),
                rng, *(inner + b for b in skip + index),
                *(f"{inner}{o} = b{o}[ul - l0]" for o in outs),
                *(inner + b for b in body[call + 1:])]
    return "\n".join(out)


def variants(sim, blocks, tmp, tag, levers):
    """{name: (module, array overrides)}: the scene's serial step module before (ec3d0eb), as
    is and in blocks, ``numpy errors`` (as is, the link loop compiled with
    ``error_model="numpy"``: no zero test before each division; not kept); with ``levers``
    (the elastic law) also ``unsigned`` (the unsigned indices
    alone: the table row-major, as before), ``fastmath`` (as is, the loop compiled with the
    engine's fastmath flags: not kept) and ``int32 links`` (as is, int32 link indices: not
    kept)."""
    # the per-link loop (session 19 made the elastic law blockwise: three passes)
    kernels = [(p, attrs.evolve(k, blockwise=False)) for p, k in sim.kernels]
    src = codegen.render(kernels, sim.arg_names, dim=sim.arrays["x"].shape[1], parallel=False)
    assert LOOP in src, "the rendered link loop changed: update this benchmark"
    srcs = {"before": signed(src, sim, tmp, tag), "as is": src,
            **{f"B={b}": blocked(src, b) for b in blocks}}
    def numpy_errors(text):
        return re.sub(r"@njit\(cache=True([^)]*)\)\ndef _link_loop",
                      r'@njit(cache=True\1, error_model="numpy")\ndef _link_loop', text)

    srcs["numpy errors"] = numpy_errors(src)
    mid = blocks[len(blocks) // 2]
    srcs[f"B={mid}, np.err."] = numpy_errors(srcs[f"B={mid}"])
    if levers:
        srcs["fastmath"] = re.sub(r"@njit\(cache=True\)\ndef _link_loop",
                                  f"@njit(cache=True, fastmath={codegen.FASTMATH})\n"
                                  "def _link_loop", src)
    mods = {name: import_source(s, tmp, f"s18_{tag}_{n}")
            for n, (name, s) in enumerate(srcs.items())}
    rows = {n: np.ascontiguousarray(sim.arrays[n]) for n in sim.arrays if n.endswith(".table")}
    out = {"before": (mods["before"], rows)}
    if levers:
        out["unsigned"] = (mods["as is"], rows)
    out |= {name: (mod, {}) for name, mod in mods.items() if name not in out}
    if levers:
        out["int32 links"] = (mods["as is"], {"links": sim.arrays["links"].astype(np.int32)})
    return out


def link_call(sim, mod, over, prefix="link_law"):
    """The first link loop of ``prefix`` in ``mod`` and its arguments (the schedule given;
    ``over``: arrays replacing the scene's; ``mod.KERNELS``, when set, the kernels it was
    rendered from, else the scene's)."""
    arrays = {**sim.arrays, **over}
    for k, (p, kern) in enumerate(getattr(mod, "KERNELS", sim.kernels)):
        if p == prefix and kern.phase == "link":
            names = codegen.link_loop_params(p, kern, sim.arg_names)
            args = [arrays[n] for n in names] + [link_schedule(arrays["links"])]
            return getattr(mod, f"_link_loop{k}"), args
    raise KeyError(prefix)


def step_args(sim, over):
    """Fresh copies of the step's arguments (``over`` replacing the scene's arrays)."""
    arrays = {**sim.arrays, **over}
    return [arrays[n].copy(order="K") for n in sim.arg_names]


def cpu_per_call(fn, min_time=0.02):
    """CPU seconds per call of ``fn`` over calls lasting at least ``min_time`` [s]."""
    t0 = time.process_time()
    fn()
    calls = max(1, int(min_time / max(time.process_time() - t0, 1e-9)))
    t0 = time.process_time()
    for _ in range(calls):
        fn()
    return (time.process_time() - t0) / calls


def agreement(sim, var, steps):
    """{name: text}: each variant's link forces and energy, and x, v after ``steps`` steps,
    against ``before``: "bit-identical" or the largest differences (relative to the largest
    force, and to the largest x, v)."""
    ix, iv = sim.arg_names.index("x"), sim.arg_names.index("v")
    res = {}
    for name, (mod, over) in var.items():
        fn, args = link_call(sim, mod, over)
        f = sim.arrays["f"]
        f[:] = 0.0
        e = fn(*args)
        st = step_args(sim, over)
        mod.run(steps, sim.time, sim.dt, *st)
        res[name] = (f.copy(), e, st[ix], st[iv])
    ref = res["before"]
    out = {}
    for name, r in res.items():
        if all(np.array_equal(a, b) for a, b in zip(r, ref, strict=True)):
            out[name] = "bit-identical"
            continue
        rel = [float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))
               for a, b in zip(r, ref, strict=True)]
        out[name] = "f {:.1e}, e {:.1e}, x {:.1e}, v {:.1e}".format(*rel)
    return out


def asm_counts(fn, args):
    """Square roots and divisions (packed and scalar) in ``fn`` compiled for ``args``."""
    text = fn.inspect_asm(tuple(numba.typeof(a) for a in args))
    return {op: len(re.findall(rf"\b{op}\b", text)) for op in ASM}


def measure(sim, var, repeat, steps, triad=False):
    """Best CPU seconds per link-loop call and per step of each variant, interleaved (and the
    best triad bandwidth [B/s] of the same rounds when ``triad``)."""
    calls = {name: link_call(sim, mod, over) for name, (mod, over) in var.items()}
    best = {name: [math.inf, math.inf] for name in var}
    bw = 0.0
    for _ in range(repeat):
        for name, (fn, args) in calls.items():
            best[name][0] = min(best[name][0], cpu_per_call(lambda: fn(*args)))  # noqa: B023
        for name, (mod, over) in var.items():
            best[name][1] = min(best[name][1], cpu_seconds_per_step(
                mod, step_args(sim, over), sim.time, sim.dt, steps))
        if triad:
            bw = max(bw, stream_triad(repeat=1))
    return best, bw, calls


def report(sim, what, var, opt, steps, tmp, triad):
    nl, ne = sim.arrays["links"].shape[0], sim.arrays["x"].shape[0]
    agree = agreement(sim, var, steps)
    best, bw, calls = measure(sim, var, opt.repeat, steps, triad)
    print(f"{what}: {ne} elements, {nl} links; CPU time, best of {opt.repeat}"
          + (f"; STREAM triad {bw / 1e9:.1f} GB/s (one thread, same rounds)" if triad else ""))
    print("  variant        link loop: ns/link ns/element" + (" % of triad" if triad else "")
          + "  ratio | step: ns/element-step  element-steps/s  ratio | link f, e; x, v after "
          f"{steps} steps against before")
    t0, s0 = best["before"]
    for name, (t, s) in best.items():
        frac = f" {100.0 * (nl / t) * BYTES_PER_LINK / bw:9.1f} %" if triad else ""
        print(f"  {name:13s} {1e9 * t / nl:17.2f} {1e9 * t / ne:10.2f}{frac} {t / t0:6.3f} | "
              f"{1e9 * s / ne:20.2f} {ne / s:16.3g} {s / s0:6.3f} | {agree[name]}")
    if opt.asm:
        for name, (fn, args) in calls.items():
            print(f"  asm {name:13s} {asm_counts(fn, args)}")


@numba.njit(error_model="numpy")
def _unit_contiguous(dx, dy, out):
    for b in range(dx.shape[0]):
        out[b] = dx[b] / math.sqrt(dx[b] * dx[b] + dy[b] * dy[b])


@numba.njit(error_model="numpy")
def _unit_gathered(x, links, out):
    for l in range(links.shape[0]):
        i = np.uint64(links[l, 0])
        j = np.uint64(links[l, 1])
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        out[l] = dx / math.sqrt(dx * dx + dy * dy)


def gather_probe() -> None:
    """What LLVM vectorises on this CPU: dx / |d| over contiguous arrays against the same with
    dx, dy gathered through a link list (``error_model="numpy"``: no zero test; no scatter)."""
    rng = np.random.default_rng(0)
    x, links = rng.random((1000, 2)), rng.integers(0, 1000, (3000, 2))
    cases = {"contiguous": (_unit_contiguous, (x[:, 0].copy(), x[:, 1].copy(), np.empty(1000))),
             "gathered": (_unit_gathered, (x, links, np.empty(3000)))}
    import llvmlite.binding as ll

    print(f"gather probe (target CPU {numba.core.config.CPU_NAME or ll.get_host_cpu_name()}, "
          f"LLVM {'.'.join(map(str, ll.llvm_version_info))}):")
    for name, (fn, args) in cases.items():
        fn(*args)
        print(f"  {name:10s} {asm_counts(fn, args)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--links", type=float, nargs="*", default=[1e4, 1e5, 1e6])
    ap.add_argument("--across", type=int, nargs="*", default=[24])
    ap.add_argument("--blocks", type=int, nargs="+", default=[64, 128, 256])
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--asm", action="store_true")
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}; CPUs {sorted(os.sched_getaffinity(0))}")
    if opt.asm:
        gather_probe()
    with tempfile.TemporaryDirectory() as tmp:
        sys.path.insert(0, tmp)  # the step variants import their old link laws from there
        for m in opt.links:
            sim = bench_simulation(int(m))
            var = variants(sim, opt.blocks, tmp, f"el{int(m)}", levers=True)
            report(sim, "elastic block", var, opt, 20, tmp, triad=True)
        for k in opt.across:
            sim = plastic_taylor(k)
            var = variants(sim, opt.blocks, tmp, f"ty{k}", levers=False)
            report(sim, f"Taylor bar K = {k}, 3 us into the impact (stabilisation links)", var,
                   opt, 40, tmp, triad=False)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
