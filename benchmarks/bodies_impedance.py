"""Bodies with their own material, formulation and resolution: the impedance-mismatch plates
(impactdem.analysis.impedance) against 1D wave superposition; docs/validation.md §9.10.

    python benchmarks/bodies_impedance.py [--across 6 12]
"""

from __future__ import annotations

import argparse

from impactdem.analysis.impedance import (
    body_momenta,
    kinetic_fraction,
    mismatch_plates,
    run_with_contact_times,
    superposition,
    wave_speed,
)
from impactdem.analysis.scenes import make

SPEED = 10.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--across", type=int, nargs="+", default=[6, 12])
    args = ap.parse_args()
    contact_1d = 2 * 3e-3 / wave_speed(200e9, 8000.0)
    print(f"1D contact time 2h/c = {contact_1d * 1e6:.2f} us; contact seen between frames of "
          "0.1 us")
    print("| law | across | Z_t/Z_f | target R | elements | target v [m/s] (1D) | flyer v [m/s] "
          "(1D) | KE / KE0 | contact [us] | momentum drift | balance |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for law in ("elastic", "mls-stress"):
        for across in args.across:
            for refine, Z in ((1, 1.0), (1, 4.0), (2, 1.0), (2, 4.0)):
                sim = make(mismatch_plates(law, Z, refine, speed=SPEED, across=across))
                p0 = body_momenta(sim)["momentum"]
                summary, t0, t1 = run_with_contact_times(sim)
                after = body_momenta(sim)
                ratio = after["target_mass"] / after["flyer_mass"]
                th = superposition(ratio, SPEED)
                et = after["target_velocity"] / th["target_velocity"] - 1.0
                print(f"| {law} | {across} | {ratio:.2f} | R/{refine} | {sim.lattice.n_elements}"
                      f" | {after['target_velocity']:.3f} ({th['target_velocity']:.3f}, "
                      f"{100 * et:+.1f} %) | {after['flyer_velocity']:.3f} "
                      f"({th['flyer_velocity']:.3f}) | {kinetic_fraction(sim, SPEED):.3f} | "
                      f"{(t1 - t0) * 1e6:.1f} | "
                      f"{abs(after['momentum'] - p0) / abs(p0):.1e} | "
                      f"{100 * summary['energy_balance_error']:+.3f} % |", flush=True)


if __name__ == "__main__":
    main()
