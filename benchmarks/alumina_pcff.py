"""Alumina post-compressive-failure fragmentation study (issue 8): every table of
docs/validation.md §11.

    NUMBA_NUM_THREADS=1 python benchmarks/alumina_pcff.py [--tables all|speed,size,...]
        [--seeds 5] [--out /tmp/alumina_pcff] [--write-examples] [--figures]

Runs are cached by name in ``--out`` (a finished run file is reused; delete it to rerun). Each
table row is the mean +- standard deviation over ``--seeds`` seeds of the link strengths
(Weibull modulus 10). Scenes: ``impactdem.analysis.pcff_scene``; observables:
``impactdem.analysis.pcff``. ``--write-examples`` writes examples/alumina_pcff*.toml from the
same builder; ``--figures`` writes the fragmentation figure of seed 0 of each table row with
``impactdem plot``'s function (PNG next to the run file).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

from impactdem.analysis import pcff
from impactdem.analysis.pcff_scene import ALUMINA, PCFFConfig, pcff_scene, run_to_file

R0 = 0.18e-3  # m, default element radius

#: table name -> (row label, PCFFConfig keyword overrides)
TABLES = {
    "speed": [("v = 1 m/s", {}), ("v = 1/3 m/s", {"speed": 1.0 / 3.0})],
    "size": [("D = 5 mm", {}), ("D = 10 mm", {"diameter": 10e-3})],
    "size3": [("D = 2.5 mm", {"diameter": 2.5e-3}), ("D = 5 mm", {}),
              ("D = 10 mm", {"diameter": 10e-3})],
    "resolution": [("R = 180 um", {}), ("R = 120 um", {"section_radius": 0.12e-3}),
                   ("R = 80 um", {"section_radius": 0.08e-3}),
                   ("R = 55 um", {"section_radius": 0.055e-3})],
    "space": [("plane strain", {}), ("axisymmetric", {"space": "axisymmetric"})],
    "friction": [("mu = 0.3", {}), ("mu = 0", {"friction": 0.0})],
    "load_axis": [("plane strain, load along x", {}),
                  ("plane strain, load along y", {"load_axis": "y"})],
    # smeared hoop cracking (meridian cracks) needs the stress-based law; it runs since rings
    # have self-contact at the axis (models/contact/coulomb.py)
    "axisym_law": [("axisymmetric, elastic links", {"space": "axisymmetric"}),
                   ("axisymmetric, mls-stress", {"space": "axisymmetric",
                                                 "link_law": "mls-stress"})],
    "axisym_resolution": [("mls-stress, R = 180 um", {"space": "axisymmetric",
                                                      "link_law": "mls-stress"}),
                          ("mls-stress, R = 120 um", {"space": "axisymmetric",
                                                      "link_law": "mls-stress",
                                                      "section_radius": 0.12e-3}),
                          ("mls-stress, R = 80 um", {"space": "axisymmetric",
                                                     "link_law": "mls-stress",
                                                     "section_radius": 0.08e-3})],
    # the quasi-static route (docs/validation.md §11.2.1): hold and relax after isolated breaks
    "quasi_static": [("none, v = 1 m/s", {"quasi_static": "none"}),
                     ("relax, v = 1 m/s", {"quasi_static": "relax"}),
                     ("relax, v = 1/3 m/s", {"quasi_static": "relax", "speed": 1.0 / 3.0}),
                     ("none, v = 1/3 m/s", {"quasi_static": "none", "speed": 1.0 / 3.0})],
    "quasi_static_r120": [("none, R = 120 um", {"section_radius": 0.12e-3,
                                                "quasi_static": "none"}),
                          ("relax, R = 120 um", {"section_radius": 0.12e-3,
                                                 "quasi_static": "relax"})],
    "crushing": [("σ_t = σ_c, m = 0, v = 1 m/s", {"tensile_strength": 2.5e9,
                                                  "weibull_modulus": 0.0}),
                 ("σ_t = σ_c, m = 0, v = 1/3 m/s", {"tensile_strength": 2.5e9,
                                                    "weibull_modulus": 0.0,
                                                    "speed": 1.0 / 3.0})],
}
#: tables whose rows share the lattice and the link strengths seed by seed (paired comparison)
PAIRED = {"speed", "friction", "axisym_law", "quasi_static", "quasi_static_r120"}
#: rows compared (paired by seed or by the means), by index in the table; default the first two
COMPARED = {"quasi_static": [(0, 1), (1, 2), (0, 3)]}
#: tables that print the quasi-static route's own columns
RELAX_TABLES = {"quasi_static", "quasi_static_r120"}
#: tables without strength scatter: every seed gives the same run, so one is run
DETERMINISTIC = {"crushing"}

EXAMPLES = {
    "alumina_pcff": ({"space": "axisymmetric"}, "axisymmetric cylinder D = 5 mm, H = 10 mm"),
    "alumina_pcff_d10": ({"space": "axisymmetric", "diameter": 10e-3},
                         "axisymmetric cylinder D = 10 mm, H = 20 mm (size effect)"),
    "alumina_pcff_plane_strain": ({}, "plane-strain twin: the 5 x 10 mm axial section, loaded "
                                  "along x"),
    "alumina_pcff_plane_strain_d10": ({"diameter": 10e-3}, "plane-strain twin, 10 x 20 mm"),
}


def run_file(out: Path, cfg: PCFFConfig) -> Path:
    tag = (f"{cfg.space}_D{cfg.diameter * 1e3:g}_R{cfg.section_radius * 1e6:.0f}"
           f"_v{cfg.speed:.3g}_mu{cfg.friction:g}_{cfg.load_axis}_s{cfg.seed}")
    if cfg.link_law != "elastic":
        tag += f"_{cfg.link_law}"
    if cfg.quasi_static != "none":
        tag += f"_{cfg.quasi_static}"
    if cfg.tensile_strength != PCFFConfig().tensile_strength or cfg.weibull_modulus != 10.0:
        tag += f"_st{cfg.tensile_strength / 1e6:.0f}_m{cfg.weibull_modulus:g}"
    return out / f"{tag}.nc"


def ensure_run(out: Path, cfg: PCFFConfig) -> tuple[Path, float]:
    path = run_file(out, cfg)
    if path.exists():
        with xr.open_dataset(path) as ds:
            if ds.attrs.get("status") == "complete":
                return path, float(ds.attrs.get("summary_wall_time_s", float("nan")))
    t0 = time.perf_counter()
    run_to_file(pcff_scene(cfg), path)
    return path, time.perf_counter() - t0


def observables(path: Path, final_strain: float | None = None) -> dict:
    """The flat numbers of one run (SI, ratios as fractions); ``final_strain``: read the run
    only up to that nominal strain (``pcff.up_to_strain``)."""
    with xr.open_dataset(path) as ds:
        s = pcff.summary(ds if final_strain is None else pcff.up_to_strain(ds, final_strain))
        attr = {k[8:]: float(v) for k, v in ds.attrs.items()
                if k.startswith("summary_") and isinstance(v, int | float | np.number)}
        work = float(ds["energy_boundary_work"].values[-1])
    pk, b, e, seq = s["peak"], s["burst"], s["energy"], s["sequence"]
    f, g, th = s["fragments"], s["fragments_final"], s["theory"]
    inp = e["stored_at_start"] + e["work_since"]
    end = e["end"]
    return {
        "peak_over_sigma_c": pk["stress"] / s["sigma_c"], "peak_MPa": pk["stress"] / 1e6,
        "peak_strain": pk["strain"], "ke_over_u": pk["ke_over_elastic"],
        "ke_over_u_intact": pk["ke_over_elastic_intact"],
        "links_broken_at_peak": pk["links_broken_at_peak"],
        "first_break_us": seq["first_time"] * 1e6,
        "first_mode_tension": float(seq["first_mode"] == "tension"),
        "first_break_pos": seq["events"][0][2] if seq["events"] else float("nan"),
        "tension_before_peak": seq["before_peak"]["tension"],
        "compression_before_peak": seq["before_peak"]["compression"],
        "tension_total": seq["total"]["tension"],
        "compression_total": seq["total"]["compression"],
        "split_fraction": seq["splitting_tension"] / max(seq["total"]["tension"], 1),
        "drop_fraction": b["drop_fraction"], "duration_us": b["duration"] * 1e6,
        "duration_D_cL": b["duration_D_over_cL"], "rate": b["rate"],
        "E_peak_J": e["elastic_at_start"], "E_in_J": inp,
        "frac_fracture": end["fracture"] / inp, "frac_kinetic": end["kinetic"] / inp,
        "frac_friction": end["friction"] / inp, "frac_elastic": end["elastic"] / inp,
        "frac_contact": (end["contact_potential"] + end["boundary_potential"]) / inp,
        "burst_balance": e["balance_error"], "run_balance": s["run_balance_error"],
        "n_burst": f["count"], "largest_burst": f["largest_mass_fraction"],
        "n_final": g["count"], "mean_final_mm": g["mean_size"] * 1e3,
        "mass_mean_final_mm": g["mass_mean_size"] * 1e3,
        "largest_final": g["largest_mass_fraction"],
        "blocks_final": g["populations"]["blocks"]["count"],
        "medium_final": g["populations"]["medium"]["count"],
        "debris_final": g["populations"]["debris"]["count"],
        "debris_mass_final": g["populations"]["debris"]["mass_fraction"],
        "medium_mean_mm": g["populations"]["medium"]["mean_size"] * 1e3,
        "weibull_shape": g["fits"]["weibull_shape"], "power_exponent": g["fits"]["power_exponent"],
        "mass_error": g["mass_sum"] / g["body_mass"] - 1.0,
        "grady_mm": th.get("grady", float("nan")) * 1e3,
        "gc_mm": th.get("glenn_chudnovsky", float("nan")) * 1e3,
        "zmr_mm": th.get("zmr", float("nan")) * 1e3,
        "final_strain": s["final_strain"],
        "ke_over_u_events": pk["ke_over_elastic_at_events"],
        "ke_over_u_burst": pk["ke_over_elastic_before_burst"],
        "above_1e3_us": pk["time_above_1e-3_before_burst"] * 1e6,
        "events_to_burst": pk["events_to_burst"],
        "holds": attr.get("relax_holds", 0.0),
        "hold_us": attr.get("relax_hold_time_s", 0.0) * 1e6,
        "slow_us": attr.get("relax_slow_time_s", 0.0) * 1e6,
        "damping_over_work": attr.get("relax_damping_work_J", 0.0) / work,
    }


def pm(values, fmt="{:.3g}") -> str:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return "–"
    if v.size == 1:
        return fmt.format(v[0]) + " (1 seed)"
    return f"{fmt.format(v.mean())} ± {fmt.format(v.std(ddof=1))}"


COLUMNS = {
    "strength": [("peak / σ_c", "peak_over_sigma_c", "{:.3f}"),
                 ("peak [MPa]", "peak_MPa", "{:.0f}"),
                 ("max KE/U before 1st break", "ke_over_u_intact", "{:.2e}"),
                 ("max KE/U before peak", "ke_over_u", "{:.2e}"),
                 ("links broken at peak", "links_broken_at_peak", "{:.0f}"),
                 ("first break: tension", "first_mode_tension", "{:.2f}"),
                 ("first break x/H", "first_break_pos", "{:.2f}")],
    "burst": [("U released (first drop)", "drop_fraction", "{:.2f}"),
              ("duration t90−t10 [µs]", "duration_us", "{:.2f}"),
              ("in D/c_L", "duration_D_cL", "{:.2f}"), ("ε̇_eff [1/s]", "rate", "{:.3g}"),
              ("tension / compression breaks (end)", None, None),
              ("tension breaks at > 53° to the load", "split_fraction", "{:.2f}")],
    "energy": [("U at peak [J; plane strain per m]", "E_peak_J", "{:.3g}"),
               ("fracture", "frac_fracture", "{:.3f}"),
               ("kinetic", "frac_kinetic", "{:.3f}"), ("friction", "frac_friction", "{:.3f}"),
               ("residual elastic", "frac_elastic", "{:.3f}"),
               ("contact + wall", "frac_contact", "{:.3f}"),
               ("balance (burst)", "burst_balance", "{:.1e}"),
               ("balance (run)", "run_balance", "{:.1e}")],
    "fragments": [("fragments after 1st burst", "n_burst", "{:.1f}"),
                  ("largest after 1st burst", "largest_burst", "{:.3f}"),
                  ("fragments at end", "n_final", "{:.1f}"),
                  ("largest at end", "largest_final", "{:.3f}"),
                  ("blocks / medium / debris", None, None),
                  ("debris mass", "debris_mass_final", "{:.3f}"),
                  ("mean size [mm]", "mean_final_mm", "{:.3f}"),
                  ("mass-weighted size [mm]", "mass_mean_final_mm", "{:.2f}"),
                  ("medium mean [mm]", "medium_mean_mm", "{:.3f}"),
                  ("Weibull shape", "weibull_shape", "{:.2f}"),
                  ("power exponent (medium)", "power_exponent", "{:.2f}"),
                  ("mass sum − 1", "mass_error", "{:.1e}")],
    "theory": [("ε̇_eff [1/s]", "rate", "{:.3g}"), ("Grady [mm]", "grady_mm", "{:.2f}"),
               ("Glenn–Chudnovsky [mm]", "gc_mm", "{:.3f}"), ("ZMR [mm]", "zmr_mm", "{:.3f}"),
               ("DEM mean at end [mm]", "mean_final_mm", "{:.3f}")],
}


RELAX_COLUMNS = {
    "quasi-static route": [("peak / σ_c", "peak_over_sigma_c", "{:.3f}"),
                           ("max KE/U before peak", "ke_over_u", "{:.2e}"),
                           ("max KE/U before the burst", "ke_over_u_burst", "{:.2e}"),
                           ("time KE/U > 1e-3 before the burst [µs]", "above_1e3_us",
                            "{:.2f}"),
                           ("KE/U at the start of each event", "ke_over_u_events",
                            "{:.2e}"),
                           ("max KE/U before 1st break", "ke_over_u_intact", "{:.2e}"),
                           ("events (the burst the last)", "events_to_burst", "{:.1f}"),
                           ("links broken at peak", "links_broken_at_peak", "{:.1f}"),
                           ("first break: tension", "first_mode_tension", "{:.2f}"),
                           ("holds", "holds", "{:.1f}"), ("time held [µs]", "hold_us", "{:.2f}"),
                           ("time below full speed [µs]", "slow_us", "{:.2f}"),
                           ("damping work / boundary work", "damping_over_work", "{:.1e}"),
                           ("burst t90−t10 [µs]", "duration_us", "{:.2f}"),
                           ("fracture (burst)", "frac_fracture", "{:.3f}"),
                           ("fragments at end", "n_final", "{:.1f}"),
                           ("final strain", "final_strain", "{:.5f}"),
                           ("balance (run)", "run_balance", "{:.1e}"),
                           ("wall [s]", "wall_s", "{:.1f}")],
}


def cell(rows: list[dict], key, fmt) -> str:
    if key is None:
        return None
    return pm([r[key] for r in rows], fmt)


def table(name: str, results: dict[str, list[dict]]) -> str:
    lines = []
    groups = {**RELAX_COLUMNS, **COLUMNS} if name in RELAX_TABLES else COLUMNS
    for group, cols in groups.items():
        head = ["row"] + [c[0] for c in cols]
        lines.append(f"\n**{name}: {group}**\n")
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for label, rows in results.items():
            cells = []
            for title, key, fmt in cols:
                if title.startswith("tension / compression"):
                    cells.append(pm([r["tension_total"] for r in rows], "{:.0f}") + " / "
                                 + pm([r["compression_total"] for r in rows], "{:.0f}"))
                elif title.startswith("blocks / medium"):
                    cells.append(" / ".join(pm([r[k] for r in rows], "{:.1f}") for k in
                                            ("blocks_final", "medium_final", "debris_final")))
                else:
                    cells.append(cell(rows, key, fmt))
            lines.append("| " + " | ".join([label] + cells) + " |")
    return "\n".join(lines)


def args_of(kw: dict) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in kw.items())


def write_examples(root: Path) -> None:
    from impactdem.io.tomlwrite import dumps

    for name, (kw, what) in EXAMPLES.items():
        cfg = PCFFConfig(**kw)
        data = pcff_scene(cfg, name=name)
        head = (f"# Alumina post-compressive-failure fragmentation (issue 8): {what}.\n"
                f"# Written by benchmarks/alumina_pcff.py --write-examples from\n"
                f"# impactdem.analysis.pcff_scene.PCFFConfig({args_of(kw)}).\n"
                "# Assumed specimen: H = 2 D (the sources give no dimensions). Lower\n"
                "# platen: fixed rigid wall with friction; upper platen: the driven end row\n"
                "# (axial only).\n"
                "# Alumina: E 370 GPa, nu 0.22, rho 3900, sigma_t 300 MPa (Weibull m = 10),\n"
                "# sigma_c 2.5 GPa (physics.md §5.2). Results: docs/validation.md §11.\n")
        (root / "examples" / f"{name}.toml").write_text(head + dumps(data))
        print("wrote", root / "examples" / f"{name}.toml")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tables", default="all", help="comma list of " + ", ".join(TABLES))
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--out", default="/tmp/alumina_pcff")
    ap.add_argument("--json", default="", help="also write every run's numbers here")
    ap.add_argument("--write-examples", action="store_true")
    ap.add_argument("--figures", action="store_true")
    args = ap.parse_args(argv)
    root = Path(__file__).resolve().parents[1]
    if args.write_examples:
        write_examples(root)
        return 0
    out = Path(args.out)
    names = list(TABLES) if args.tables == "all" else args.tables.split(",")
    everything = {}
    for name in names:
        results = {}
        for label, kw in TABLES[name]:
            rows = []
            for seed in range(1 if name in DETERMINISTIC else args.seeds):
                cfg = PCFFConfig(seed=seed, **kw)
                path, wall = ensure_run(out, cfg)
                # the relax route's runs have extra time for the holds: all rows of its tables
                # are read at the platen travel of the plain route's end
                r = observables(path, cfg.end_strain * cfg.compressive_strength
                                / ALUMINA["youngs_modulus"] if name in RELAX_TABLES else None)
                r["wall_s"] = wall
                rows.append(r)
                print(f"  {name} / {label} / seed {seed}: {path.name} ({wall:.1f} s)",
                      file=sys.stderr, flush=True)
                if args.figures and seed == 0:
                    from impactdem.plot import plot_run

                    plot_run(path, path.with_suffix(".png"))
            results[label] = rows
        everything[name] = results
        print(table(name, results), flush=True)
        labels = list(results)
        for i, j in COMPARED.get(name, [(0, 1)]):
            if j >= len(labels) or not len(results[labels[i]]) == len(results[labels[j]]) > 1:
                continue
            a, b = results[labels[i]], results[labels[j]]
            for key in ("peak_over_sigma_c", "n_final", "mean_final_mm"):
                if name in PAIRED:  # same lattice and strengths in both rows
                    q = [y[key] / x[key] for x, y in zip(a, b, strict=True)]
                    print(f"\npaired by seed, {labels[j]} / {labels[i]}, {key}: "
                          f"{pm(q, '{:.3f}')}")
                else:  # different lattices: difference of the means and its standard error
                    x = np.array([r[key] for r in a])
                    y = np.array([r[key] for r in b])
                    se = math.sqrt(x.var(ddof=1) / x.size + y.var(ddof=1) / y.size)
                    print(f"\n{labels[j]} / {labels[i]}, {key}: {y.mean() / x.mean():.3f} "
                          f"± {se / x.mean():.3f} (difference of the means ± standard error)")
        walls = {label: np.mean([r["wall_s"] for r in rows]) for label, rows in results.items()}
        print("\nwall time per run [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in walls.items()))
    if args.json:
        Path(args.json).write_text(json.dumps(everything, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
