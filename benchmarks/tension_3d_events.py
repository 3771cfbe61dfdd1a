"""Energy at the topology events of the broken 3D bar (docs/validation.md §13.12).

    NUMBA_NUM_THREADS=1 python benchmarks/tension_3d_events.py [--across 12] [--chunks 3]

mls-stress-3d bar (analysis/tension3d.py) run from its first break for ``chunks`` x 200 steps
(safety 0.5, recalibrated). Every topology event (Simulation._links_broken, wrapped here) is
recorded: the fracture energy booked (potential before - after at the same positions), the
change of the element part sum V W(F) (neo-Hookean, from F before and after the operator
rebuild) and of the rest (stabilisation links), the elements made free. Printed: the events
with the most negative booking, and for the worst one the five elements whose W rose most: their
intact links before / after, cond(M) of the remaining star, F_zz before and after.
"""

from __future__ import annotations

import argparse

import numpy as np

from impactdem.analysis import tension3d
from impactdem.engine import simulation as S

E, NU = tension3d.E, tension3d.NU
MU = E / (2.0 * (1.0 + NU))
LAM = E * NU / ((1.0 + NU) * (1.0 - 2.0 * NU))


def stored(F: np.ndarray, V: np.ndarray) -> np.ndarray:
    """V W(F) [J] per element, the neo-Hookean energy of mls-stress-3d's elastic path."""
    J = np.linalg.det(F)
    lnJ = np.log(J)
    return V * (0.5 * MU * (np.einsum("nij,nij->n", F, F) - 3.0) - MU * lnJ
                + 0.5 * LAM * lnJ ** 2)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--across", type=int, default=12)
    p.add_argument("--chunks", type=int, default=3)
    args = p.parse_args()
    events = []
    original = S.Simulation._links_broken
    elastic, fracture = S.ENERGY_BUCKETS.index("elastic"), S.ENERGY_BUCKETS.index("fracture")

    def recorded(self):
        a = self.arrays
        new = a["intact"].copy()
        before = self._intact_seen.copy()
        a["intact"][:] = before
        self.compute_forces()
        w0, F0, el0, free0 = stored(a["F"], a["volume"]), a["F"].copy(), a["energy"][elastic], \
            a["free"].copy()
        a["intact"][:] = new
        fr0 = a["energy"][fracture]
        original(self)
        w1 = stored(a["F"], a["volume"])
        events.append({"t": self.time, "fracture": a["energy"][fracture] - fr0,
                       "W": w1.sum() - w0.sum(),
                       "rest": a["energy"][elastic] - el0 - (w1.sum() - w0.sum()),
                       "new_free": int(((a["free"] == 1) & (free0 == 0)).sum()),
                       "dW": w1 - w0, "F0": F0, "F1": a["F"].copy(), "before": before,
                       "after": new == 1, "free": a["free"].copy(), "x": a["x"].copy()})

    S.Simulation._links_broken = recorded
    data = tension3d.bar("mls-stress-3d", across=args.across)
    sim = tension3d.first_break(data)["sim"]
    for _ in range(args.chunks):
        sim.advance(200, 0.5 * sim.calibrate_time_step(n_iter=30))
    work = sim.energies()["boundary_work"]
    neg = [e for e in events if e["fracture"] < 0.0]
    print(f"K = {args.across}: {len(events)} events to t = {sim.time * 1e6:.2f} us, {len(neg)} "
          f"with a negative booking; fracture booked in all: "
          f"{sum(e['fracture'] for e in events) / work:+.3f} x the boundary work")
    print("| t [us] | fracture / work | sum V W change / work | links' change / work | "
          "made free |")
    print("|---|---|---|---|---|")
    worst = sorted(events, key=lambda e: e["fracture"])[:5]
    for e in worst:
        print(f"| {e['t'] * 1e6:.3f} | {e['fracture'] / work:+.4f} | {e['W'] / work:+.4f} | "
              f"{e['rest'] / work:+.4f} | {e['new_free']} |")
    e = worst[0]
    a, L = sim.arrays, sim.arrays["links"]
    print(f"worst event, t = {e['t'] * 1e6:.3f} us: the elements whose W rose most")
    print("| element | X [mm] | links before / after | cond(M) after | F_zz before -> after | "
          "dW / work |")
    print("|---|---|---|---|---|---|")
    for i in np.argsort(e["dW"])[::-1][:5]:
        touch = (L[:, 0] == i) | (L[:, 1] == i)
        D = a["X"][L[touch & e["after"], 1]] - a["X"][L[touch & e["after"], 0]]
        ev = np.linalg.eigvalsh(D.T @ D)
        print(f"| {i} | {np.round(a['X'][i] * 1e3, 2).tolist()} | "
              f"{int((touch & e['before']).sum())} / {int((touch & e['after']).sum())} | "
              f"{ev[2] / ev[0]:.2f} | {e['F0'][i, 2, 2]:.5f} -> {e['F1'][i, 2, 2]:.5f} | "
              f"{e['dW'][i] / work:+.4f} |")
    i = int(np.argmax(e["dW"]))
    touch = (L[:, 0] == i) | (L[:, 1] == i)
    nb = np.where(L[touch, 0] == i, L[touch, 1], L[touch, 0])
    u = e["x"] - a["X"]
    print(f"element {i}: its link neighbours (free / intact after the event / displacement "
          f"relative to it [um])")
    for j, ok in zip(nb, e["after"][touch], strict=True):
        print(f"  {j} at {np.round(a['X'][j] * 1e3, 2).tolist()}: free {int(e['free'][j])}, "
              f"intact {int(ok)}, du {np.round((u[j] - u[i]) * 1e6, 2).tolist()}")


if __name__ == "__main__":
    main()
