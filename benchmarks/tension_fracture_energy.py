"""Dissipated fracture energy in uniaxial tension against element size (issue 7, check 1).

A notched plane-strain bar of elastic links is pulled to failure with ``max-stress`` (brittle)
and with ``cohesive`` (G_c), at three resolutions. Specimens (tests/test_failure.py
``notched_bar``): ``double`` (8 mm tall, two V-notches at mid-height, 20 % of the width deep
each) and ``single`` (2 mm tall, one narrow V-notch 30 % deep: its stored elastic energy at the
peak is below G_c x ligament, so the crack grows stably), both pulled along y (the crack runs
normal to a link family); ``single-x``, a 2 x 2 mm bar pulled along x with a 90-degree V-notch
(the crack runs along a link family), ``single-y``, the same bar pulled along y, and ``plain``,
the unnotched 2 x 8 mm bar of validation §9.1 (A = its width). ``--tension`` picks the cohesive
onset rule (crack, the default; normal; principal). Printed: the fracture energy against G_c x
the projected ligament area A and against G_c x the crack area the broken links made (the sum
of their shares a_l), that crack area over A, the energy the broken links dissipated over G_c x
their shares (the law's own check), the energy of the links that only softened (the diffuse
zone), the fragment count and the energy balance.

    python benchmarks/tension_fracture_energy.py [--specimen single-x|single-y|single|double|plain]
        [--tension crack|normal|principal] [--gc 100] [--safety 0.5] [--across 6 12 24]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import numpy as np  # noqa: E402
from scipy.sparse import coo_matrix  # noqa: E402
from scipy.sparse.csgraph import connected_components  # noqa: E402

from impactdem.analysis import scenes  # noqa: E402
from test_failure import W, notched_bar  # noqa: E402
from test_failure import notch_ligament as ligament  # noqa: E402
from test_failure import tension as plain_bar  # noqa: E402


def specimen_scene(model: str, k: int, gc: float, safety: float, specimen: str,
                   tension: str) -> dict:
    """The scene of one row; ``plain`` is the unnotched 2 x 8 mm bar of validation §9.1 (held
    faces), pulled to 4x the failure strain."""
    if specimen == "plain":
        data = plain_bar("elastic", across=k)
        data["failure"]["model"] = model
        data["time"]["end"] *= 2
        data["time"]["safety_factor"] = safety
        if model == "cohesive":
            data["failure"]["fracture_energy"] = gc
    else:
        data = notched_bar(model, k, gc, safety, specimen)
    if model == "cohesive":
        data["failure"]["tension"] = tension
    return data


def fragments(a: dict) -> int:
    """Connected components of the intact links."""
    links = a["links"][a["intact"] == 1]
    n = a["x"].shape[0]
    graph = coo_matrix((np.ones(len(links)), (links[:, 0], links[:, 1])), shape=(n, n))
    return int(connected_components(graph, directed=False)[0])


def main(gc: float, safety: float, specimen: str, across: list[int], tension: str) -> None:
    lig = W if specimen == "plain" else ligament(specimen)
    print(f"{specimen} bar; G_c = {gc} J/m^2, ligament {lig * 1e3:.2f} mm x 1 m: "
          f"G_c A = {gc * lig:.4g} J; safety factor {safety}; cohesive onset {tension}")
    print("| model | K | R [um] | fracture / (G_c A) | fracture / (G_c Σa) | crack area Σa / A | "
          "broken links: dissipated / (G_c Σa) | softened only: dissipated / (G_c A) | "
          "links broken | softened only | fragments | balance | wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for model in ("max-stress", "cohesive"):
        for k in across:
            t0 = time.perf_counter()
            sim = scenes.make(specimen_scene(model, k, gc, safety, specimen, tension))
            s = sim.run()
            a = sim.arrays
            broken = a["intact"] == 0
            frac = s["energy"]["fracture"]
            row = [model, k, f"{1e6 * sim.lattice.section_radius:.0f}",
                   f"{frac / (gc * lig):.3f}"]
            if model == "cohesive":
                on = a["failure.onset"]
                soft = (a["link_scale"] < 1) & ~broken
                share = on[broken, 3].sum()
                row += [f"{frac / (gc * share):.3f}", f"{share / lig:.3f}",
                        f"{on[broken, 4].sum() / (gc * share):.3f}",
                        f"{on[soft, 4].sum() / (gc * lig):.3f}", int(broken.sum()),
                        int(soft.sum())]
            else:
                row += ["–", "–", "–", "–", int(broken.sum()), "–"]
            row += [fragments(a), f"{100 * s['energy_balance_error']:.2f} %",
                    f"{time.perf_counter() - t0:.1f}"]
            print("| " + " | ".join(str(c) for c in row) + " |", flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--gc", type=float, default=100.0)
    ap.add_argument("--safety", type=float, default=0.5)
    ap.add_argument("--specimen", choices=["single-x", "single-y", "single", "double", "plain"],
                    default="single-x")
    ap.add_argument("--across", type=int, nargs="+", default=[6, 12, 24])
    ap.add_argument("--tension", choices=["crack", "normal", "principal"], default="crack")
    args = ap.parse_args()
    main(args.gc, args.safety, args.specimen, args.across, args.tension)
