"""Weakest-link size effect of the 3D bar with Weibull link strengths (docs/validation.md
§13.13).

    NUMBA_NUM_THREADS=1 python benchmarks/tension_3d_weibull.py [--m 10] [--seeds 8]

paper-3d box bars of side 1, 2 and 4 mm at the same grid step h = 0.5 mm (volumes 1 : 8 : 64),
link strengths sigma_l = sigma_t (V0/V_l)^(1/m) (-ln U)^(1/m) with V0 the bulk link volume
(= the cell volume, fixed across sizes). Under the uniform uniaxial stress sigma of the bar the
links that can break are the four families at 45 degrees to the load (the principal rule; the two
families normal to it never qualify), so the bar survives sigma with probability
exp(-S (sigma/sigma_t)^m), S = sum over those links of V_l / V0, and the first break comes at
the mean nominal stress sigma_t Gamma(1 + 1/m) S^(-1/m) (the weakest-link law: proportional to
V^(-1/m) for similar bars). Printed: per size, the mean and standard error over the seeds of
the nominal stress at the first break, the prediction, their ratio, and CPU seconds.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from impactdem.analysis import tension3d

H = 0.5e-3  # m: grid step of every bar


def weakest_link_mean(sim, m: float, v0: float) -> float:
    """sigma_t Gamma(1 + 1/m) S^(-1/m) [Pa] for the bar of ``sim`` (see the module doc)."""
    from impactdem.models.failure.max_stress import link_area

    lat = sim.lattice
    X, links = lat.positions, lat.links
    d = X[links[:, 1]] - X[links[:, 0]]
    eligible = np.abs(d[:, 2]) > 0.0  # the four 45-degree families
    vol = link_area(lat) * 2.0 * lat.section_radius
    S = float(vol[eligible].sum()) / v0
    return tension3d.SIGMA_T * math.gamma(1.0 + 1.0 / m) * S ** (-1.0 / m)


def study(width: float, m: float, seeds: int, transits: float = 40.0) -> dict:
    K = int(round(width / H))
    v0 = 2.0 * H ** 3  # the bulk link volume A_l 2R = V_cell
    t0 = time.process_time()
    peaks = []
    predicted = None
    for seed in range(seeds):
        data = tension3d.bar("paper-3d", across=K, width=width, transits=transits,
                             weibull_modulus=m, reference_volume=v0, seed=seed)
        r = tension3d.first_break(data)
        peaks.append(r["peak"])
        if predicted is None:
            predicted = weakest_link_mean(r["sim"], m, v0)
    peaks = np.asarray(peaks)
    return {"width": width, "K": K, "mean": float(peaks.mean()),
            "sem": float(peaks.std(ddof=1) / math.sqrt(seeds)), "predicted": predicted,
            "cpu": time.process_time() - t0, "peaks": peaks}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--m", type=float, default=10.0)
    p.add_argument("--seeds", type=int, default=8)
    p.add_argument("--widths", type=float, nargs="+", default=[1e-3, 2e-3, 4e-3])
    args = p.parse_args()
    print(f"m = {args.m:g}, {args.seeds} seeds, h = {H * 1e3:g} mm")
    print("| side [mm] | K | mean first-break nominal / sigma_t (+- s.e.) | weakest-link "
          "prediction / sigma_t | ratio | CPU s |")
    print("|---|---|---|---|---|---|")
    for w in args.widths:
        r = study(w, args.m, args.seeds)
        s = tension3d.SIGMA_T
        print(f"| {w * 1e3:g} | {r['K']} | {r['mean'] / s:.4f} +- {r['sem'] / s:.4f} | "
              f"{r['predicted'] / s:.4f} | {r['mean'] / r['predicted']:.4f} | {r['cpu']:.0f} |",
              flush=True)


if __name__ == "__main__":
    main()
