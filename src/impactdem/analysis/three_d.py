"""3D validation helpers (issue 13): box scenes, the free-patch stiffness census and long-wave
speeds along the cube axis [100] of the FCC lattice (docs/validation.md §13).

Wave strip: a box along x whose lateral faces are mirror planes of the plane wave, so the strip
is exactly a slice of an infinite body: for P (polarised x) the y and z faces are symmetry
planes (uniaxial strain); for S (polarised y) the z faces are symmetry planes and the y faces
are held in x and z (they carry the shear traction of the plane wave, which the mirror image
would otherwise supply). The x = 0 face is driven by a velocity ramp of ``ramp_spacings``
lattice steps; c is the slope of the arrival of the half plateau against position over the
planes between 15 % and 65 % of the length.
"""

from __future__ import annotations

import math

import numpy as np

from . import scenes

MM = 1e-3
#: 3D link laws that need the 3D strain recovery (the scene must name it: the engine's default
#: strain recovery is the 2D one).
NEEDS_STRAIN = ("mls-stress-3d",)


def box_scene(link_law: str | dict, nu: float, size=(2, 2, 2), steps_per_mm: int = 4,
              material: dict | None = None, **extra) -> dict:
    """Free FCC box of ``size`` [mm], grid step h = 1 mm / ``steps_per_mm``."""
    law = {"model": link_law} if isinstance(link_law, str) else dict(link_law)
    lx, ly, lz = size
    data = {"name": "box3d",
            "body": {"shape": "box", "lx": lx * MM, "ly": ly * MM, "lz": lz * MM},
            "lattice": {"model": "fcc", "section_radius": MM / steps_per_mm / 2 ** 0.5},
            "material": dict(material or scenes.ELASTIC, poisson_ratio=nu),
            "link_law": law, "time": {"end": 1e-6}, "health": {"inversion": "off"},
            "output": {"frames": 1}, "allow_unstable": True}
    if law["model"] in NEEDS_STRAIN:
        data["strain_recovery"] = {"model": "least-squares-3d"}
    data.update(extra)
    return data


def assembled_stiffness(sim, h: float | None = None) -> np.ndarray:
    """K (dn x dn) by central differences of the internal force about the reference state
    (exact to O(h^2) for kernels smooth at the reference; h = 1e-7 R), any dimension d."""
    a = sim.arrays
    n, dim = a["x"].shape
    h = h or 1e-7 * sim.lattice.section_radius
    saved = {k: v.copy() for k, v in a.items()}
    K = np.empty((dim * n, dim * n))
    for dof in range(dim * n):
        cols = []
        for s in (1.0, -1.0):
            a["x"][:] = a["X"]
            a["x"][dof // dim, dof % dim] += s * h
            sim.module.internal_forces(0.0, 0.0, *sim.args())
            cols.append(a["f"].reshape(-1).copy())
            for k, v in saved.items():
                a[k][...] = v
        K[:, dof] = -(cols[0] - cols[1]) / (2 * h)
    return K


def census(link_law, nus, size=(1.5, 1.5, 1.5), steps_per_mm: int = 2, rel_tol: float = 1e-8,
           **law) -> list[dict]:
    """Negative / zero eigenvalue counts (relative to the largest) of the free box's stiffness
    for each Poisson ratio."""
    from .stability import eigen_census

    rows = []
    for nu in nus:
        sim = scenes.make(box_scene(dict(model=link_law, **law), nu, size, steps_per_mm))
        row = eigen_census(assembled_stiffness(sim), rel_tol)
        row.update(link_law=link_law, nu=nu, elements=sim.lattice.n_elements)
        rows.append(row)
    return rows


def strip_scene(link_law, nu: float, polarization: str, *, length_steps: int = 96,
                width_steps: int = 4, ramp_spacings: float = 24.0, **law) -> dict:
    """Wave strip along x of ``length_steps`` x ``width_steps``^2 grid steps (h = 0.25 mm)."""
    h = 0.25 * MM
    size = (length_steps * h / MM, width_steps * h / MM, width_steps * h / MM)
    data = box_scene(dict(model=link_law, **law), nu, size, steps_per_mm=4)
    E, rho = scenes.ELASTIC["youngs_modulus"], scenes.ELASTIC["density"]
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    c = np.sqrt(((lam + 2 * mu) if polarization == "P" else mu) / rho)
    ramp = ramp_spacings * np.sqrt(2.0) * h / c
    drive = [1e-3, 0.0, 0.0] if polarization == "P" else [0.0, 1e-3, 0.0]
    bc = [{"model": "velocity-3d", "face": "xmin", "velocity": drive, "ramp_time": ramp}]
    bc += [{"model": "symmetry-plane", "axis": "z", "face": f} for f in ("zmin", "zmax")]
    if polarization == "P":
        bc += [{"model": "symmetry-plane", "axis": "y", "face": f} for f in ("ymin", "ymax")]
    else:
        bc += [{"model": "fixed-3d", "face": f, "components": ["x", "z"]}
               for f in ("ymin", "ymax")]
    data["boundary"] = bc
    data["time"] = {"end": 0.8 * size[0] * MM / c + ramp}
    data["c_iso"] = float(c)
    return data


def wave_speed(link_law, nu: float, polarization: str, **kw) -> dict:
    """Measured long-wave speed along [100] [m/s] and the isotropic target: the arrival of the
    half plateau at every lattice plane between 15 % and 65 % of the length (interpolated
    between steps), c the slope of a straight-line fit of position against arrival time."""
    data = strip_scene(link_law, nu, polarization, **kw)
    c_iso = data.pop("c_iso")
    sim = scenes.make(data)
    a = sim.arrays
    h = sim.lattice.spacing
    plane = np.round(a["X"][:, 0] / h).astype(int)
    n_planes = int(plane.max())
    sel = [p for p in range(n_planes + 1) if 0.15 * n_planes < p < 0.65 * n_planes]
    groups = [np.flatnonzero(plane == p) for p in sel]
    comp = 0 if polarization == "P" else 1
    v0 = 1e-3
    times, vel = [0.0], [np.zeros(len(sel))]
    while sim.time < sim.scene.time.end:
        sim.advance(1, sim.dt)
        times.append(sim.time)
        vel.append([float(a["v"][g, comp].mean()) for g in groups])
    times, vel = np.asarray(times), np.asarray(vel)
    arrivals = []
    for k in range(len(sel)):
        i = np.flatnonzero(vel[:, k] >= 0.5 * v0)[0]
        t0, t1, va, vb = times[i - 1], times[i], vel[i - 1, k], vel[i, k]
        arrivals.append(t0 + (0.5 * v0 - va) / (vb - va) * (t1 - t0))
    c = float(np.polyfit(arrivals, np.asarray(sel) * h, 1)[0])
    return {"measured": c, "isotropic": c_iso, "error": c / c_iso - 1.0,
            "elements": sim.lattice.n_elements}


def modal_speed(link_law, nu: float, polarization: str, *, length_steps: int = 96,
                width_steps: int = 4, **law) -> dict:
    """Long-wave speed along [100] from the fundamental mode of the wave strip [m/s]: the
    Rayleigh quotient omega^2 = u.K u / u.M u of u = sin(pi x / L) e_pol (K u by a central
    difference of the engine's internal forces, h = 1e-7 R), c = omega L / pi. The strip's
    lateral faces are the mirror faces of ``strip_scene`` and u vanishes at both ends, so u lies
    in the constrained space; with kh = pi/length_steps the lattice dispersion is
    O((kh)^2) ~ 1e-3 of the dispersion at the pulse scale of ``wave_speed``."""
    data = strip_scene(link_law, nu, polarization, length_steps=length_steps,
                       width_steps=width_steps, **law)
    c_iso = data.pop("c_iso")
    sim = scenes.make(data)
    a = sim.arrays
    X = a["X"]
    length = float(np.ptp(X[:, 0]))
    u = np.zeros_like(X)
    u[:, 0 if polarization == "P" else 1] = np.sin(np.pi * (X[:, 0] - X[:, 0].min()) / length)
    eps = 1e-7 * sim.lattice.section_radius
    f = []
    for s in (1.0, -1.0):
        a["x"][:] = X + s * eps * u
        sim.module.internal_forces(0.0, 0.0, *sim.args())
        f.append(a["f"].copy())
    a["x"][:] = X
    Ku = -(f[0] - f[1]) / (2 * eps)
    omega2 = float(np.sum(u * Ku) / np.sum(a["mass"][:, None] * u * u))
    c = float(np.sqrt(omega2) * length / np.pi)
    return {"measured": c, "isotropic": c_iso, "error": c / c_iso - 1.0,
            "elements": sim.lattice.n_elements}


def mirror_symmetric_field(X: np.ndarray) -> np.ndarray:
    """(n, 3) displacement [m] symmetric under the mirrors x -> -x and y -> -y (u_x odd in x,
    even in y; u_y the reverse; u_z even in both), smooth and non-affine: a test field for
    quarter models."""
    x, y, z = X[:, 0], X[:, 1], X[:, 2]
    s = 1e-3 / MM ** 2
    return np.stack([x * (1e-4 + s * 1e-4 * (z ** 2 + y ** 2)),
                     y * (2e-4 - s * 1e-4 * (x ** 2 - z ** 2)),
                     1e-4 * z + s * 3e-4 * (x ** 2 + 2 * y ** 2) * z / 1e3], axis=1)


COPPER = {"model": "j2-linear-hardening", "density": 8930.0, "youngs_modulus": 117e9,
          "poisson_ratio": 0.35, "yield_stress": 400e6, "tangent_modulus": 100e6}


def uniaxial_stress(strain_end: float = 3.0, transits: float = 60.0, steps_per_mm: int = 4,
                    size=(1.0, 1.0, 3.0), material: dict | None = None,
                    samples: int = 40) -> dict:
    """Quasi-static compression of a quarter bar in uniaxial stress: symmetry planes on xmin,
    ymin, zmin, the zmax face driven along -z (ramped over 5 transits), lateral faces free.
    Driven to ``strain_end`` x the yield strain over ``transits`` bar-wave transits. Returns
    the log strain between the planes at 1/4 and 3/4 of the length and the mean Cauchy sigma_zz
    of the elements between them, at ``samples`` times [1, Pa]."""
    mat = dict(material or COPPER)
    E, rho = mat["youngs_modulus"], mat["density"]
    eps_y = mat["yield_stress"] / E
    L = size[2] * MM
    c0 = math.sqrt(E / rho)
    t_end = transits * L / c0
    v = strain_end * eps_y * L / t_end
    data = box_scene("mls-stress-3d", mat["poisson_ratio"], size, steps_per_mm,
                     material=mat)
    data["boundary"] = [
        {"model": "symmetry-plane", "axis": "x", "face": "xmin"},
        {"model": "symmetry-plane", "axis": "y", "face": "ymin"},
        {"model": "symmetry-plane", "axis": "z", "face": "zmin"},
        {"model": "velocity-3d", "face": "zmax", "velocity": [0.0, 0.0, -v],
         "components": ["z"], "ramp_time": 5 * L / c0}]
    data["time"] = {"end": t_end}
    sim = scenes.make(data)
    a = sim.arrays
    Z = a["X"][:, 2]
    h = sim.lattice.spacing
    lo = np.flatnonzero(np.abs(Z - round(0.25 * L / h) * h) < 1e-9 * L)
    hi = np.flatnonzero(np.abs(Z - round(0.75 * L / h) * h) < 1e-9 * L)
    mid = np.flatnonzero((Z > Z[lo[0]] + 1e-9 * L) & (Z < Z[hi[0]] - 1e-9 * L))
    gauge = Z[hi[0]] - Z[lo[0]]
    strain, stress = [], []
    for k in range(1, samples + 1):
        n = max(1, int(round((k * t_end / samples - sim.time) / sim.dt)))
        sim.advance(n, sim.dt)
        x = a["x"][:, 2]
        strain.append(-math.log((x[hi].mean() - x[lo].mean()) / gauge))
        stress.append(-float(a["link_law.sigma"][mid, 2].mean()))
    return {"strain": np.asarray(strain), "stress": np.asarray(stress), "eps_y": eps_y,
            "elements": sim.lattice.n_elements, "energy": sim.energies()}
