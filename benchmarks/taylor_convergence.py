"""Taylor bar: convergence and speed against error for every formulation (docs/validation.md).

    python benchmarks/taylor_convergence.py [--levels 6 8 12 16 24] [--fe 16] [--out docs/figures]

Runs the DEM (examples/taylor_bar.toml) at several resolutions with each formulation that is
stable at nu = 0.35, the reference FE (impactdem.reference) at a fine resolution, and prints a
markdown table (elements, steps, wall time, L_f, R_max both conventions, errors against the fine
FE) plus a speed-versus-error figure. Wall times are single-thread and machine-dependent; the
ratios between rows of one run are what to compare.
"""

from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path

from impactdem.config import scene_from_dict
from impactdem.engine import Simulation
from impactdem.errors import ImpactDEMError
from impactdem.plugins import get_plugins
from impactdem.reference import FEConfig, run_taylor_fe

SCENE = Path(__file__).resolve().parents[1] / "examples" / "taylor_bar.toml"
FORMULATIONS = {"mls-stress": {"model": "mls-stress", "alpha": 0.03},
                "mls-shear": {"model": "mls-shear"}, "paper": {"model": "paper"}}


def run_dem(law: str, K: int) -> dict:
    """One DEM run of the Taylor scene with link law ``law`` at K columns across the radius."""
    data = tomllib.loads(SCENE.read_text())
    data["link_law"] = dict(FORMULATIONS[law])
    data["lattice"]["elements_across"] = K
    data["output"] = {"frames": 20}
    data["allow_unstable"] = law != "mls-stress"  # run the others anyway, to show what happens
    try:
        sim = Simulation(scene_from_dict(data, get_plugins().registry, source=str(SCENE)))
        t = time.perf_counter()
        s = sim.run()
        s["wall_total_s"] = time.perf_counter() - t
        s["elements"] = sim.lattice.n_elements
        s["status"] = "ok"
    except ImpactDEMError as e:
        s = {"status": f"stopped: {str(e).split(';')[0]}", "elements": K}
    return s


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--levels", type=int, nargs="+", default=[6, 8, 12, 16, 24])
    p.add_argument("--fe", type=int, default=16, help="FE reference: n_radial (n_axial = 10x)")
    p.add_argument("--fe-levels", type=int, nargs="*", default=[4, 6, 8, 12],
                   help="coarser FE runs, for the FE's own speed against error")
    p.add_argument("--laws", nargs="+", default=list(FORMULATIONS))
    p.add_argument("--out", default="docs/figures")
    args = p.parse_args(argv)
    t = time.perf_counter()
    fe = run_taylor_fe(FEConfig(n_radial=args.fe, n_axial=10 * args.fe))
    fe_wall = time.perf_counter() - t
    print(f"FE reference {args.fe}x{10 * args.fe}: L_f {fe.length_m * 1e3:.3f} mm, R_max "
          f"{fe.max_radius_m * 1e3:.3f} mm, {fe.n_steps} steps, {fe_wall:.1f} s\n", flush=True)
    rows = []
    print("| formulation | K | elements | steps | wall (s) | L_f (mm) | R_max c+R (mm) | "
          "R_max surf (mm) | err L_f | err R_max surf | energy balance |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for law in args.laws:
        for K in args.levels:
            s = run_dem(law, K)
            if s["status"] != "ok":
                print(f"| {law} | {K} | | | | {s['status']} | | | | | |", flush=True)
                break
            eL = s["length_m"] / fe.length_m - 1
            eR = s["max_radius_surface_m"] / fe.max_radius_m - 1
            rows.append((law, K, s["wall_total_s"], abs(eL), abs(eR)))
            print(f"| {law} | {K} | {s['elements']} | {s['steps']} | {s['wall_total_s']:.1f} | "
                  f"{s['length_m'] * 1e3:.3f} | {s['max_radius_m'] * 1e3:.3f} | "
                  f"{s['max_radius_surface_m'] * 1e3:.3f} | {100 * eL:+.2f} % | {100 * eR:+.2f} % "
                  f"| {100 * s['energy_balance_error']:.3f} % |", flush=True)
    for n in args.fe_levels:
        t = time.perf_counter()
        r = run_taylor_fe(FEConfig(n_radial=n, n_axial=10 * n))
        wall = time.perf_counter() - t
        eL, eR = r.length_m / fe.length_m - 1, r.max_radius_m / fe.max_radius_m - 1
        rows.append(("reference FE (Q4)", n, wall, abs(eL), abs(eR)))
        print(f"| reference FE | {n}x{10 * n} | {n * 10 * n} quads | {r.n_steps} | {wall:.1f} | "
              f"{r.length_m * 1e3:.3f} | | {r.max_radius_m * 1e3:.3f} | {100 * eL:+.2f} % | "
              f"{100 * eR:+.2f} % | |", flush=True)
    _figure(rows, Path(args.out), fe_wall)


def _figure(rows, out: Path, fe_wall: float):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 4))
    for law in sorted({r[0] for r in rows}):
        rr = [r for r in rows if r[0] == law]
        ax.loglog([r[2] for r in rr], [100 * max(r[3], r[4]) for r in rr], "o-", label=law)
        for r in rr:
            ax.annotate(f"{r[1]}", (r[2], 100 * max(r[3], r[4])), fontsize=7)
    ax.set_xlabel("wall time, one thread [s]")
    ax.set_ylabel("max(|err L_f|, |err R_max|) vs fine FE [%]")
    ax.set_title(f"Taylor bar: speed against error (labels: K, or FE n_radial)\n"
                 f"error against the FE {fe_wall:.0f} s reference run")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "taylor_speed_vs_error.png", dpi=120)
    print(f"\nwrote {out / 'taylor_speed_vs_error.png'}")


if __name__ == "__main__":
    main()
