"""Strain-recovery validation and benchmark: convergence, throughput, integration consistency.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_strain.py [--quick] [--write DIR]

1. Convergence on a smooth manufactured field (plane-strain square, 4 lattice spacings, regular
   and 10 %-perturbed lattices): max strain error (interior: centres >= W/4 from the boundary;
   all: every fitted element), observed order, kernel cost [ns/element].
2. Throughput of the shared ``apply_gradient`` kernel on ~1e5 elements, one thread, and the
   operator set-up time. All options share one CSR kernel, so the cost is set by nnz/element.
3. Axisymmetric integration-consistency residuals
   |sum_k V_k dgrad_k/du_i + (V_i/r_i) e_r| / (V_i/r_i) per option (trace = r component of the
   trace part; full = all four components).

``--write DIR`` also writes strain_validation_section.md and strain_performance_section.md.
"""

from __future__ import annotations

import argparse
import itertools
import os
import time
from pathlib import Path

import numpy as np

from impactdem.models.strain.least_squares import LeastSquares
from impactdem.models.strain.mls import MLS
from impactdem.testing.strain import (
    build_lattice,
    convergence_study,
    integration_residual,
    kernel_ns_per_element,
    setup_of,
)

CMD = "NUMBA_NUM_THREADS=1 python benchmarks/bench_strain.py --write /tmp"


def label(m) -> str:
    if isinstance(m, LeastSquares):
        return f"least-squares ({m.weighting})"
    s = f"mls {m.basis} {m.weight} {m.derivatives}"
    if m.ring_weight != "none":
        s += f" ring={m.ring_weight}"
    return s


def convergence_models():
    out = [LeastSquares()]
    for basis, w in itertools.product(("linear", "quadratic"), ("cubic-spline", "quartic-spline",
                                                                "gaussian")):
        out.append(MLS(basis=basis, weight=w))
    out += [MLS(derivatives="diffuse"), MLS(basis="quadratic", derivatives="diffuse")]
    return out


def convergence_table(resolutions) -> str:
    rows = ["| recovery | lattice | err interior (finest) | order interior | err all (finest) "
            "| order all | ns/element |", "|---|---|---|---|---|---|---|"]
    for m in convergence_models():
        for pert in (0.0, 0.1):
            r = convergence_study(m, resolutions, perturbation=pert)
            rows.append(f"| {label(m)} | {'regular' if pert == 0 else 'perturbed 0.1R'} | "
                        f"{r['err_interior'][-1]:.2e} | {r['order_interior']:.2f} | "
                        f"{r['err_all'][-1]:.2e} | {r['order_all']:.2f} | "
                        f"{r['ns_per_element'][-1]:.0f} |")
    return "\n".join(rows)


def performance_table(across: int) -> str:
    lat = build_lattice("plane-strain", across, 1.0, width=1e-2)
    models = [LeastSquares(), MLS(), MLS(support=1.5), MLS(derivatives="diffuse"),
              MLS(basis="quadratic"), MLS(basis="quadratic", support=2.5),
              MLS(basis="quadratic", edge_support=1.25)]
    rows = [f"n = {lat.n_elements} elements (plane strain, regular), one thread.", "",
            "| recovery | support / L | set-up [s] | nnz/element | ns/element | elements/s |",
            "|---|---|---|---|---|---|"]
    for m in models:
        t0 = time.perf_counter()
        s = setup_of(m, lat)
        t_setup = time.perf_counter() - t0
        ns = kernel_ns_per_element(s, lat, repeat=7, min_time=0.2)
        sup = "links" if isinstance(m, LeastSquares) else f"{m.support_factor():g}"
        if getattr(m, "edge_support", 1.0) > 1.0:
            sup += f" (x{m.edge_support:g} at edges)"
        rows.append(f"| {label(m)} | {sup} | {t_setup:.2f} | "
                    f"{s.shared['strain.idx'].size / lat.n_elements:.1f} | {ns:.0f} | "
                    f"{1e9 / ns:.2e} |")
    return "\n".join(rows)


def consistency_table(perturbation: float) -> str:
    lat = build_lattice("axisymmetric", 14, 2.5, width=1e-3, perturbation=perturbation, seed=3)
    X, L = lat.positions, 2.0 * lat.section_radius
    col = np.round(X[:, 0] / (np.sqrt(3.0) * lat.section_radius) - 0.5).astype(int)
    models = [LeastSquares(weighting="uniform"), LeastSquares(weighting="ring")]
    for basis, ring, axis in itertools.product(("linear", "quadratic"), ("none", "mean", "node"),
                                               ("mirror", "none")):
        for der in ("full", "diffuse"):
            models.append(MLS(basis=basis, ring_weight=ring, axis=axis, derivatives=der))
    rows = ["| recovery | axis | interior trace / full | axis column trace / full "
            "| column 1 trace / full | column 2 trace / full |", "|---|---|---|---|---|---|"]
    for m in models:
        d = 1.0 if isinstance(m, LeastSquares) else m.support_factor()
        margin = 2 * d * L + 1.01 * L
        off = ((X[:, 1] - X[:, 1].min() > margin) & (X[:, 1].max() - X[:, 1] > margin)
               & (X[:, 0].max() - X[:, 0] > margin))
        sets = [off & (X[:, 0] > margin), off & (col == 0), off & (col == 1), off & (col == 2)]
        res = integration_residual(setup_of(m, lat), lat)
        axis = "-" if isinstance(m, LeastSquares) else m.axis
        rows.append(f"| {label(m)} | {axis} | " + " | ".join(
            f"{res['trace'][s].max():.1e} / {res['full'][s].max():.1e}" for s in sets) + " |")
    return "\n".join(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller lattices")
    ap.add_argument("--write", type=Path, default=None, help="directory for the .md sections")
    args = ap.parse_args()
    if os.environ.get("NUMBA_NUM_THREADS") != "1":
        print("note: set NUMBA_NUM_THREADS=1 for single-thread numbers (the kernel is serial)")
    res = (8, 16, 32) if args.quick else (16, 32, 64, 128)
    conv = convergence_table(res)
    print("## Convergence (manufactured sinusoidal field)\n\n" + conv + "\n")
    perf = performance_table(100 if args.quick else 316)
    print("## Kernel throughput\n\n" + perf + "\n")
    cons = {p: consistency_table(p) for p in (0.0, 0.1)}
    for p, t in cons.items():
        print(f"## Integration consistency (axisymmetric, perturbation {p} R)\n\n{t}\n")
    if args.write:
        args.write.mkdir(parents=True, exist_ok=True)
        (args.write / "strain_validation_section.md").write_text(
            "### Strain recovery: convergence and integration consistency\n\n"
            f"Command: `{CMD}`\n\nLattice spacings L = W/({', '.join(map(str, res))}) "
            "x 2/sqrt(3) on a plane-strain square W = 10 mm, u = a W (sin kx cos ky, "
            "cos kx sin ky / 2 + sin k(x+y) / 4), k = 2 pi / W, a = 1e-3. Error = max over "
            "elements of |eps_h - eps| / max |eps|; order = slope of log error vs log L.\n\n"
            + conv + "\n\n" + "\n\n".join(
                f"Integration consistency, axisymmetric, perturbation {p} R (max over the set; "
                f"relative to V_i/r_i):\n\n{t}" for p, t in cons.items()) + "\n")
        (args.write / "strain_performance_section.md").write_text(
            "### Strain recovery kernel throughput\n\n"
            f"Command: `{CMD}`\n\nAll recoveries share the CSR kernel `apply_gradient`, so the "
            "cost per element is set by the operator's nnz per element (and memory traffic), "
            "not by the basis or weight; set-up is done once (total Lagrangian).\n\n" + perf
            + "\n")


if __name__ == "__main__":
    main()
