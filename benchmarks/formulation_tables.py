"""Tables of docs/validation.md for the formulations: stability suite, waves, apparent yield.

    python benchmarks/formulation_tables.py
"""

from __future__ import annotations

from impactdem.analysis import scenes, stability, uniaxial, waves

LAWS = ("elastic", "mls-shear", "mls-stress")
NUS = (0.0, 0.2, 0.35, 0.45, 0.49)


def stability_table():
    print("| link law | nu | negative eigenvalues | zero eigenvalues | min/max eigenvalue | "
          "shadow-energy growth, 1e4 steps at 0.9 dt_crit |")
    print("|---|---|---|---|---|---|")
    for law in LAWS:
        for nu in NUS:
            sim = scenes.make(scenes.patch(law, nu, across=10, rows=5))
            c = stability.eigen_census(stability.assembled_stiffness(sim))
            g = stability.random_velocity_run(scenes.make(scenes.patch(law, nu, 10, 5)))
            gs = "unbounded" if g > 1 else f"{g:.1e}"
            print(f"| {law} | {nu} | {c['negative']} | {c['zero']} | {c['min_over_max']:.2e} "
                  f"| {gs} |", flush=True)


def wave_table():
    print("\n| link law | nu | c_P error | c_S error |")
    print("|---|---|---|---|")
    for law in LAWS:
        for nu in (0.0, 0.2, 0.35, 0.49):
            errs = []
            for pol in "PS":
                try:
                    r = waves.measure(law, nu, pol, ramp_spacings=24)
                    errs.append(f"{100 * r['error']:+.2f} %")
                except (IndexError, ValueError):
                    errs.append("unstable")
            print(f"| {law} | {nu} | {errs[0]} | {errs[1]} |", flush=True)


def yield_table():
    print("\n| link law | space | nu | stress at 3 eps_y / bilinear curve | "
          "elastic modulus error |")
    print("|---|---|---|---|---|")
    cases = [("mls-stress", True, 0.35), ("mls-stress", False, 0.35),
             ("mls-shear", False, 0.35), ("paper", False, 0.2)]
    for law, axi, nu in cases:
        mat = dict(uniaxial.COPPER, poisson_ratio=nu)
        r = uniaxial.compression(law, material=mat, across=5, aspect=3, axisymmetric=axi)
        y = uniaxial.apparent_yield(r)
        if not axi:  # plane strain: modulus E/(1-nu^2), von Mises with sigma_zz = nu sigma -> 1/2
            y = plane_strain_reference(r, nu)
        print(f"| {law} | {'axisymmetric' if axi else 'plane strain'} | {nu} | "
              f"{100 * y['error']:+.1f} % | {100 * y['modulus_error']:+.1f} % |", flush=True)


def plane_strain_reference(r, nu):
    """Plane-strain uniaxial stress: modulus E/(1-nu^2); the J2 yield of sigma with
    sigma_zz = nu_p sigma, nu_p -> 1/2 in plastic flow, so the plateau is 2 sigma_y / sqrt(3)."""
    import numpy as np

    mat = r["material"]
    E = mat["youngs_modulus"] / (1 - nu * nu)
    sy = mat["yield_stress"]
    eps = 3 * sy / mat["youngs_modulus"]
    s = float(np.interp(eps, r["strain"], r["stress"]))
    mask = r["strain"] < 0.5 * sy / mat["youngs_modulus"]
    modulus = float(np.polyfit(r["strain"][mask], r["stress"][mask], 1)[0])
    return {"error": s / (2 * sy / np.sqrt(3)) - 1, "modulus_error": modulus / E - 1}


if __name__ == "__main__":
    stability_table()
    wave_table()
    yield_table()
