"""FCC lattice volumes of the 3D CSG and polyhedron shapes (docs/validation.md §13.16):

    python benchmarks/shapes_3d_volumes.py

Sum of the cell volumes against the exact body volume (clip_volume, the lattice default).
"""

from __future__ import annotations

import math

from impactdem.analysis import scenes, three_d

MM = 1e-3
R = 2 * MM
A = 1.5 * MM
BODIES = {
    "sphere minus octant box": ({"shape": "csg-3d", "parts": [
        {"shape": "sphere", "radius": R},
        {"shape": "box", "lx": 2 * R, "ly": 2 * R, "lz": 2 * R, "op": "difference"}]},
        7 / 8 * 4 / 3 * math.pi * R ** 3, (4, 8, 16)),
    "union of two boxes": ({"shape": "csg-3d", "parts": [
        {"shape": "box", "lx": 2 * MM, "ly": 1 * MM, "lz": 1 * MM},
        {"shape": "box", "lx": 1 * MM, "ly": 2 * MM, "lz": 1 * MM, "x0": 0.5 * MM}]},
        3 * MM ** 3, (8,)),
    "cube as polyhedron": ({"shape": "polyhedron", "faces": [
        [1, 0, 0, A], [-1, 0, 0, 0], [0, 1, 0, A], [0, -1, 0, 0], [0, 0, 1, A],
        [0, 0, -1, 0]]}, A ** 3, (8,)),
    "octahedron": ({"shape": "polyhedron", "faces": [
        [sx, sy, sz, A] for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)]},
        4 / 3 * A ** 3, (8,)),
}


def main() -> None:
    for name, (body, exact, ns) in BODIES.items():
        for n in ns:
            data = three_d.box_scene("mls-stress-3d", 0.3)
            data["body"] = body
            data["lattice"] = {"model": "fcc", "elements_across": n}
            sim = scenes.make(data)
            v = sim.lattice.volume.sum()
            print(f"{name:>24} N = {n:2d}: {sim.lattice.n_elements:6d} elements, "
                  f"sum V / exact - 1 = {v / exact - 1:+.3e}, shape.volume / exact - 1 = "
                  f"{sim.scene.shape.volume / exact - 1:+.3e}")


if __name__ == "__main__":
    main()
