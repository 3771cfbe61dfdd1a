"""The alumina PCFF cylinder in 3D, coarse (issue 13; docs/validation.md §13.15).

    NUMBA_NUM_THREADS=1 python benchmarks/alumina_pcff_3d.py [--seeds 5] [--radius 3e-4]
        [--out /tmp/alumina_pcff_3d] [--json FILE] [--write-example]

A whole cylinder-3d (D 5 mm, H 10 mm, FCC, paper-3d links, max-stress, coulomb mu 0.3; scene:
impactdem.analysis.pcff3d) is run for each seed of the link strengths; runs are cached by name
in ``--out`` (a finished run file is reused; delete it to rerun). Prints the mean +- sd over the
seeds beside the axisymmetric numbers of validation §11.12 (quoted, not re-run).
``--write-example`` writes examples/alumina_pcff_3d.toml from the same builder.
``--surface-check`` prints the failure criterion's virial stress of the bulk and the surface
cells under a uniform affine uniaxial compression (eps_zz = -1e-3, lateral +nu eps) of the
lattice at ``--radius``, no run.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

from impactdem.analysis import pcff3d
from impactdem.analysis.pcff_scene import run_to_file

#: validation §11.12, axisymmetric D 5 mm, R 180 um, 5 seeds (quoted, not re-run)
AXISYMMETRIC = {
    "elastic links": {"peak / sigma_c": "0.938 +- 0.006", "KE/U before the peak":
                      "2.3e-3 +- 0.2e-3", "first break": "tension, at the platen",
                      "U released": "0.24 +- 0.02", "burst t90-t10 [D/c_L]": "7.8 +- 0.5",
                      "fragments at end":
                      "42 +- 2 (one block 82 %)", "mean size [mm]": "1.28 +- 0.01",
                      "fracture / kinetic / friction [J]": "-0.025 / 0.001 / 0.006",
                      "balance (run)": "-4.0e-5"},
    "mls-stress": {"peak / sigma_c": "0.927", "KE/U before the peak": "3.8e-4",
                   "first break": "crushing, x/H 0.08", "U released": "1.00",
                   "burst t90-t10 [D/c_L]": "5.9 +- 0.3", "fragments at end": "225 +- 4",
                   "mean size [mm]": "1.124 +- 0.004",
                   "fracture / kinetic / friction [J]": "0.078 / 0.255 / 0.587",
                   "balance (run)": "-0.96 % +- 0.22 %"},
}


def run_file(out: Path, cfg: pcff3d.PCFF3DConfig) -> Path:
    tail = "" if cfg.end_strain == pcff3d.PCFF3DConfig().end_strain else f"_e{cfg.end_strain:g}"
    tail += "" if cfg.link_law == "paper-3d" else f"_{cfg.link_law}"
    return out / f"pcff3d_R{cfg.section_radius * 1e6:.0f}{tail}_s{cfg.seed}.nc"


def run(cfg: pcff3d.PCFF3DConfig, out: Path) -> tuple[dict, float]:
    """Summary of the run of ``cfg`` (cached) and its wall time [s] (0 if cached)."""
    path = run_file(out, cfg)
    wall = 0.0
    if not path.exists():
        t0 = time.perf_counter()
        run_to_file(pcff3d.pcff3d_scene(cfg), path.with_suffix(".part.nc"))
        path.with_suffix(".part.nc").rename(path)
        wall = time.perf_counter() - t0
    with xr.open_dataset(path) as ds:
        ds.load()
    return pcff3d.summary(ds), wall


def pm(values, fmt="{:.3g}") -> str:
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return fmt.format(v[0])
    return f"{fmt.format(v.mean())} ± {fmt.format(v.std(ddof=1))}"


def table(sums: list[dict]) -> dict:
    """Rows of the 3D column (mean +- sd over the seeds)."""
    sc = sums[0]["sigma_c"]
    pk = [s["peak"]["stress"] / sc for s in sums]
    ke = [s["peak"]["ke_over_elastic"] for s in sums]
    drop = [s["burst"]["drop_fraction"] for s in sums]
    dur = [s["burst"]["duration_D_over_cL"] for s in sums]
    fr = [s["fragments_final"] for s in sums]
    en = [s["energy"] for s in sums]
    firsts = [s["sequence"]["events"][0] if s["sequence"]["events"] else None for s in sums]
    first = "; ".join(f"{e[1]} z/H {e[2]:.2f} |cos| {e[3]:.2f}" for e in firsts if e)
    return {
        "peak / sigma_c": pm(pk),
        "KE/U before the peak": pm(ke),
        "KE/U before the first break": pm([s["peak"]["ke_over_elastic_intact"] for s in sums]),
        "first break time / peak time": pm([s["sequence"]["events"][0][0] / s["peak"]["time"]
                                            for s in sums if s["sequence"]["events"]]),
        "first break": first,
        "first 20 breaks touching a surface cell (< 12 links)": pm(
            [s["sequence"]["first20_at_surface"] for s in sums]),
        "breaks before the peak (tension / compression)": "; ".join(
            f"{s['sequence']['before_peak']['tension']}/"
            f"{s['sequence']['before_peak']['compression']}" for s in sums),
        "tension breaks at > 53 deg to the load / all tension": pm(
            [s["sequence"]["splitting_tension"] / max(s["sequence"]["total"]["tension"], 1)
             for s in sums]),
        "U released": pm(drop),
        "burst t90-t10 [D/c_L]": pm(dur),
        "final nominal strain / (sigma_c/E)": pm([s["final_strain"] * 370e9 / sc
                                                   for s in sums]),
        "final nominal stress / sigma_c": pm([s["final_stress"] / sc for s in sums]),
        "fragments at end": pm([f["count"] for f in fr], "{:.1f}")
        + f" (largest {pm([f['largest_mass_fraction'] for f in fr], '{:.2f}')} of the mass)",
        "fragments > 2 elements": pm([f["non_debris_count"] for f in fr], "{:.1f}"),
        "mean size [mm]": pm([f["mean_size"] * 1e3 for f in fr]),
        "fracture / kinetic / friction [J]": " / ".join(
            pm([e["end"][k] for e in en]) for k in ("fracture", "kinetic", "friction")),
        "balance (burst interval)": pm([e["balance_error"] for e in en]),
        "balance (run)": pm([s["run_balance_error"] for s in sums]),
        "fragment mass sum / specimen mass - 1": pm(
            [f["mass_sum"] / f["body_mass"] - 1.0 for f in fr]),
    }


def surface_check(radius: float, eps: float = 1e-3) -> None:
    """Virial stress (the max-stress criterion's, models/failure) of the bulk cells (12 links)
    and the surface cells (fewer) under the affine field eps_zz = -eps, eps_xx = eps_yy =
    nu eps about the axis: a uniform state, so every cell should read the same stress."""
    from impactdem.analysis import scenes

    cfg = pcff3d.PCFF3DConfig(section_radius=radius, tensile_strength=1e13,
                              compressive_strength=1e14, weibull_modulus=0.0)
    data = pcff3d.pcff3d_scene(cfg)
    data["boundary"] = []
    del data["contact"]
    sim = scenes.make(data)
    a = sim.arrays
    X, nu, E = a["X"], cfg_nu(), 370e9
    a["x"][:] = X
    a["x"][:, 2] = X[:, 2] * (1.0 - eps)
    a["x"][:, :2] = X[:, :2] * (1.0 + nu * eps)  # the axis is x = y = 0
    sim.compute_forces()
    sim.module.failure(0.0, 0.0, *sim.args())  # fills the criterion's stress; nothing breaks
    sig = a["failure.sigma"]
    mats = sig[:, [0, 3, 5, 3, 1, 4, 5, 4, 2]].reshape(-1, 3, 3)
    top = np.linalg.eigvalsh(mats)[:, 2] / (E * eps)
    star = np.bincount(a["links"].ravel(), minlength=X.shape[0])
    print(f"affine uniaxial compression eps {eps:g}, R {radius * 1e6:.0f} um "
          "(stresses / (E eps)):")
    for name, sel in (("bulk, 12 links", star == 12), ("surface, < 12 links", star < 12)):
        zz = sig[sel, 2] / (E * eps)
        print(f"  {name}: {int(sel.sum())} cells, sigma_zz mean {zz.mean():.3f} "
              f"(range {zz.min():.3f} .. {zz.max():.3f}), largest principal max "
              f"{top[sel].max():+.3f}, cells with a tensile principal stress "
              f"{int(np.sum(top[sel] > 0))}")


def cfg_nu() -> float:
    from impactdem.analysis.pcff_scene import ALUMINA

    return ALUMINA["poisson_ratio"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--radius", type=float, default=3e-4, help="element radius R [m]")
    ap.add_argument("--end-strain", type=float, default=pcff3d.PCFF3DConfig().end_strain,
                    help="run to this multiple of the nominal strain sigma_c / E")
    ap.add_argument("--link-law", default="paper-3d", choices=("paper-3d", "mls-stress-3d"))
    ap.add_argument("--out", type=Path, default=Path("/tmp/alumina_pcff_3d"))
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--write-example", action="store_true")
    ap.add_argument("--surface-check", action="store_true")
    args = ap.parse_args(argv)
    if args.surface_check:
        surface_check(args.radius)
        return 0
    if args.write_example:
        from impactdem.io.tomlwrite import dumps

        cfg = pcff3d.PCFF3DConfig()
        head = ("# Alumina PCFF cylinder in 3D, coarse (issue 13; docs/validation.md §13.15).\n"
                "# Written by benchmarks/alumina_pcff_3d.py --write-example from\n"
                "# impactdem.analysis.pcff3d.PCFF3DConfig(). Whole cylinder (fragments cross\n"
                "# symmetry planes), R = 300 um; fixed rigid wall below (mu 0.3), top face\n"
                "# driven at 1 m/s after a ramp of 8 axial transits.\n")
        Path("examples/alumina_pcff_3d.toml").write_text(head + dumps(pcff3d.pcff3d_scene(cfg)))
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    sums = []
    for seed in range(args.seeds):
        cfg = pcff3d.PCFF3DConfig(section_radius=args.radius, seed=seed,
                                  end_strain=args.end_strain, link_law=args.link_law)
        s, wall = run(cfg, args.out)
        sums.append(s)
        print(f"seed {seed}: peak {s['peak']['stress'] / 1e9:.3f} GPa, fragments "
              f"{s['fragments_final']['count']}, wall {wall:.0f} s", flush=True)
    rows = table(sums)
    print(f"\n| row | 3D whole cylinder, {args.link_law}, R {args.radius * 1e6:.0f} um, to "
          f"{args.end_strain:g} sigma_c/E ({args.seeds} seeds) | "
          "axisymmetric, elastic links (§11.12) | axisymmetric, mls-stress (§11.12) |")
    print("|---|---|---|---|")
    for k, v in rows.items():
        print(f"| {k} | {v} | {AXISYMMETRIC['elastic links'].get(k, '')} | "
              f"{AXISYMMETRIC['mls-stress'].get(k, '')} |")
    print("\nN(>s) of seed 0 at the end (s [mm]: N):")
    sizes = np.sort(sums[0]["fragments_final"]["sizes"])[::-1]
    edges = np.unique(np.round(sizes * 1e6))[::-1][:12]  # distinct sizes [um], largest first
    print(", ".join(f"{e / 1e3:.3f}: {int(np.sum(sizes * 1e6 >= e - 0.5))}" for e in edges))
    print("\nfirst breaks of seed 0 (t [us], mode, z/H, |cos| to z):")
    for e in sums[0]["sequence"]["events"]:
        print(f"  {e[0] * 1e6:.3f} {e[1]} {e[2]:.3f} {e[3]:.2f}")
    e = sums[0]["energy"]
    print(f"\nenergy partition of seed 0 from the elastic maximum to 5 D/c_L after t90 [J]: "
          f"stored {e['stored_at_start']:.4g}, work since {e['work_since']:.4g}; "
          + ", ".join(f"{k} {v:.4g}" for k, v in e["end"].items())
          + f"; balance {e['balance_error']:.2e}")
    if args.json:
        def plain(o):
            if isinstance(o, dict):
                return {k: plain(v) for k, v in o.items()}
            if isinstance(o, list | tuple):
                return [plain(v) for v in o]
            if isinstance(o, np.ndarray):
                return o.tolist()
            if isinstance(o, np.generic):
                return o.item()
            return o
        args.json.write_text(json.dumps([plain(s) for s in sums], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
