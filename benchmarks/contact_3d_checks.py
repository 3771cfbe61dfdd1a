"""The numbers of docs/validation.md §13.14 (contact and friction in 3D).

    NUMBA_NUM_THREADS=1 python benchmarks/contact_3d_checks.py

Runs the set-ups of tests/test_3d_contact.py (imported from there, so the numbers are those the
tests check) and prints the measured values: restitution against the steps per contact, the
oblique impact's |J_t| / (mu J_n), the sliding block's deceleration / (mu g) and its friction
work / kinetic energy lost, and the energy report's largest balance drift.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import test_3d_contact as t  # noqa: E402


def main() -> int:
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    print("restitution: measured / asked - 1 (head-on along (1, 2, 2)/3)")
    print("steps/contact | " + " | ".join(f"e = {e}" for e in (0.9, 0.8, 0.5, 0.2))
          + " | (KE lost - damping) / KE0, worst")
    for steps in (30, 60, 120, 200):
        errs, books = [], []
        for e in (0.9, 0.8, 0.5, 0.2):
            v0, v, en, _, _, _ = t.pair_impact(-3.0 * n, n, e=e, steps_per_contact=steps)
            rel = -((v[1] - v[0]) @ n) / ((v0[1] - v0[0]) @ n)
            errs.append(rel / e - 1.0)
            books.append((t.kinetic(v0) - t.kinetic(v) - en[5]) / t.kinetic(v0))
        print(f"{steps} | " + " | ".join(f"{x:+.2%}" for x in errs)
              + f" | {max(books, key=abs):+.1e}")
    no = np.array([2.0, -1.0, 2.0]) / 3.0
    tt = np.cross(no, [0.0, 0.0, 1.0])
    tt /= np.linalg.norm(tt)
    for vt in (2.0, 10.0):
        v0, v, en, _, jn, jt = t.pair_impact(-2.0 * no + vt * tt, no, mu=0.3, e=0.7)
        bal = (t.kinetic(v0) - t.kinetic(v) - en[5] - en[7]) / t.kinetic(v0)
        print(f"oblique, v_t/v_n = {vt / 2:g}, mu 0.3, e 0.7: |J_t|/(mu J_n) = "
              f"{np.linalg.norm(jt) / (0.3 * jn):.6f}, cos(J_t, -t) = "
              f"{-(jt @ tt) / np.linalg.norm(jt):.6f}, balance {bal:+.1e} of KE0")
    for ratio in (0.02, 0.1, 0.3):
        _, _, _, _, jn, jt = t.pair_impact(-2.0 * np.array([0, 0.6, 0.8])
                                           + 2.0 * ratio * np.array([1.0, 0, 0]),
                                           [0, 0.6, 0.8], mu=0.5, e=0.9)
        print(f"oblique, v_t/v_n = {ratio}, mu 0.5: |J_t|/(mu J_n) = "
              f"{np.linalg.norm(jt) / (0.5 * jn):.4f}")
    sim, tm, vc = t.slide_block()
    sp = np.linalg.norm(vc[:, :2], axis=1)
    sl = (sp > 0.2) & (tm > 0.5e-6)
    slope = np.polyfit(tm[sl], sp[sl], 1)[0]
    e = sim.energies()
    ke0 = 0.5 * sim.arrays["mass"].sum() * 4.0
    d = vc[sl][-1, :2] / sp[sl][-1]
    print(f"sliding block (38 elements, mu 0.3, g 2e5 m/s^2, 2 m/s along (0.6, 0.8)): "
          f"deceleration / (mu g) = {-slope / 6e4:.6f}, direction ({d[0]:.5f}, {d[1]:.5f}), "
          f"final speed {sp[-1]:.2e} m/s, friction / KE lost = "
          f"{e['friction'] / (ke0 - e['kinetic']):.5f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
