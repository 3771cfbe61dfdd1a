"""Where the energy balance of a PCFF run leaks: per-chunk energy log and its split (issue 8,
docs/validation.md §11.12).

One run of ``impactdem.analysis.pcff_scene`` (axisymmetric, ``mls-stress`` by default), logging
after every compiled chunk: the buckets, the links broken by mode, the rings hoop-cracked, what
the topology event booked, and S = sum |f|^2 / (8 m) before and after the event. Velocity
Verlet gives, exactly, per step

    KE_{n+1} - KE_n = 1/2 (f_n + f_{n+1}) . (x_{n+1} - x_n) + dt^2 (S(f_{n+1}) - S(f_n)),

so the last term telescopes over a chunk, and the kinetic energy departs from the work the step
integrates only where the forces change at fixed positions (an event: dt^2 (S_new - S_old),
a loss when the event raises the forces) or the step changes. Prints the balance error by phase
(loading; the burst, from the first event until U < 10 % of its maximum; the rubble), the
event jumps by kind of event, and what is left (the steps' own error: contacts switching on and
off within a step, friction, walls).

    NUMBA_NUM_THREADS=1 python benchmarks/pcff_energy_events.py --radius 120e-6 --seed 0
    ... --safety-factor 0.25 | --friction 0 | --no-hoop | --link-law elastic
"""

from __future__ import annotations

import argparse

import numpy as np

from impactdem.analysis import scenes
from impactdem.analysis.pcff_scene import PCFFConfig, pcff_scene
from impactdem.interfaces import ENERGY_BUCKETS

FRACTURE = ENERGY_BUCKETS.index("fracture")
CONTACT = ENERGY_BUCKETS.index("contact_potential")
WORK = ENERGY_BUCKETS.index("boundary_work")
ELASTIC = ENERGY_BUCKETS.index("elastic")


def logged_run(cfg: PCFFConfig, safety_factor: float | None, hoop: bool):
    """Run ``cfg``; returns (summary, log rows: time, dt, total, buckets, tension / crush
    breaks, hoop onsets, fracture / contact booked at the event, S before / after)."""
    data = pcff_scene(cfg)
    if safety_factor is not None:
        data["time"]["safety_factor"] = safety_factor
    if not hoop:
        data["failure"]["hoop_cracking"] = False
    sim = scenes.make(data)
    a, rows, inner = sim.arrays, [], sim._after_chunk
    inv8m = 1.0 / (8.0 * a["mass"])[:, None]

    def after_chunk(broke, moved):
        e0 = a["energy"].copy()
        e0[0] = 0.5 * float(np.sum(a["mass"][:, None] * a["v"] ** 2))
        seen = sim._intact_seen.copy()
        hoop_seen = sim._hoop_seen.copy() if hasattr(sim, "_hoop_seen") else None
        s_old = float(np.sum(inv8m * a["f"] ** 2))
        inner(broke, moved)
        s_new = float(np.sum(inv8m * a["f"] ** 2))
        new = np.flatnonzero(seen & ~a["intact"].astype(bool))
        modes = a["break_mode"][new]
        rings = int((np.isfinite(a["hoop_time"]) & ~hoop_seen).sum()) if hoop_seen is not None \
            else 0
        total = float(e0.sum() - 2.0 * e0[WORK])
        rows.append((sim.time, sim.dt, total, *e0, int((modes == 1).sum()),
                     int((modes == 2).sum()), rings, a["energy"][FRACTURE] - e0[FRACTURE],
                     a["energy"][CONTACT] - e0[CONTACT], s_old, s_new))

    sim._after_chunk = after_chunk
    return sim.run(), np.array(rows)


def report(summary: dict, log: np.ndarray) -> None:
    nb = len(ENERGY_BUCKETS)
    t, dt, total, E = log[:, 0], log[:, 1], log[:, 2], log[:, 3:3 + nb]
    tension, crush, hoop, fracture, contact, s_old, s_new = log[:, 3 + nb:].T
    scale = max(float(E[:, WORK].max()), 1e-300)
    drift = np.diff(total, prepend=total[0])  # what the chunk's steps lost (events are booked)
    event = tension + crush + hoop > 0
    jump = dt ** 2 * (s_new - s_old)  # the KE the steps after the event will not have
    # chunk k ran with dt[k] from the forces left by event k-1: the telescoping sum
    tele = float(np.sum(dt[1:] ** 2 * (s_old[1:] - s_new[:-1])))
    steps_own = (total[-1] - total[0]) - tele
    print(f"balance error of the run {summary['energy_balance_error']:+.3%} of the largest "
          f"energy; boundary work {E[-1, WORK]:.4g} J; fracture {E[-1, FRACTURE]:+.4g} J; "
          f"steps {summary['steps']}, dt {summary['dt']:.3g} s")
    first = t[np.flatnonzero(event)[0]] if event.any() else t[-1]
    u = E[:, ELASTIC]
    top = int(np.argmax(u))
    low = np.flatnonzero((t > t[top]) & (u < 0.1 * u[top]))
    end = t[low[0]] if low.size else t[-1]
    print(f"first event {first * 1e6:.2f} us, U max {t[top] * 1e6:.2f} us, U < 10 % at "
          f"{end * 1e6:.2f} us")
    for name, m in (("loading", t < first), ("burst", (t >= first) & (t <= end)),
                    ("rubble", t > end)):
        print(f"  {name:8s} drift {drift[m].sum() / scale:+.3%}  event jumps "
              f"{jump[m].sum() / scale:+.3%}  fracture {fracture[m].sum():+.4f} J  links broken "
              f"tension {int(tension[m].sum())} / crushing {int(crush[m].sum())}; hoop onsets "
              f"{int(hoop[m].sum())}")
    for name, m in (("with crushing", event & (crush > 0)),
                    ("hoop onsets, no crushing", event & (crush == 0) & (hoop > 0)),
                    ("tension breaks only", event & (crush == 0) & (hoop == 0))):
        print(f"  events {name:26s} {int(m.sum()):4d}: dt^2 dS {jump[m].sum() / scale:+.3%}, "
              f"contact energy at the event {contact[m].sum():+.4f} J, fracture "
              f"{fracture[m].sum():+.4f} J")
    ev_jump = jump[event].sum() / scale
    dt_jump = np.sum((dt[1:] ** 2 - dt[:-1] ** 2) * s_new[:-1]) / scale
    print(f"  KE into dt^2 S over the chunks {tele / scale:+.3%} (event jumps {ev_jump:+.3%}, "
          f"step changes {dt_jump:+.3%}); the steps' own error {steps_own / scale:+.3%}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--radius", type=float, default=120e-6, help="element radius R [m]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--space", default="axisymmetric")
    p.add_argument("--link-law", default="mls-stress")
    p.add_argument("--friction", type=float, default=0.3)
    p.add_argument("--safety-factor", type=float, default=None)
    p.add_argument("--no-hoop", action="store_true", help="switch smeared hoop cracking off")
    args = p.parse_args()
    cfg = PCFFConfig(space=args.space, link_law=args.link_law, section_radius=args.radius,
                     seed=args.seed, friction=args.friction)
    report(*logged_run(cfg, args.safety_factor, not args.no_hoop))


if __name__ == "__main__":
    main()
