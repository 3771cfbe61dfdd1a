"""First-break stress of uniaxial tension and compression with held and affine grips (issue 7,
checks 1 and 2; docs/validation.md §9.1).

The bars of tests/test_failure.py (tension) and tests/test_verification_compression.py
(compression): 2 x 8 mm, E 200 GPa, nu 0.2, strength 100 MPa, loaded over 80 axial wave transits
to twice the failure strain. ``held``: the bottom face fixed and the top face driven axially
(`fixed` + `velocity`: both zig-zag rows of a face move together); ``affine``: both faces on an
`affine-grip` at the same nominal strain rate (every face element moves as the uniform strain
field would). Printed per law, space and resolution K: the nominal stress at the first break
(axial force on the top face over V/L, L the lattice's
length) / strength, the criterion stress of the first broken
links' or elements' interior neighbours, and where the first breaks sit.

    python benchmarks/failure_grips.py [--across 6 12] [--mode tension compression]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_failure import first_break, tension, with_affine_grips  # noqa: E402
from test_verification_compression import compression  # noqa: E402

STRENGTH = 100e6  # Pa, both bars
CASES = (("elastic", "plane-strain"), ("elastic", "axisymmetric"), ("paper", "plane-strain"),
         ("mls-stress", "plane-strain"), ("mls-stress", "axisymmetric"))


def main(across: list[int], modes: list[str]) -> None:
    print("| mode | link law | space | K | held: nominal / strength | affine: nominal / "
          "strength | affine: heights of the first breaks / H | wall [s] |")
    print("|---|---|---|---|---|---|---|---|")
    for mode in modes:
        build, sign = (tension, 1.0) if mode == "tension" else (compression, -1.0)
        for law, space in CASES:
            for k in across:
                t0 = time.perf_counter()
                held, _ = first_break(build(law, space, k), STRENGTH)
                aff, z = first_break(with_affine_grips(build(law, space, k), sign), STRENGTH)
                print(f"| {mode} | {law} | {space} | {k} | {held:.4f} | {aff:.4f} | "
                      f"{z.min():.2f}-{z.max():.2f} ({len(z)} links) | "
                      f"{time.perf_counter() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, nargs="+", default=[6, 12])
    ap.add_argument("--mode", nargs="+", default=["tension", "compression"],
                    choices=["tension", "compression"])
    args = ap.parse_args()
    main(args.across, args.mode)
