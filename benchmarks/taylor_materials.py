"""Taylor bar beyond copper: DEM convergence against a Richardson-extrapolated reference FE
(docs/validation.md §12).

    python benchmarks/taylor_materials.py [--cases steel-342 ...] [--levels 8 12 16 24]
        [--fe-levels 8 12 16 24] [--wall deformed reference] [--json out.json]

For each case: the reference FE at the FE levels (body length, max radius), Richardson values of
L_f and R_max with their estimated error (impactdem.reference.richardson), then the DEM at each K
with each wall end offset, and its errors against the extrapolated values: L_f (engine), R_max
surf (engine: hoop-stretch edge), R_max F (edge carried by F), R_max c+R. The observed order of
each DEM error is the least-squares slope of log|err| against log h over the levels.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
from taylor_cases import CASES, run_dem, run_fe

from impactdem.reference.richardson import richardson

R0 = 3.2e-3


def slope(h, err) -> float:
    """Least-squares order p of |err| ~ h^p (nan when an error changes sign or is 0)."""
    e = np.abs(np.asarray(err))
    if e.size < 2 or np.any(e == 0) or len({math.copysign(1, x) for x in err}) > 1:
        return math.nan
    return float(np.polyfit(np.log(h), np.log(e), 1)[0])


def fe_reference(case: str, levels) -> dict:
    rows = [run_fe(case, n) for n in levels]
    h = [R0 / n for n in levels]
    ref = {"rows": rows, "levels": list(levels)}
    for key in ("length_m", "max_radius_m", "radius_at_0p5mm_m"):
        f = [r[key] for r in rows]
        try:
            ex = richardson(h, f)
            ref[key] = {"value": ex.value, "order": ex.order, "error": ex.error}
        except ValueError as e:  # not in the asymptotic range: the finest value, and the
            # spread of the three finest levels as its uncertainty
            ref[key] = {"value": f[-1], "order": math.nan, "error": float(np.ptp(f[-3:])),
                        "note": str(e)}
    return ref


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cases", nargs="+", default=list(CASES))
    p.add_argument("--levels", type=int, nargs="+", default=[8, 12, 16, 24])
    p.add_argument("--fe-levels", type=int, nargs="+", default=[8, 12, 16, 24])
    p.add_argument("--wall", nargs="+", default=["deformed", "reference"])
    p.add_argument("--reference-levels", type=int, nargs="+", default=[8, 12, 16],
                   help="K levels for the rigid (reference) wall offset, the earlier default")
    p.add_argument("--json", default=None, help="write every number to this file")
    args = p.parse_args(argv)
    out = {}
    for case in args.cases:
        ref = fe_reference(case, args.fe_levels)
        L, R = ref["length_m"], ref["max_radius_m"]
        print(f"\n### {case}\nFE: " + ", ".join(
            f"{n}x{10 * n}: L_f {r['length_m'] * 1e3:.4f} R_max {r['max_radius_m'] * 1e3:.4f} "
            f"(gap {r['gap_m'] * 1e3:.3f}, {r['wall_s']:.1f} s)"
            for n, r in zip(args.fe_levels, ref["rows"], strict=True)))
        for k in ("length_m", "max_radius_m", "radius_at_0p5mm_m"):
            if "note" in ref[k]:
                print(f"Richardson {k}: {ref[k]['note']}; the finest value is used")
        print(f"Richardson: L_f {L['value'] * 1e3:.4f} ± {L['error'] * 1e3:.4f} mm "
              f"(order {L['order']:.2f}), R_max {R['value'] * 1e3:.4f} ± "
              f"{R['error'] * 1e3:.4f} mm (order {R['order']:.2f}), R(0.5 mm) "
              f"{ref['radius_at_0p5mm_m']['value'] * 1e3:.4f} ± "
              f"{ref['radius_at_0p5mm_m']['error'] * 1e3:.4f} mm", flush=True)
        print("| wall offset | K | wall (s) | L_f (mm) | R surf | R F | R c+R | err L_f | "
              "err R surf | err R F | err R c+R | err L_f (F) | err R(0.5 mm) |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        dem = []
        for wall in args.wall:
            for K in (args.levels if wall == "deformed" else args.reference_levels):
                s = run_dem(case, K, wall)
                e = {k: s[k] / ref_v - 1 for k, ref_v in (
                    ("length_m", L["value"]), ("max_radius_surface_m", R["value"]),
                    ("max_radius_f_m", R["value"]), ("max_radius_m", R["value"]),
                    ("length_f_m", L["value"]),
                    ("radius_at_0p5mm_m", ref["radius_at_0p5mm_m"]["value"]))}
                dem.append({"wall": wall, "K": K, **s, "err": e})
                print(f"| {wall} | {K} | {s['wall_s']:.1f} | {s['length_m'] * 1e3:.4f} | "
                      f"{s['max_radius_surface_m'] * 1e3:.4f} | {s['max_radius_f_m'] * 1e3:.4f} | "
                      f"{s['max_radius_m'] * 1e3:.4f} | {100 * e['length_m']:+.2f} % | "
                      f"{100 * e['max_radius_surface_m']:+.2f} % | "
                      f"{100 * e['max_radius_f_m']:+.2f} % | {100 * e['max_radius_m']:+.2f} % | "
                      f"{100 * e['length_f_m']:+.2f} % | {100 * e['radius_at_0p5mm_m']:+.2f} % |",
                      flush=True)
            rows = [d for d in dem if d["wall"] == wall]
            h = [R0 / d["K"] for d in rows]
            orders = {k: slope(h, [d["err"][k] for d in rows]) for k in rows[0]["err"]}
            print(f"| {wall} | order | | | | | | " + " | ".join(
                f"{orders[k]:.2f}" for k in ("length_m", "max_radius_surface_m",
                                             "max_radius_f_m", "max_radius_m", "length_f_m",
                                             "radius_at_0p5mm_m")) + " |")
        out[case] = {"fe": ref, "dem": dem}
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
