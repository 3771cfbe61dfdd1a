"""The link loop in three passes (issue 12, session 19): the elastic link kernel per link and
blockwise (``Kernel.blockwise``), side by side in one process.

The step module of the elastic block of ``impactdem bench`` is rendered (``codegen.render``) in
variants, imported from throw-away files and timed interleaved (CPU time, best of
``--repeat`` short samples), with the STREAM triad of the same rounds (one thread):

- ``gathered``: the loop per link around the law of session 18, which reads the reference link
  vector as X[j] - X[i] (a copy of its source here), on the same table;
- ``per link``: the loop per link around the law as it is (X0 = X_j - X_i read from its table);
- ``B=...``: the blockwise loop with ``LINK_BLOCK`` = B links per block: pass 1 the link
  vectors into a buffer, pass 2 the law over the buffer (vectorised), pass 3 the additions into
  f in link order;
- ``held``: f[i] of a run of links with the same i added in a register and stored once
  (``codegen.render(hold=True)``, the engine's default; without: into f per link). The engine
  runs ``B=32, held``.

Printed per variant: ns per link, the fraction of the triad bound at the bytes the variant
moves if nothing is reused from cache (``bytes_moved``: the link list, the table columns the law
reads, x, f and for ``gathered`` X; ``bench.BYTES_PER_LINK`` for the others) and at the earlier
sessions' 77 B yardstick (5 table columns, X gathered), the ratio to ``gathered``, the whole
step (``run`` of 20 steps) per element-step, and whether the
link forces, link energy and x, v after 20 steps equal ``gathered``'s bit for bit. ``--asm``
counts packed and scalar square roots and divisions in each variant's link loop.
``--parallel`` renders the parallel step module (set NUMBA_NUM_THREADS). ``--taylor K``: also
the Taylor bar at K columns, 3 us into the impact (``bench.plastic_taylor``), with Mode H's
stabilisation link loop per link and blockwise (its law gathers F_i + F_j in pass 1 and adds
into dE/dF in pass 3: ``Kernel.gather``, ``Kernel.scatter``), and blockwise with fastmath (as
the loop was compiled until session 19); 40 steps per step sample.

    NUMBA_NUM_THREADS=1 taskset -c 1 python benchmarks/bench_link_passes.py \\
        [--links 1e4 1e5 1e6] [--blocks 16 32 64] [--repeat 20] [--asm] [--parallel]
        [--taylor 24]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

import attrs
from bench_link_blocks import agreement, asm_counts, measure

from impactdem.bench import BYTES_PER_LINK, bench_simulation, import_source, plastic_taylor
from impactdem.engine import codegen

#: The earlier sessions' yardstick: 5 table columns and X gathered (bench_link_blocks.py).
YARDSTICK_S18 = 56 + 64 / 3

GATHERED_LAW = '''
import numpy as np
from numba import njit


@njit(inline="always")
def elastic_link_gathered(l, i, j, dx, dy, d, X, table):
    """The elastic law of session 18: X[j] - X[i] gathered per link."""
    ul, ui, uj = np.uint64(l), np.uint64(i), np.uint64(j)
    kn = table[ul, 0]
    ks = table[ul, 1]
    dn = d - table[ul, 2]
    us = ((dx - (X[uj, 0] - X[ui, 0])) * table[ul, 3] + (dy - (X[uj, 1] - X[ui, 1]))
          * table[ul, 4])
    fn = kn * dn / d
    fs = ks * us
    return (fn * dx + fs * table[ul, 3], fn * dy + fs * table[ul, 4],
            0.5 * (kn * dn * dn + ks * us * us))
'''


def bytes_moved(gathered: bool) -> float:
    """Bytes per link if nothing is reused from cache: links (16), the table columns the law
    reads (5 gathered, 7 as is: 8 B each), x read (16 B per element), f read and written (32),
    X read when gathered (16); a plane lattice has ~3 links per element."""
    per_element = 16 + 32 + (16 if gathered else 0)
    out = 16 + 8 * (5 if gathered else 7) + per_element / 3.0
    assert gathered or out == BYTES_PER_LINK
    return out


def variants(sim, blocks, tmp, tag, parallel):
    """{name: (module, {})}: the step module of ``sim`` with its link loop in each variant."""
    dim = sim.arrays["x"].shape[1]
    law = import_source(GATHERED_LAW, tmp, f"s19_{tag}_law").elastic_link_gathered

    def with_law(blockwise, function=None, args=None):
        out = []
        for p, k in sim.kernels:
            if k.phase == "link" and k.name == "elastic_link":
                k = attrs.evolve(k, blockwise=blockwise, function=function or k.function,
                                 args=args or k.args)
            out.append((p, k))
        return out

    default = codegen.LINK_BLOCK
    kernels = {"gathered": (with_law(False, law, ("X", "self.table")), default, False),
               "per link": (with_law(False), default, False),
               "per link, held": (with_law(False), default, True),
               f"B={default}": (with_law(True), default, False),
               **{f"B={b}, held": (with_law(True), b, True) for b in blocks}}
    out = {}
    try:
        for n, (name, (kern, block, hold)) in enumerate(kernels.items()):
            codegen.LINK_BLOCK = block
            src = codegen.render(kern, sim.arg_names, dim=dim, parallel=parallel, hold=hold)
            mod = import_source(src, tmp, f"s19_{tag}_{n}")
            mod.KERNELS = kern  # for link_call: the gathered law takes X
            out[name] = (mod, {})
    finally:
        codegen.LINK_BLOCK = default
    return out


def mode_h_variants(sim, tmp, tag, parallel):
    """{name: (module, {})}: the Taylor bar's step with Mode H's stabilisation link loop per
    link (``per link``: into f per link; ``per link, held``), as the engine runs it
    (``B=32, held``: pass 1 gathers F_i + F_j, pass 3 adds into dE/dF) and so with fastmath
    (``B=32, fastmath``: how the loop was compiled until session 19)."""
    dim = sim.arrays["x"].shape[1]
    per_link = [(p, attrs.evolve(k, blockwise=False)) for p, k in sim.kernels]
    fast = [(p, attrs.evolve(k, fastmath=True) if k.phase == "link" else k)
            for p, k in sim.kernels]
    kinds = {"per link": (per_link, False), "per link, held": (per_link, True),
             f"B={codegen.LINK_BLOCK}, held": (sim.kernels, True),
             f"B={codegen.LINK_BLOCK}, fastmath": (fast, True)}
    out = {}
    for n, (name, (kern, hold)) in enumerate(kinds.items()):
        src = codegen.render(kern, sim.arg_names, dim=dim, parallel=parallel, hold=hold)
        mod = import_source(src, tmp, f"s19_{tag}_{n}")
        out[name] = (mod, {})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--links", type=float, nargs="*", default=[1e4, 1e5, 1e6])
    ap.add_argument("--blocks", type=int, nargs="+", default=[16, 32, 64])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--asm", action="store_true")
    ap.add_argument("--parallel", action="store_true")
    ap.add_argument("--taylor", type=int, nargs="*", default=[],
                    help="also the Taylor bar's Mode H link loop at these columns K")
    opt = ap.parse_args()
    import numba

    print(f"load average before: {os.getloadavg()}; CPUs {sorted(os.sched_getaffinity(0))}; "
          f"{'parallel' if opt.parallel else 'serial'} step module, "
          f"{numba.get_num_threads()} thread(s); engine LINK_BLOCK = {codegen.LINK_BLOCK}")
    steps = 20
    with tempfile.TemporaryDirectory() as tmp:
        sys.path.insert(0, tmp)
        for m in opt.links:
            sim = bench_simulation(int(m))
            var = variants(sim, opt.blocks, tmp, f"el{int(m)}", opt.parallel)
            agree = agreement(sim, {"before": var["gathered"], **var}, steps)
            best, bw, calls = measure(sim, var, opt.repeat, steps, triad=True)
            nl, ne = sim.arrays["links"].shape[0], sim.arrays["x"].shape[0]
            print(f"elastic block: {ne} elements, {nl} links; CPU time, best of {opt.repeat}; "
                  f"STREAM triad {bw / 1e9:.1f} GB/s (one thread, same rounds)")
            print("  variant          ns/link  bytes  % triad (own bytes, 77 B)  ratio | step "
                  "ns/element-step  ratio | against gathered")
            t0, s0 = best["gathered"]
            for name, (t, s) in best.items():
                nbytes = bytes_moved(name == "gathered")
                own, yard = (100.0 * (nl / t) * b / bw for b in (nbytes, YARDSTICK_S18))
                print(f"  {name:15s} {1e9 * t / nl:8.2f} {nbytes:6.1f} {own:9.1f} % {yard:7.1f} %"
                      f" {t / t0:10.3f} | {1e9 * s / ne:20.2f} {s / s0:6.3f} | {agree[name]}")
            if opt.asm:
                for name, (fn, args) in calls.items():
                    print(f"  asm {name:15s} {asm_counts(fn, args)}")
        for k in opt.taylor:
            sim = plastic_taylor(k)
            var = mode_h_variants(sim, tmp, f"ty{k}", opt.parallel)
            agree = agreement(sim, {"before": var["per link"], **var}, 40)
            best, _, calls = measure(sim, var, opt.repeat, 40)
            nl, ne = sim.arrays["links"].shape[0], sim.arrays["x"].shape[0]
            print(f"Taylor bar K = {k}, 3 us into the impact: {ne} elements, {nl} links "
                  f"(Mode H stabilisation links); CPU time, best of {opt.repeat}")
            print("  variant          ns/link  ratio | step ns/element-step  ratio | "
                  "against per link (largest differences, relative)")
            t0, s0 = best["per link"]
            for name, (t, st) in best.items():
                print(f"  {name:15s} {1e9 * t / nl:8.2f} {t / t0:6.3f} | {1e9 * st / ne:20.2f} "
                      f"{st / s0:6.3f} | {agree[name]}")
            if opt.asm:
                for name, (fn, args) in calls.items():
                    print(f"  asm {name:15s} {asm_counts(fn, args)}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
