"""The tables of docs/validation.md §13 (issue 13, 3D foundation).

    NUMBA_NUM_THREADS=1 python benchmarks/three_d_tables.py      # about a minute
"""

from __future__ import annotations

import math

from impactdem.analysis import three_d
from impactdem.models.lattices.fcc import FCC
from impactdem.models.links.paper3d import shear_ratio
from impactdem.models.shapes3d import Cylinder3D, Sphere

MM = 1e-3


def volumes() -> None:
    print("| body | elements (N = 4 / 8 / 16) | centre rule: volume error N = 4 | 8 | 16 "
          "| clip_volume (default): N = 4 | 8 | 16 |")
    print("|---|---|---|---|---|---|---|---|")
    for s in (Cylinder3D(radius=2 * MM, length=6 * MM),
              Cylinder3D(radius=2 * MM, length=6 * MM, symmetry=("x", "y")),
              Sphere(radius=2 * MM), Sphere(radius=2 * MM, symmetry=("x", "y", "z"))):
        lats = [FCC(elements_across=n, clip_volume=False).build(s) for n in (4, 8, 16)]
        clip = [FCC(elements_across=n).build(s) for n in (4, 8, 16)]
        errs = [100 * (lat.volume.sum() / s.volume - 1) for lat in lats + clip]
        sym = f" ({', '.join(s.symmetry)} cut)" if s.symmetry else ""
        print(f"| {s.name}{sym} | {' / '.join(str(lat.n_elements) for lat in lats)} | "
              + " | ".join(f"{e:+.2f} %" for e in errs) + " |")


def predicted(law: str, nu: float, pol: str) -> float:
    if law != "paper-3d":
        return 0.0
    k = shear_ratio(nu)
    if pol == "P":
        return math.sqrt(4 * (1 + k) / (4.8 + 3.2 * k)) - 1
    return math.sqrt(2 * (1 + 3 * k) / (1.6 + 2.4 * k)) - 1


def waves() -> None:
    print("| link law | nu | pol. | lattice theory | modal (L = 96 h) | modal (L = 192 h) | "
          "pulse arrival (L = 96 h) |")
    print("|---|---|---|---|---|---|---|")
    for law, nus in (("paper-3d", (0.0, 0.2)), ("mls-stress-3d", (0.0, 0.35, 0.49))):
        for nu in nus:
            for pol in "PS":
                m96 = three_d.modal_speed(law, nu, pol)["error"]
                m192 = three_d.modal_speed(law, nu, pol, length_steps=192)["error"]
                pulse = three_d.wave_speed(law, nu, pol)["error"]
                print(f"| {law} | {nu} | {pol} | {100 * predicted(law, nu, pol):+.2f} % | "
                      f"{100 * m96:+.3f} % | {100 * m192:+.4f} % | {100 * pulse:+.2f} % |")


def census() -> None:
    print("| link law | nu | negative | zero | min/max eigenvalue |")
    print("|---|---|---|---|---|")
    for law, nus in (("paper-3d", (0.0, 0.2, 0.25, 0.3, 0.35, 0.49)),
                     ("mls-stress-3d", (0.0, 0.2, 0.35, 0.45, 0.49))):
        for r in three_d.census(law, nus, size=(2, 2, 2), steps_per_mm=2):
            print(f"| {law} | {r['nu']} | {r['negative']} | {r['zero']} | "
                  f"{r['min_over_max']:.2e} |")


if __name__ == "__main__":
    volumes()
    print()
    waves()
    print()
    census()
