"""The alumina post-compressive-failure fragmentation (PCFF) study in 3D (issue 13), SI units.

The scene (:func:`pcff3d_scene`) is the axisymmetric study's (analysis/pcff_scene.py,
docs/validation.md §11) on the FCC lattice: a whole cylinder-3d of diameter D = 5 mm and
height H = 2D (no symmetry planes: fragments cross them, so a quarter model would only hold
until the first break), alumina (E 370 GPa, nu 0.22, rho 3900 kg/m^3, physics.md §5.2),
link law ``paper-3d`` (nu = 0.22 < 1/4: k_s > 0; no strain recovery: max-stress reads the
links' virial stress), ``max-stress`` failure (sigma_t 300 MPa at
the reference volume, Weibull m = 10, sigma_c 2.5 GPa), ``coulomb`` contact between fragments
(mu 0.3, ``steps_per_contact = 2``: quasi-static), a fixed ``rigid-wall-3d`` below (z = 0, mu
0.3) and a driven platen above (``velocity-3d`` on the top face, axially, ramped over
``ramp_transits`` axial transits H/c_0, then ``speed``).

The observables read a run file (xarray Dataset), as analysis/pcff.py does for 2D and
axisymmetry with the load along z (axis 2):

- nominal stress P / A0 (A0 = pi D^2 / 4, P = (dW/dt) / v_top from the boundary work W),
  nominal strain (top row displacement / H); peak: the largest stress up to the frame where
  5 % of the links are broken (pcff.failure_frame), with the quasi-static ratio max KE/U;
- the failure sequence (first breaks: time, mode, z/H, |cos| of the link to the load axis;
  mode counts before the peak and in total);
- the burst of the elastic energy (t10, t90, effective rate) and the energy partition from
  the elastic maximum to 5 D/c_L after t90, with its balance error;
- fragments (analysis/fragments.fragments: connected components of the intact links):
  count, volume-equivalent diameter (6 V / pi)^(1/3) of the reference volume, N(>s), the
  mass sum.
"""

from __future__ import annotations

import math

import attrs
import numpy as np
import xarray as xr

from ..models.failure.kernels import COMPRESSION, TENSION
from ..params import param
from . import pcff
from .fragments import fragments, size_distribution
from .pcff_scene import ALUMINA, REFERENCE_RADIUS, SIGMA_C, SIGMA_T

AXIS = 2  # the load axis z


@attrs.frozen
class PCFF3DConfig:
    """Parameters of one 3D PCFF run (SI units)."""

    diameter: float = param(5e-3, units="m", doc="specimen diameter D (height 2D)")
    section_radius: float = param(0.3e-3, units="m", doc="element radius R (FCC spacing "
                                  "sqrt(2) R)")
    speed: float = param(1.0, units="m/s", doc="upper platen speed after the ramp")
    friction: float = param(0.3, units="1", doc="platen (lower wall) and fragment friction")
    weibull_modulus: float = param(10.0, units="1", doc="Weibull modulus of link strengths")
    seed: int = param(0, doc="seed of the link strengths")
    tensile_strength: float = param(SIGMA_T, units="Pa", doc="characteristic link strength")
    compressive_strength: float = param(SIGMA_C, units="Pa", doc="element crushing stress")
    ramp_transits: float = param(8.0, units="1", doc="platen ramp time / (H / c_0)")
    end_strain: float = param(1.8, units="1", doc="run to this multiple of sigma_c / E")
    frame_interval: float = param(0.25e-6, units="s", doc="time between output frames")
    link_law: str = param("paper-3d", doc="link law", choices=("paper-3d", "mls-stress-3d"))

    @property
    def reference_volume(self) -> float:
        """[m^3] Weibull V0: the FCC cell 4 sqrt(2) R0^3 of the R0 = 180 um lattice (the 2D
        study's reference element radius), the same in every run."""
        return 4.0 * math.sqrt(2.0) * REFERENCE_RADIUS ** 3

    @property
    def height(self) -> float:
        """[m] H = 2 D"""
        return 2.0 * self.diameter

    @property
    def c0(self) -> float:
        """[m/s] bar wave speed sqrt(E / rho)"""
        return math.sqrt(ALUMINA["youngs_modulus"] / ALUMINA["density"])

    @property
    def ramp_time(self) -> float:
        """[s]"""
        return self.ramp_transits * self.height / self.c0

    @property
    def end_time(self) -> float:
        """[s] when the nominal strain reaches ``end_strain`` sigma_c / E (ramp as half)."""
        strain = self.end_strain * self.compressive_strength / ALUMINA["youngs_modulus"]
        return 0.5 * self.ramp_time + strain * self.height / self.speed


def pcff3d_scene(cfg: PCFF3DConfig = PCFF3DConfig(), name: str = "alumina_pcff_3d") -> dict:
    """The scene dict of ``cfg`` (module docstring)."""
    data = {
        "name": name,
        "description": f"alumina 3D cylinder D = {cfg.diameter * 1e3:g} mm, H = 2D, whole, "
                       f"compressed to post-compressive-failure fragmentation",
        "body": {"shape": "cylinder-3d", "radius": 0.5 * cfg.diameter, "length": cfg.height},
        "lattice": {"model": "fcc", "section_radius": cfg.section_radius},
        "material": dict(ALUMINA),
        "link_law": {"model": cfg.link_law},
        "failure": {"model": "max-stress", "tensile_strength": cfg.tensile_strength,
                    "compressive_strength": cfg.compressive_strength,
                    "weibull_modulus": cfg.weibull_modulus, "seed": cfg.seed,
                    "reference_volume": cfg.reference_volume},
        "contact": {"model": "coulomb", "friction": cfg.friction, "steps_per_contact": 2.0},
        "boundary": [
            {"model": "rigid-wall-3d", "axis": "z", "position": 0.0, "friction": cfg.friction,
             "end_offset": "reference"},
            {"model": "velocity-3d", "face": "top", "velocity": [0.0, 0.0, -cfg.speed],
             "components": ["z"], "ramp_time": cfg.ramp_time},
        ],
        "time": {"end": cfg.end_time},
        "output": {"interval": cfg.frame_interval, "fields": ["position", "velocity"]},
        "health": {"inversion": "off"},
    }
    if cfg.link_law == "mls-stress-3d":  # the stress-based law reads the recovered F
        data["strain_recovery"] = {"model": "least-squares-3d"}
    return data


# ----------------------------------------------------------------------------- run file
def specimen(ds: xr.Dataset) -> dict:
    """D, H [m], A0 [m^2], volume [m^3], E [Pa], nu, rho [kg/m^3], c_L [m/s], mass [kg]."""
    sc = pcff.scene_of(ds)
    body, mat = sc["body"], sc["material"]
    D, H = 2.0 * body["radius"], body["length"]
    E, nu, rho = mat["youngs_modulus"], mat["poisson_ratio"], mat["density"]
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    area = math.pi * D * D / 4.0
    return {"D": D, "H": H, "area": area, "volume": area * H, "E": E, "nu": nu, "rho": rho,
            "c_L": math.sqrt((lam + 2 * mu) / rho), "mass": float(ds["mass"].values.sum())}


def stress_strain(ds: xr.Dataset) -> dict:
    """Nominal curve: ``time`` [s], ``strain`` (shortening positive), ``stress`` [Pa]
    (compression positive) from the boundary work rate and the top row (module doc)."""
    sp = specimen(ds)
    t = np.asarray(ds["time"].values, dtype=float)
    X = np.asarray(ds["reference_position"].values)
    R = float(np.asarray(ds["section_radius"].values).min())
    top = np.flatnonzero(X[:, AXIS] > X[:, AXIS].max() - 0.5 * R)
    z = np.asarray(ds["position"].values[:, top, AXIS]).mean(axis=1)
    v = -np.asarray(ds["velocity"].values[:, top, AXIS]).mean(axis=1)
    dW = np.gradient(np.asarray(ds["energy_boundary_work"].values, dtype=float), t)
    with np.errstate(invalid="ignore", divide="ignore"):
        P = np.where(v > 1e-3 * abs(v[-1]), dW / v, np.nan)
    return {"time": t, "strain": (z[0] - z) / sp["H"], "stress": P / sp["area"]}


def failure_sequence(ds: xr.Dataset, peak_time: float, first: int = 10) -> dict:
    """First ``first`` breaks (time [s], mode, z/H of the link midpoint, |cos| of the link to
    the load axis z) and the mode counts before ``peak_time`` [s] and in total;
    ``first20_at_surface``: the fraction of the first 20 broken links that touch a surface
    cell (an element with fewer than 12 links); ``splitting_tension``: tension breaks of links
    at more than 53 degrees to the load axis (|cos| < 0.6; of the FCC <110> links, those in
    the xy plane (|cos| 0) and none of the 45-degree ones), the links an axial splitting crack
    cuts."""
    bt = np.asarray(ds["break_time"].values, dtype=float)
    mode = np.rint(np.asarray(ds["break_mode"].values)).astype(int)
    links = np.asarray(ds["link_elements"].values, dtype=np.int64)
    X = np.asarray(ds["reference_position"].values)
    H = specimen(ds)["H"]
    d = X[links[:, 1]] - X[links[:, 0]]
    cos = np.abs(d[:, AXIS]) / np.linalg.norm(d, axis=1)
    mid = 0.5 * (X[links[:, 0]] + X[links[:, 1]])
    broken = np.flatnonzero(np.isfinite(bt))
    order = broken[np.argsort(bt[broken], kind="stable")]
    name = {TENSION: "tension", COMPRESSION: "compression"}
    events = [(float(bt[j]), name.get(int(mode[j]), "?"), float(mid[j, AXIS] / H),
               float(cos[j])) for j in order[:first]]
    pre = broken[bt[broken] <= peak_time]
    # surface cells: elements with fewer than the bulk's 12 links (planar faces, curved side)
    star = np.bincount(links.ravel(), minlength=X.shape[0])
    at_surface = star[links[order[:20]]].min(axis=1) < 12 if order.size else np.zeros(0)
    return {"events": events, "first_mode": events[0][1] if events else "",
            "first20_at_surface": float(np.mean(at_surface)) if at_surface.size
            else float("nan"),
            "before_peak": {"tension": int(np.sum(mode[pre] == TENSION)),
                            "compression": int(np.sum(mode[pre] == COMPRESSION))},
            "total": {"tension": int(np.sum(mode[broken] == TENSION)),
                      "compression": int(np.sum(mode[broken] == COMPRESSION))},
            "splitting_tension": int(np.sum((mode[broken] == TENSION) & (cos[broken] < 0.6))),
            "links": int(links.shape[0])}


def burst(ds: xr.Dataset, settle_transits: float = 5.0) -> dict:
    """Elastic-energy burst as pcff.burst: from the maximum U_pk before the failure frame, t10
    and t90 (10 % and 90 % of the drop), the rate (eps_U(t10) - eps_U(t90)) / (t90 - t10) with
    eps_U = sqrt(2 U / (E V)), and the end frame ``settle_transits`` D/c_L after t90."""
    sp = specimen(ds)
    t = np.asarray(ds["time"].values, dtype=float)
    u = np.asarray(ds["energy_elastic"].values, dtype=float)
    i = int(np.argmax(u[: pcff.failure_frame(ds) + 1]))
    after = u[i:]
    drop = u[i] - after.min()
    i10 = i + int(np.argmax(after <= u[i] - 0.1 * drop))
    i90 = i + int(np.argmax(after <= u[i] - 0.9 * drop))
    dur = t[i90] - t[i10]
    eps = np.sqrt(2.0 * np.maximum(u, 0.0) / (sp["E"] * sp["volume"]))
    rate = (eps[i10] - eps[i90]) / dur if dur > 0 else float("nan")
    i_end = min(int(np.searchsorted(t, t[i90] + settle_transits * sp["D"] / sp["c_L"])),
                t.size - 1)
    return {"index": i, "index_end": i_end, "t_peak_elastic": float(t[i]),
            "drop_fraction": float(drop / u[i]) if u[i] > 0 else float("nan"),
            "t10": float(t[i10]), "t90": float(t[i90]), "duration": float(dur),
            "duration_D_over_cL": float(dur / (sp["D"] / sp["c_L"])), "rate": float(rate)}


def energy_partition(ds: xr.Dataset, start: int, end: int) -> dict:
    """Energy from frame ``start`` to ``end`` [J] as pcff.energy_partition: stored energy at
    the start, boundary work since, stored buckets at the end and increases of the dissipated
    ones, balance error (out - in) / in."""
    e = {k: np.asarray(ds[f"energy_{k}"].values, dtype=float)
         for k in pcff.BUCKETS if f"energy_{k}" in ds}
    W = np.asarray(ds["energy_boundary_work"].values, dtype=float)
    stored = ("elastic", "kinetic", "contact_potential", "boundary_potential")
    lost = ("fracture", "friction", "dissipated", "plastic_work")
    inp = sum(e[k][start] for k in stored if k in e)
    work = W[end] - W[start]
    out = {k: float(e[k][end]) for k in stored if k in e}
    out.update({k: float(e[k][end] - e[k][start]) for k in lost if k in e})
    return {"stored_at_start": float(inp), "work_since": float(work), "end": out,
            "balance_error": float((sum(out.values()) - inp - work) / (inp + work))}


def fragment_statistics(ds: xr.Dataset, time: int = -1, *, debris_elements: int = 2) -> dict:
    """Fragments at frame ``time`` (analysis/fragments.fragments: connected components of the
    intact links; size the volume-equivalent diameter (6 V / pi)^(1/3) of the fragment's
    reference volume [m]): count, mean, sd and mass-weighted mean size, debris (at most
    ``debris_elements`` elements) count and mass fraction, largest mass fraction, the mass sum
    and the specimen mass [kg], N(>s) (sizes, counts), the sizes and masses."""
    fr = fragments(ds, time)
    s = np.asarray(fr["size"].values, dtype=float)
    m = np.asarray(fr["mass"].values, dtype=float)
    debris = np.asarray(fr["elements"].values) <= debris_elements
    ss, nn = size_distribution(s)
    return {"count": int(s.size), "mean_size": float(s.mean()),
            "sd_size": float(s.std(ddof=1)) if s.size > 1 else 0.0,
            "mass_mean_size": float(np.sum(m * s) / m.sum()),
            "largest_mass_fraction": float(m.max() / m.sum()),
            "debris_count": int(debris.sum()),
            "debris_mass_fraction": float(m[debris].sum() / m.sum()),
            "non_debris_count": int((~debris).sum()),
            "non_debris_mean_size": float(s[~debris].mean()) if (~debris).any()
            else float("nan"),
            "mass_sum": float(m.sum()),
            "body_mass": float(np.asarray(ds["mass"].values, dtype=float).sum()),
            "n_greater": (ss, nn), "sizes": s, "masses": m}


def summary(ds: xr.Dataset, k_ic: float = 4e6) -> dict:
    """Every observable of a 3D PCFF run (nested dict; module doc)."""
    sp = specimen(ds)
    sc = pcff.scene_of(ds)
    c = stress_strain(ds)
    pk = pcff.peak(ds, c)
    b = burst(ds)
    th = pcff.theory_sizes(b["rate"], youngs_modulus=sp["E"], poisson_ratio=sp["nu"],
                           density=sp["rho"],
                           tensile_strength=sc["failure"]["tensile_strength"], k_ic=k_ic) \
        if np.isfinite(b["rate"]) and b["rate"] > 0 else {}
    return {"specimen": sp, "peak": pk, "sequence": failure_sequence(ds, pk["time"]),
            "burst": b, "energy": energy_partition(ds, b["index"], b["index_end"]),
            "fragments": fragment_statistics(ds, b["index_end"]),
            "fragments_final": fragment_statistics(ds, -1), "theory": th,
            "sigma_c": sc["failure"]["compressive_strength"],
            "run_balance_error": float(ds.attrs.get("summary_energy_balance_error", np.nan)),
            "final_strain": float(c["strain"][-1]), "final_stress": float(c["stress"][-1])}
