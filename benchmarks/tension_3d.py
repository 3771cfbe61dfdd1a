"""3D bar in uniaxial tension and compression to failure (docs/validation.md §13.12).

    NUMBA_NUM_THREADS=1 python benchmarks/tension_3d.py [--across 4 8 12] [--transits 40]
    NUMBA_NUM_THREADS=1 python benchmarks/tension_3d.py --sweep --across 8 --laws mls-stress-3d
    NUMBA_NUM_THREADS=1 python benchmarks/tension_3d.py --trace --across 12 --laws mls-stress-3d
    ... --sweep --fitted-only ...    # the same with fits over fitted neighbours only (experiment)

For each link law (paper-3d, mls-stress-3d, elastic material, uniform strength m = 0) and
resolution K (grid steps across the 2 mm side): the nominal stress at the first break over
sigma_t (tension, frictionless driven end faces) and over sigma_c (compression, element mode),
the share of first-broken links that cross a plane normal to the load at 45 degrees, and, after
running on to the end of the loading (twice the failure strain), the fragment count, the free
elements (no strain fit), the fracture energy over the boundary work and the energy balance
(total / boundary work); then the bar with its bottom face clamped (all components): nominal
at the first break and the first separation (fragment count and sizes, the heights of the
links that separate the pieces). CPU seconds per case.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from impactdem.analysis import tension3d
from impactdem.analysis.fragments import fragment_labels

SIGMA_C = 3.0 * tension3d.SIGMA_T


def labels(sim) -> np.ndarray:
    a = sim.arrays
    return fragment_labels(a["mass"].size, a["links"], a["intact"].astype(bool))


def tension_case(law: str, K: int, transits: float) -> dict:
    t0 = time.process_time()
    data = tension3d.bar(law, across=K, transits=transits)
    r = tension3d.first_break(data)
    sim = r["sim"]
    nz = np.abs(r["normals"][:, 2])
    normal = float(np.mean(np.isclose(nz, 2 ** -0.5, atol=1e-6)))
    T = data["time"]["end"]
    while sim.time < T:  # the broken lattice's stable step is recalibrated every 200 steps
        dt = 0.5 * sim.calibrate_time_step(n_iter=30)
        sim.advance(max(1, min(200, int((T - sim.time) / dt))), dt)
    e = sim.energies()
    return {"n": sim.lattice.n_elements, "peak": r["peak"] / tension3d.SIGMA_T,
            "normal": normal, "first": len(r["modes"]),
            "fragments": int(labels(sim).max()) + 1, "free": int(sim.arrays["free"].sum()),
            "balance": e["total"] / e["boundary_work"],
            "fracture": e["fracture"] / e["boundary_work"], "cpu": time.process_time() - t0}


def compression_case(law: str, K: int, transits: float) -> dict:
    t0 = time.process_time()
    r = tension3d.first_break(tension3d.bar(law, across=K, transits=transits, sign=-1.0,
                                            strength=SIGMA_C, compressive=SIGMA_C))
    return {"peak": r["peak"] / SIGMA_C, "modes": sorted(set(r["modes"].tolist())),
            "cpu": time.process_time() - t0}


def clamped_case(law: str, K: int, transits: float) -> dict:
    t0 = time.process_time()
    data = tension3d.bar(law, across=K, transits=transits)
    data["boundary"][0]["components"] = ["all"]
    r = tension3d.first_break(data)
    sim, a = r["sim"], r["sim"].arrays
    T = data["time"]["end"]
    lab = labels(sim)
    while lab.max() == 0 and sim.time < T:
        sim.advance(10, 0.5 * sim.dt_crit)
        lab = labels(sim)
    L = a["links"][a["intact"] == 0]
    sep = L[lab[L[:, 0]] != lab[L[:, 1]]]
    z = np.unique(np.round(0.5 * (a["X"][sep[:, 0], 2] + a["X"][sep[:, 1], 2]) * 1e3, 3))
    sizes = np.sort(np.bincount(lab))[::-1]
    return {"peak": r["peak"] / tension3d.SIGMA_T, "pieces": int(lab.max()) + 1,
            "sizes": sizes[:3].tolist(), "z_mm": z.tolist(), "cpu": time.process_time() - t0}


def post_failure(law: str, K: int, safety: float, every: int, transits: float) -> dict:
    """The bar run on from its first break to the end of the loading with the step
    ``safety`` x the power-iteration limit, recalibrated every ``every`` steps."""
    data = tension3d.bar(law, across=K, transits=transits)
    sim = tension3d.first_break(data)["sim"]
    T = data["time"]["end"]
    while sim.time < T:
        dt = safety * sim.calibrate_time_step(n_iter=30)
        sim.advance(max(1, min(every, int((T - sim.time) / dt))), dt)
    e = sim.energies()
    return {"balance": e["total"] / e["boundary_work"],
            "kinetic": e["kinetic"] / e["boundary_work"],
            "fracture": e["fracture"] / e["boundary_work"],
            "fragments": int(labels(sim).max()) + 1}


def fit_fitted_neighbours_only() -> None:
    """``--fitted-only``: an experiment on the engine (not the library's behaviour): the strain
    rebuild after breaks fits (and counts for the 6-link threshold) only the links to elements
    that keep a fit, repeated until no more elements go free; Simulation._rebuild_strain is
    wrapped for this process only."""
    from impactdem.engine import simulation as S
    from impactdem.models.strain.operator import FLAG_NONE

    original = S.Simulation._rebuild_strain

    def rebuild(strain, lattice, arrays, intact, new_links, link_law, put):
        free = arrays["strain.flag"] >= FLAG_NONE
        links = arrays["links"]
        for _ in range(20):
            use = intact & ~(free[links[:, 0]] | free[links[:, 1]])
            original(strain, lattice, arrays, use, new_links, link_law, put)
            now = arrays["strain.flag"] >= FLAG_NONE
            if np.array_equal(now, free):
                break
            free = now

    S.Simulation._rebuild_strain = staticmethod(rebuild)


def sweep(law: str, K: int, transits: float) -> None:
    """``--sweep``: the post-failure outcome against the step (chaotic fragmentation)."""
    print(f"{law}, K = {K}: after the first break, against the step")
    print("| safety | recalibrated every | balance | kinetic / work | fracture / work | "
          "fragments |")
    print("|---|---|---|---|---|---|")
    for safety, every in ((0.5, 200), (0.25, 50), (0.1, 20)):
        r = post_failure(law, K, safety, every, transits)
        print(f"| {safety} | {every} | {100 * r['balance']:+.2f} % | {r['kinetic']:.2f} | "
              f"{r['fracture']:.2f} | {r['fragments']} |", flush=True)


def trace(law: str, K: int, transits: float, chunks: int = 8) -> None:
    """``--trace``: after the first break, every 200 steps (safety 0.5, recalibrated): kinetic
    energy and fracture bucket over the boundary work, free elements, the range of det F of
    the elements with a fit, the largest speed."""
    data = tension3d.bar(law, across=K, transits=transits)
    sim = tension3d.first_break(data)["sim"]
    a = sim.arrays
    print(f"{law}, K = {K}: after the first break")
    print("| t [us] | kinetic / work | fracture / work | free | det F of fitted elements | "
          "max speed [m/s] |")
    print("|---|---|---|---|---|---|")
    for _ in range(chunks):
        dt = 0.5 * sim.calibrate_time_step(n_iter=30)
        sim.advance(200, dt)
        e = sim.energies()
        fit = a["free"] == 0
        J = np.linalg.det(a["F"][fit]) if "F" in a else np.ones(1)
        print(f"| {sim.time * 1e6:.2f} | {e['kinetic'] / e['boundary_work']:.3f} | "
              f"{e['fracture'] / e['boundary_work']:.3f} | {int((~fit).sum())} | "
              f"{J.min():.3f} - {J.max():.3f} | {np.abs(a['v']).max():.1f} |", flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--across", type=int, nargs="+", default=[4, 8, 12])
    p.add_argument("--transits", type=float, default=40.0)
    p.add_argument("--laws", nargs="+", default=["paper-3d", "mls-stress-3d"])
    p.add_argument("--sweep", action="store_true",
                   help="instead: the post-failure outcome of each law and K against the step")
    p.add_argument("--trace", action="store_true",
                   help="instead: the energies after the first break, every 200 steps")
    p.add_argument("--fitted-only", action="store_true",
                   help="experiment: fits after breaks use only links to fitted elements")
    args = p.parse_args()
    if args.fitted_only:
        fit_fitted_neighbours_only()
    if args.trace:
        for law in args.laws:
            for K in args.across:
                trace(law, K, args.transits)
        return
    if args.sweep:
        for law in args.laws:
            for K in args.across:
                sweep(law, K, args.transits)
        return
    print("| link law | K | elements | tension: nominal / sigma_t | first broken (45 deg) | "
          "fragments, free elements, fracture / work, balance at T | compression: "
          "nominal / sigma_c (modes) | clamped bottom: "
          "nominal / sigma_t, first separation (sizes, z [mm]) | CPU s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for law in args.laws:
        for K in args.across:
            t = tension_case(law, K, args.transits)
            c = compression_case(law, K, args.transits)
            g = clamped_case(law, K, args.transits)
            print(f"| {law} | {K} | {t['n']} | {t['peak']:.4f} | {t['first']} "
                  f"({100 * t['normal']:.0f} %) | {t['fragments']}, {t['free']}, "
                  f"{t['fracture']:.2f}, "
                  f"{100 * t['balance']:+.2f} % | {c['peak']:.4f} "
                  f"({', '.join(map(str, c['modes']))}) | {g['peak']:.4f}, {g['pieces']} "
                  f"({g['sizes']}, {g['z_mm']}) | {t['cpu'] + c['cpu'] + g['cpu']:.0f} |",
                  flush=True)


if __name__ == "__main__":
    main()
