"""The LAMMPS peer of the 3D Taylor bar (issue 13): total-Lagrangian SPH (pair smd/tlsph,
package MACHDYN) on the same copper bar, measured on this machine (docs/validation.md §13.11).

    pip install lammps mpich            # into the venv only (PyPI wheels; not a dependency)
    LD_LIBRARY_PATH=$VENV/lib OMP_NUM_THREADS=1 python benchmarks/lammps_taylor3d.py 0.4 \
        [--hg 10] [--q1 0.06] [--json out.json]

Whole bar (TLSPH has no symmetry planes: a reflecting plane truncates the kernel instead of
mirroring it): R0 = 3.2 mm, L0 = 32.4 mm, simple cubic particles of spacing l0 [mm] (centres at
(i + 1/2) l0, kept when inside the cylinder; volume l0^3 and mass rho l0^3 each), kernel diameter
3.01 l0 (the support of the MACHDYN Taylor-bar example), copper rho 8930, E 117 GPa, nu 0.35,
linear plastic sigma_y 400 MPa, hardening modulus 100 MPa, linear EOS, 227 m/s onto a
frictionless reflecting wall at z = 0 (fix wall/reflect: the centres cannot pass it), 80 us,
time step by fix smd/adjust_dt 0.1. LAMMPS runs in this process through its Python module on
one MPI rank and one OpenMP thread; CPU seconds are time.process_time (set-up and run).

Observables, two conventions each (the peer's own is not known): L_f = max z - min z of the
centres + l0 (the body spans half a spacing beyond the outer centres), or max z + l0/2 (the bar
resting on the wall, as the FE's copper bar does); R_max = largest centre radius, and + l0/2.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

R0, L0, V0 = 3.2e-3, 32.4e-3, 227.0
MAT = {"rho": 8930.0, "E": 117e9, "nu": 0.35, "sigy": 400e6, "H": 100e6}
FE_LENGTH, FE_RADIUS = 21.4619e-3, 7.3677e-3


def script(l0: float, hg: float, q1: float, end: float = 80e-6) -> str:
    """The LAMMPS input (SI units) for particle spacing ``l0`` [m]."""
    m = MAT
    c0 = math.sqrt(m["E"] / m["rho"])
    h = 3.01 * l0
    dt = 0.125 * h / c0
    return f"""
units si
dimension 3
boundary s s s
atom_style smd
atom_modify map array
comm_modify vel yes
neighbor {0.5 * h} bin
neigh_modify every 10 delay 0 check yes
newton off
lattice sc {l0} origin 0.5 0.5 0.5
region bar cylinder z 0.0 0.0 {R0} 0.0 {L0} units box
create_box 1 bar
create_atoms 1 region bar
set type 1 volume {l0 ** 3}
set type 1 smd/mass/density {m["rho"]}
set type 1 diameter {h}
set type 1 smd/contact/radius {0.5 * l0}
group tlsph type 1
velocity all set 0.0 0.0 {-V0} units box
pair_style smd/tlsph
pair_coeff 1 1 *COMMON {m["rho"]} {m["E"]} {m["nu"]} {q1} 0.0 {hg} 1.0 &
    *STRENGTH_LINEAR_PLASTIC {m["sigy"]} {m["H"]} *EOS_LINEAR *END
fix integ tlsph smd/integrate_tlsph
fix wall all wall/reflect zlo 0.0
fix dtfix tlsph smd/adjust_dt 0.1
timestep {dt}
thermo 2000
"""


def run(l0: float, hg: float = 10.0, q1: float = 0.06, end: float = 80e-6) -> dict:
    from lammps import lammps

    c0 = time.process_time()
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    lmp.commands_string(script(l0, hg, q1, end))
    n = lmp.get_natoms()
    setup = time.process_time() - c0
    c1 = time.process_time()
    steps = 0
    while lmp.get_thermo("time") < end * (1 - 1e-9):  # dt adapts: chunks, then the remainder
        dt = lmp.extract_global("dt")
        k = max(1, min(100, math.ceil((end - lmp.get_thermo("time")) / dt)))
        lmp.command(f"run {k} pre no post no" if steps else f"run {k}")
        steps += k
    cpu = time.process_time() - c1
    x = np.ctypeslib.as_array(lmp.gather_atoms("x", 1, 3)).reshape(-1, 3)
    t = lmp.get_thermo("time")
    lmp.close()
    z, r = x[:, 2], np.hypot(x[:, 0], x[:, 1])
    out = {"spacing_m": l0, "hg": hg, "q1": q1, "particles": int(n), "steps": steps,
           "end_time_s": float(t), "setup_cpu_s": setup, "run_cpu_s": cpu,
           "particle_steps_per_cpu_s": n * steps / cpu,
           "length_span_m": float(z.max() - z.min() + l0),
           "length_top_m": float(z.max() + 0.5 * l0),
           "max_radius_centre_m": float(r.max()),
           "max_radius_edge_m": float(r.max() + 0.5 * l0)}
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("spacing_mm", type=float)
    p.add_argument("--hg", type=float, default=10.0)
    p.add_argument("--q1", type=float, default=0.06)
    p.add_argument("--end", type=float, default=80e-6)
    p.add_argument("--json")
    a = p.parse_args()
    r = run(a.spacing_mm * 1e-3, a.hg, a.q1, a.end)
    print(f"TLSPH l0 = {a.spacing_mm} mm, hg {a.hg}, Q1 {a.q1}: {r['particles']} particles, "
          f"{r['steps']} steps to {1e6 * r['end_time_s']:.2f} us, set-up {r['setup_cpu_s']:.1f} "
          f"CPU-s, run {r['run_cpu_s']:.1f} CPU-s "
          f"({r['particle_steps_per_cpu_s']:.3g} particle-steps/CPU-s)")
    for k, ref in (("length_span_m", FE_LENGTH), ("length_top_m", FE_LENGTH),
                   ("max_radius_centre_m", FE_RADIUS), ("max_radius_edge_m", FE_RADIUS)):
        print(f"  {k[:-2]} = {1e3 * r[k]:.3f} mm ({100 * (r[k] / ref - 1):+.2f} %)")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(r, fh, indent=1)


if __name__ == "__main__":
    main()
