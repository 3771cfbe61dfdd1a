"""Accuracy per second on the Taylor bar: DEM against the reference FE, interleaved in one run
(docs/performance.md "Accuracy per second").

    NUMBA_NUM_THREADS=1 python benchmarks/taylor_speed_error.py [--case copper-227]
        [--dem 6 8 10 12 16] [--fe 4 6 8 10 12] [--fe-reference 12 16 20 24 | --reference L R]
        [--out docs/figures]

The error of a run is max(|err L_f|, |err R_max|) against the Richardson-extrapolated fine FE
(impactdem.reference.richardson; or ``--reference L_f R_max`` in mm, e.g. from
taylor_materials.py). Both solvers are compiled first (a tiny warm-up run each), then the
resolutions are run alternately, FE then DEM, with the same thread count, so that the load of a
shared machine falls on both alike; wall times are the run itself (the DEM's scene set-up and
cached compile are reported apart). The wall time each needs for 0.5 % is interpolated
log-log between the bracketing resolutions and their ratio is printed. DEM observables: the
engine's L_f and R_max surf (end faces and outer edges carried by F); FE: body length and the
largest node radius.
"""

from __future__ import annotations

import argparse
import math
import os
import time
import tomllib
from pathlib import Path

import numpy as np
from taylor_cases import CASES, SCENE, fe_config

from impactdem.config import scene_from_dict
from impactdem.engine import Simulation
from impactdem.plugins import get_plugins
from impactdem.reference import run_taylor_fe
from impactdem.reference.richardson import richardson

TARGET = 0.005


def dem_run(case: str, K: int, end: float | None = None) -> dict:
    mat, v = CASES[case]
    d = tomllib.loads(SCENE.read_text())
    d["material"].update(mat)
    d["initial"]["velocity"] = [0.0, -v]
    d["lattice"]["elements_across"] = K
    d["output"] = {"frames": 4}
    if end is not None:
        d["time"]["end"] = end
    t = time.perf_counter()
    sim = Simulation(scene_from_dict(d, get_plugins().registry, source=str(SCENE)))
    setup = time.perf_counter() - t
    t = time.perf_counter()
    s = sim.run()
    return {"wall_s": time.perf_counter() - t, "setup_s": setup, "steps": s["steps"],
            "elements": sim.lattice.n_elements, "length_m": s["length_m"],
            "max_radius_m": s["max_radius_surface_m"]}


def fe_run(case: str, n: int, end: float | None = None) -> dict:
    cfg = fe_config(case, n)
    if end is not None:
        cfg = type(cfg)(**{**cfg.__dict__, "end_time": end})
    t = time.perf_counter()
    r = run_taylor_fe(cfg, n_frames=4)
    return {"wall_s": time.perf_counter() - t, "setup_s": 0.0, "steps": r.n_steps,
            "elements": n * 10 * n, "length_m": r.length_m, "max_radius_m": r.max_radius_m}


def time_to_target(rows, target=TARGET) -> float:
    """Wall time for error = target, log-log between the bracketing rows (nan if not
    bracketed)."""
    rows = sorted(rows, key=lambda r: r["wall_s"])
    for a, b in zip(rows, rows[1:], strict=False):
        if a["err"] > target >= b["err"]:
            s = math.log(target / a["err"]) / math.log(b["err"] / a["err"])
            return math.exp(math.log(a["wall_s"]) + s * math.log(b["wall_s"] / a["wall_s"]))
    return rows[0]["wall_s"] if rows and rows[0]["err"] <= target else math.nan


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--case", default="copper-227", choices=list(CASES))
    p.add_argument("--dem", type=int, nargs="+", default=[6, 8, 10, 12, 16])
    p.add_argument("--fe", type=int, nargs="+", default=[4, 6, 8, 10, 12])
    p.add_argument("--fe-reference", type=int, nargs="+", default=[12, 16, 20, 24])
    p.add_argument("--reference", type=float, nargs=2, default=None, metavar=("L_MM", "R_MM"))
    p.add_argument("--out", default="docs/figures")
    args = p.parse_args(argv)
    threads = os.environ.get("NUMBA_NUM_THREADS", "all")
    if args.reference:
        L0, R0 = (x * 1e-3 for x in args.reference)
        print(f"reference (given): L_f {L0 * 1e3:.4f} mm, R_max {R0 * 1e3:.4f} mm")
    else:
        refs = [fe_run(args.case, n) for n in args.fe_reference]
        h = [1.0 / n for n in args.fe_reference]
        eL = richardson(h, [r["length_m"] for r in refs])
        eR = richardson(h, [r["max_radius_m"] for r in refs])
        L0, R0 = eL.value, eR.value
        print(f"reference: Richardson over FE {args.fe_reference}: L_f {L0 * 1e3:.4f} ± "
              f"{eL.error * 1e3:.4f} mm (order {eL.order:.2f}), R_max {R0 * 1e3:.4f} ± "
              f"{eR.error * 1e3:.4f} mm (order {eR.order:.2f})")
    dem_run(args.case, 4, end=2e-6)  # compile (or load the cache) before timing
    fe_run(args.case, 2, end=2e-6)
    rows = []
    print(f"\nthreads: {threads}\n")
    print("| solver | resolution | elements | steps | wall (s) | L_f (mm) | R_max (mm) | err L_f | "
          "err R_max | max err |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for i in range(max(len(args.fe), len(args.dem))):
        for solver, levels, run in (("FE", args.fe, fe_run), ("DEM", args.dem, dem_run)):
            if i >= len(levels):
                continue
            n = levels[i]
            r = run(args.case, n)
            r.update(solver=solver, n=n, eL=r["length_m"] / L0 - 1, eR=r["max_radius_m"] / R0 - 1)
            r["err"] = max(abs(r["eL"]), abs(r["eR"]))
            rows.append(r)
            res = f"{n}x{10 * n}" if solver == "FE" else f"K = {n}"
            print(f"| {solver} | {res} | {r['elements']} | {r['steps']} | {r['wall_s']:.2f} | "
                  f"{r['length_m'] * 1e3:.4f} | {r['max_radius_m'] * 1e3:.4f} | "
                  f"{100 * r['eL']:+.2f} % | {100 * r['eR']:+.2f} % | {100 * r['err']:.2f} % |",
                  flush=True)
    t_fe = time_to_target([r for r in rows if r["solver"] == "FE"])
    t_dem = time_to_target([r for r in rows if r["solver"] == "DEM"])
    print(f"\nwall time to {100 * TARGET:.1f} % (log-log interpolation): FE {t_fe:.2f} s, "
          f"DEM {t_dem:.2f} s, FE/DEM = {t_fe / t_dem:.2f}")
    _figure(rows, Path(args.out), args.case, threads, t_fe, t_dem)


def _figure(rows, out: Path, case: str, threads: str, t_fe: float, t_dem: float):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for solver, style in (("FE", "s-"), ("DEM", "o-")):
        rr = [r for r in rows if r["solver"] == solver]
        label = "reference FE (Q4), n x 10n" if solver == "FE" else "DEM Mode H, K columns"
        ax.loglog([r["wall_s"] for r in rr], [100 * r["err"] for r in rr], style, label=label)
        for r in rr:
            ax.annotate(str(r["n"]), (r["wall_s"], 100 * r["err"]), fontsize=7,
                        textcoords="offset points", xytext=(3, 3))
    ax.axhline(100 * TARGET, color="grey", lw=0.8, ls="--")
    ax.set_xlabel(f"wall time [s], same machine, NUMBA_NUM_THREADS={threads}, interleaved")
    ax.set_ylabel("max(|err L_f|, |err R_max|) [%]")
    ax.set_title(f"Taylor bar {case}: error against the extrapolated FE\n"
                 f"time to 0.5 %: FE {t_fe:.1f} s, DEM {t_dem:.1f} s", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / f"taylor_accuracy_per_second_{case}.png"
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
