"""Observables of a post-compressive-failure fragmentation (PCFF) run (issue 8), SI units.

Everything is read from a run file (xarray Dataset of ``impactdem run``) of the scene in
``analysis/pcff_scene.py``: a specimen of height H and diameter (plane strain: width) D on a
fixed wall, its opposite end row driven towards it (the top row, or the right column of a
plane-strain section loaded along x).

- **Nominal stress** sigma(t) = P / A0 with the platen load P the force of the specimen on the
  driven row (the sum of the ``force`` field over the row, along the load axis: links, contact;
  it is defined while the platen is held, route ``relax``), or in a run file without the force
  field P = (dW/dt) / v_top (W the boundary work, v_top the speed of the driven row; frames
  closer than 1e-3 of the final speed are NaN); A0 = D x thickness (plane strain) or pi D^2/4.
  **Nominal strain** = downward displacement
  of the driven row / H (it includes the wall's penalty compliance). **Peak**: the largest
  nominal stress before 5 % of the links are broken (:func:`failure_frame`).
- **Quasi-static check**: max of kinetic / elastic energy over the frames before the peak whose
  stress is above half the peak (below that the ratio is set by the ramp start, where the
  elastic energy is near zero); ``ke_over_elastic_intact``: the same over those frames before
  the first broken link (the loading alone, without the kinetic energy that early isolated
  breaks release); ``ke_over_elastic_at_events``: the largest KE/U at the frame before each
  failure event up to the failure frame (a cluster of breaks less than 3 D/c_L apart; the last
  one is the burst), i.e. the state every failure event starts from;
  ``ke_over_elastic_before_burst``: the max over the loading frames (above half the peak)
  before the burst's first break, and the time spent above 1e-3 there. The burst may start a
  frame before or a few frames after the force peak (its release waves need time to reach
  the platen), so "before the peak" is read as "before the burst".
- **Burst**: U(t) the elastic energy of the links; from its maximum U_pk at t_pk (before the
  failure frame), t10 and t90
  are the first frames at which U has lost 10 % and 90 % of its drop to the minimum after the
  peak; duration t90 - t10. Effective strain rate eps_dot = (eps_U(t10) - eps_U(t90)) / (t90 -
  t10) with eps_U = sqrt(2 U / (E V)) the energy-equivalent elastic strain (V the specimen volume).
- **Energy partition** from the frame of U_pk to the end of the burst (5 D/c_L after t90):
  changes of every energy bucket, the boundary work done since U_pk, and the balance error of
  that interval.
- **Fragments** (``impactdem.fragments`` at the end of the burst and at the last frame):
  count, mean and mass-weighted mean size (section size sqrt(4A/pi) in plane strain;
  sphere-equivalent ring volume in axisymmetry),
  three populations (debris: at most ``debris_elements`` elements, i.e. at the lattice scale;
  blocks: at least ``block_fraction`` of the specimen mass; medium: the rest), fits (Weibull by
  maximum likelihood, location 0; exponential = mean of the sizes; power law: least-squares slope
  of log N(>s) against log s over the fragments that are neither debris nor blocks, needing
  at least 4 distinct sizes).
- **Theory** (physics.md §5.4, 1D tensile fragmentation at constant rate): Grady, Glenn &
  Chudnovsky and Zhou-Molinari-Ramesh mean sizes.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from ..models.failure.kernels import COMPRESSION, TENSION
from .fragments import fragments, size_distribution


# ----------------------------------------------------------------------------- theory
def fracture_energy(k_ic: float, youngs_modulus: float, poisson_ratio: float) -> float:
    """Gamma = K_IC^2 (1 - nu^2) / E [J/m^2] (plane strain)."""
    return k_ic ** 2 * (1.0 - poisson_ratio ** 2) / youngs_modulus


def grady_size(gamma: float, density: float, rate: float) -> float:
    """Grady (1982): s = (24 Gamma / (rho eps_dot^2))^(1/3) [m]."""
    return (24.0 * gamma / (density * rate ** 2)) ** (1.0 / 3.0)


def glenn_chudnovsky_size(strength: float, youngs_modulus: float, density: float, k_ic: float,
                          rate: float) -> float:
    """Glenn & Chudnovsky (1986): s = 4 (alpha/3)^(1/2) sinh(phi/3), phi = asinh(beta
    (3/alpha)^(3/2)), alpha = 3 sigma^2 / (rho E eps_dot^2), beta = 3 K_IC^2 / (2 rho^2 c^2
    eps_dot^2), c = sqrt(E / rho) [m]."""
    c2 = youngs_modulus / density
    alpha = 3.0 * strength ** 2 / (density * youngs_modulus * rate ** 2)
    beta = 3.0 * k_ic ** 2 / (2.0 * density ** 2 * c2 * rate ** 2)
    phi = math.asinh(beta * (3.0 / alpha) ** 1.5)
    return 4.0 * math.sqrt(alpha / 3.0) * math.sinh(phi / 3.0)


def zmr_size(strength: float, youngs_modulus: float, density: float, gamma: float,
             rate: float) -> float:
    """Zhou, Molinari & Ramesh (2006): s/s0 = 4.5 / (1 + 4.5 (eps_dot/eps_dot0)^(2/3)),
    s0 = E Gamma / sigma^2, eps_dot0 = c sigma / (E s0), c = sqrt(E / rho) [m]."""
    c = math.sqrt(youngs_modulus / density)
    s0 = youngs_modulus * gamma / strength ** 2
    rate0 = c * strength / (youngs_modulus * s0)
    return s0 * 4.5 / (1.0 + 4.5 * (rate / rate0) ** (2.0 / 3.0))


def theory_sizes(rate: float, *, youngs_modulus: float, poisson_ratio: float, density: float,
                 tensile_strength: float, k_ic: float) -> dict:
    """The three predicted mean fragment sizes [m] at effective strain rate ``rate`` [1/s]."""
    gamma = fracture_energy(k_ic, youngs_modulus, poisson_ratio)
    return {"grady": grady_size(gamma, density, rate),
            "glenn_chudnovsky": glenn_chudnovsky_size(tensile_strength, youngs_modulus,
                                                      density, k_ic, rate),
            "zmr": zmr_size(tensile_strength, youngs_modulus, density, gamma, rate)}


# ----------------------------------------------------------------------------- run file
def scene_of(ds: xr.Dataset) -> dict:
    """The resolved scene of a run file (its ``scene_toml`` attribute) as a dict."""
    import tomllib

    return tomllib.loads(ds.attrs.get("scene_toml", ""))


#: boundary models that drive the platen row
DRIVEN = ("velocity", "controlled-velocity")


def _load_axis(scene: dict) -> int:
    """Index of the load axis: 0 when the driven face is ``right`` (plane strain along x),
    else 1 (y or z)."""
    for b in scene.get("boundary", []):
        if b.get("model") in DRIVEN and b.get("face") in ("right", "outer"):
            return 0
    return 1


def p_wave_speed(mat: dict) -> float:
    """c_L = sqrt((lambda + 2 mu) / rho) [m/s] of a scene's material table."""
    E, nu, rho = mat["youngs_modulus"], mat["poisson_ratio"], mat["density"]
    return math.sqrt(E * (1 - nu) / ((1 + nu) * (1 - 2 * nu)) / rho)


def event_gap(ds: xr.Dataset, transits: float = 3.0) -> float:
    """``transits`` x D / c_L [s], D the specimen's diameter (2 x the radius of a cylinder, the
    smaller side of a rectangle): breaks closer in time than this are one failure event."""
    sc = scene_of(ds)
    body = sc["body"]
    D = 2.0 * body["radius"] if "radius" in body else min(body["width"], body["height"])
    return transits * D / p_wave_speed(sc["material"])


def specimen(ds: xr.Dataset) -> dict:
    """Geometry and material of the run: D, H [m], cross-section A0 [m^2], volume [m^3],
    E [Pa], nu, rho [kg/m^3], c_L (P-wave speed, plane strain / 3D) [m/s], axisymmetric."""
    sc = scene_of(ds)
    body, mat = sc["body"], sc["material"]
    axisym = ds.attrs.get("space") == "axisymmetric"
    if axisym:
        D, H = 2.0 * body["radius"], body["length"]
        area = math.pi * D * D / 4.0
    elif _load_axis(sc) == 0:
        D, H = body["height"], body["width"]
        area = D * float(body.get("thickness", 1.0))
    else:
        D, H = body["width"], body["height"]
        area = D * float(body.get("thickness", 1.0))
    E, nu, rho = mat["youngs_modulus"], mat["poisson_ratio"], mat["density"]
    return {"D": D, "H": H, "area": area, "axis": _load_axis(sc), "volume": area * H, "E": E,
            "nu": nu, "rho": rho, "c_L": p_wave_speed(mat), "axisymmetric": axisym,
            "mass": float(ds["mass"].values.sum())}


def _driven(ds: xr.Dataset, axis: int) -> np.ndarray:
    """Elements of the driven end, as the ``velocity`` boundary's face selects them: loaded
    along the hexagonal lattice's columns (axis 1: y, or z in axisymmetry; face ``top``), the
    last element of every column, a face of two half-rows R apart (the top half-row alone
    holds half the platen force); otherwise the elements within R/2 of the largest reference
    coordinate (face ``right``: the last column; the 3D faces)."""
    X = np.asarray(ds["reference_position"].values)
    R = float(ds["section_radius"].values[0])
    if X.shape[1] == 2 and axis == 1:
        column = np.round(X[:, 0] / (0.5 * R)).astype(np.int64)
        order = np.lexsort((X[:, 1], column))
        last = np.r_[column[order][1:] != column[order][:-1], True]
        return np.sort(order[last])
    return np.flatnonzero(X[:, axis] > X[:, axis].max() - 0.5 * R)


def stress_strain(ds: xr.Dataset) -> dict:
    """Nominal curve: ``time`` [s], ``strain`` [1] (shortening positive), ``stress`` [Pa]
    (compression positive), from the driven row's force (or, in a run file without the force
    field, the boundary work rate) and its displacement (module doc)."""
    sp = specimen(ds)
    t = np.asarray(ds["time"].values, dtype=float)
    a = sp["axis"]
    top = _driven(ds, a)
    y = np.asarray(ds["position"].values[:, top, a]).mean(axis=1)
    if "force" in ds:
        P = np.asarray(ds["force"].values[:, top, a]).sum(axis=1)
    else:
        v = -np.asarray(ds["velocity"].values[:, top, a]).mean(axis=1)
        W = np.asarray(ds["energy_boundary_work"].values, dtype=float)
        dW = np.gradient(W, t)
        with np.errstate(invalid="ignore", divide="ignore"):
            P = np.where(v > 1e-3 * abs(v[-1]), dW / v, np.nan)
    return {"time": t, "strain": (y[0] - y) / sp["H"], "stress": P / sp["area"]}


def failure_frame(ds: xr.Dataset, fraction: float = 0.05) -> int:
    """First frame at which at least ``fraction`` of the links are broken (the last frame if
    never): the loading before it is the pre-peak branch."""
    bt = np.asarray(ds["break_time"].values, dtype=float)
    t = np.asarray(ds["time"].values, dtype=float)
    n = np.array([np.sum(bt <= tt) for tt in t])
    hit = np.flatnonzero(n >= fraction * max(bt.size, 1))
    return int(hit[0]) if hit.size else t.size - 1


def peak(ds: xr.Dataset, curve: dict | None = None, cluster_gap: float | None = None) -> dict:
    """Peak nominal stress [Pa] (the largest up to the failure frame), its time [s] and nominal
    strain, and the quasi-static ratios max KE/U over the loading frames above half the peak
    (before the peak, before the first break, before the burst) and at the start of each
    failure event (module doc; events: breaks less than ``cluster_gap`` [s], default
    :func:`event_gap`, 3 D/c_L, apart are one)."""
    c = curve or stress_strain(ds)
    cluster_gap = event_gap(ds) if cluster_gap is None else cluster_gap
    last = failure_frame(ds)
    s = np.nan_to_num(c["stress"], nan=-np.inf)
    i = int(np.argmax(s[: last + 1]))
    ke = np.asarray(ds["energy_kinetic"].values, dtype=float)
    u = np.asarray(ds["energy_elastic"].values, dtype=float)
    sel = np.arange(i)[s[:i] > 0.5 * s[i]]
    ratio = float(np.max(ke[sel] / u[sel])) if sel.size else float("nan")
    bt = np.asarray(ds["break_time"].values, dtype=float)
    first = np.nanmin(bt) if np.isfinite(bt).any() else np.inf
    intact = sel[c["time"][sel] < first]
    ratio_intact = float(np.max(ke[intact] / u[intact])) if intact.size else float("nan")
    # failure events up to the burst (clusters of breaks less than cluster_gap apart, up to the
    # failure frame; the last one is the burst, which may start just before or after the force
    # peak: its release waves need time to reach the platen), the state each starts from (the
    # frame before its first break) and the loading before the burst
    t = c["time"]
    brk = np.sort(bt[bt <= t[last]])
    starts = brk[np.r_[True, np.diff(brk) > cluster_gap]] if brk.size else brk
    t_burst = float(starts[-1]) if starts.size else float(t[i])
    loaded = s > 0.5 * s[i]
    before = np.searchsorted(t, starts) - 1
    before = before[(before >= 0) & loaded[np.maximum(before, 0)]]
    ratio_events = float(np.max(ke[before] / u[before])) if before.size else float("nan")
    pre_burst = np.flatnonzero(loaded & (t < t_burst))
    r = ke[pre_burst] / u[pre_burst]
    dt_frame = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    return {"stress": float(s[i]), "time": float(t[i]), "strain": float(c["strain"][i]),
            "ke_over_elastic": ratio, "ke_over_elastic_intact": ratio_intact,
            "ke_over_elastic_at_events": ratio_events, "events_to_burst": int(starts.size),
            "burst_start": t_burst,
            "ke_over_elastic_before_burst": float(r.max()) if r.size else float("nan"),
            "time_above_1e-3_before_burst": float(np.sum(r > 1e-3) * dt_frame),
            "index": i, "links_broken_at_peak": int(np.sum(bt <= t[i]))}


def failure_sequence(ds: xr.Dataset, first: int = 10) -> dict:
    """Break events: the first ``first`` (time [s], mode 'tension'/'compression', z/H of the
    link midpoint, |cos| of the link angle to the load axis), and the counts of each mode before
    the peak stress and in total. ``splitting_tension`` counts tension breaks of links at more
    than 53 degrees to the load axis (|cos| < 0.6): the links an axial (splitting) crack cuts
    most directly (the 90-degree links when the plane-strain section is loaded along x, the
    60-degree ones when it is loaded along its links)."""
    bt = np.asarray(ds["break_time"].values, dtype=float)
    bm = np.asarray(ds["break_mode"].values)
    links = np.asarray(ds["link_elements"].values, dtype=np.int64)
    X = np.asarray(ds["reference_position"].values)
    sp = specimen(ds)
    H, a = sp["H"], sp["axis"]
    d = X[links[:, 1]] - X[links[:, 0]]
    cos = np.abs(d[:, a]) / np.linalg.norm(d, axis=1)
    mid = 0.5 * (X[links[:, 0]] + X[links[:, 1]])
    broken = np.flatnonzero(np.isfinite(bt))
    order = broken[np.argsort(bt[broken], kind="stable")]
    name = {TENSION: "tension", COMPRESSION: "compression"}
    events = [(float(bt[j]), name.get(int(round(bm[j])), "?"), float(mid[j, a] / H),
               float(cos[j])) for j in order[:first]]
    t_pk = peak(ds)["time"]
    pre = broken[bt[broken] <= t_pk]
    mode = np.rint(bm).astype(int)
    return {"events": events,
            "first_time": float(bt[order[0]]) if order.size else float("nan"),
            "first_mode": events[0][1] if events else "",
            "before_peak": {"tension": int(np.sum(mode[pre] == TENSION)),
                            "compression": int(np.sum(mode[pre] == COMPRESSION))},
            "total": {"tension": int(np.sum(mode[broken] == TENSION)),
                      "compression": int(np.sum(mode[broken] == COMPRESSION))},
            "splitting_tension": int(np.sum((mode[broken] == TENSION) & (cos[broken] < 0.6))),
            "links": int(links.shape[0])}


def burst(ds: xr.Dataset, settle_transits: float = 5.0) -> dict:
    """Burst duration [s] (t90 - t10 of the elastic energy drop), in D/c_L, and the effective
    strain rate [1/s] (module doc); ``index_end`` / ``t_end``: the frame ``settle_transits``
    D/c_L after t90 (the end of the burst, where fragments and energies are read)."""
    sp = specimen(ds)
    t = np.asarray(ds["time"].values, dtype=float)
    u = np.asarray(ds["energy_elastic"].values, dtype=float)
    i = int(np.argmax(u[: failure_frame(ds) + 1]))
    after = u[i:]
    drop = u[i] - after.min()
    i10 = i + int(np.argmax(after <= u[i] - 0.1 * drop))
    i90 = i + int(np.argmax(after <= u[i] - 0.9 * drop))
    dur = t[i90] - t[i10]
    eps = np.sqrt(2.0 * np.maximum(u, 0.0) / (sp["E"] * sp["volume"]))
    rate = (eps[i10] - eps[i90]) / dur if dur > 0 else float("nan")
    t_end = t[i90] + settle_transits * sp["D"] / sp["c_L"]
    i_end = min(int(np.searchsorted(t, t_end)), t.size - 1)
    return {"index_end": i_end, "t_end": float(t[i_end]), "t_peak_elastic": float(t[i]),
            "elastic_peak": float(u[i]),
            "drop_fraction": float(drop / u[i]) if u[i] > 0 else float("nan"),
            "t10": float(t[i10]), "t90": float(t[i90]), "duration": float(dur),
            "duration_D_over_cL": float(dur / (sp["D"] / sp["c_L"])), "rate": float(rate),
            "index": i}


BUCKETS = ("elastic", "kinetic", "contact_potential", "boundary_potential", "fracture",
           "friction", "dissipated", "plastic_work")


def energy_partition(ds: xr.Dataset, start: int | None = None, end: int | None = None) -> dict:
    """Energy from frame ``start`` (default: the elastic maximum) to frame ``end`` (default: the
    end of the burst, :func:`burst`) [J]: the stored energy at ``start`` (elastic + kinetic +
    contact + wall), the boundary work since, each bucket at the end (stored ones) or its
    increase (dissipated ones), and the balance error (out - in) / in."""
    b = burst(ds)
    i = b["index"] if start is None else start
    j = b["index_end"] if end is None else end
    e = {k: np.asarray(ds[f"energy_{k}"].values, dtype=float)
         for k in BUCKETS if f"energy_{k}" in ds}
    W = np.asarray(ds["energy_boundary_work"].values, dtype=float)
    stored = ("elastic", "kinetic", "contact_potential", "boundary_potential")
    lost = ("fracture", "friction", "dissipated", "plastic_work")
    inp = sum(e[k][i] for k in stored if k in e)
    work = W[j] - W[i]
    out = {k: float(e[k][j]) for k in stored if k in e}
    out.update({k: float(e[k][j] - e[k][i]) for k in lost if k in e})
    total_out = sum(out.values())
    return {"start": i, "end_index": j, "stored_at_start": float(inp),
            "elastic_at_start": float(e["elastic"][i]), "work_since": float(work), "end": out,
            "balance_error": float((total_out - inp - work) / (inp + work))}


def fragment_statistics(ds: xr.Dataset, time: int = -1, *, debris_elements: int = 2,
                        block_fraction: float = 0.05) -> dict:
    """Fragment count, sizes [m], populations and fits at frame ``time`` (module doc)."""
    fr = fragments(ds, time)
    s = np.asarray(fr["size"].values, dtype=float)
    m = np.asarray(fr["mass"].values, dtype=float)
    n_el = np.asarray(fr["elements"].values)
    total = float(m.sum())
    debris = n_el <= debris_elements
    blocks = (m >= block_fraction * total) & ~debris
    medium = ~debris & ~blocks
    pops = {}
    for name, sel in (("blocks", blocks), ("medium", medium), ("debris", debris)):
        pops[name] = {"count": int(sel.sum()), "mass_fraction": float(m[sel].sum() / total),
                      "mean_size": float(s[sel].mean()) if sel.any() else float("nan")}
    fits = {"exponential_mean": float(s.mean())}
    if s.size >= 3 and np.ptp(s) > 0:
        from scipy.stats import weibull_min

        k, _, lam = weibull_min.fit(s, floc=0.0)
        fits.update(weibull_shape=float(k), weibull_scale=float(lam))
    else:
        fits.update(weibull_shape=float("nan"), weibull_scale=float("nan"))
    sm = np.sort(s[medium])
    fits["power_exponent"] = float("nan")
    if np.unique(sm).size >= 4:
        ss, nn = size_distribution(sm)
        slope = np.polyfit(np.log(ss), np.log(nn), 1)[0]
        fits["power_exponent"] = float(-slope)
    return {"count": int(s.size), "mean_size": float(s.mean()),
            "sd_size": float(s.std(ddof=1)) if s.size > 1 else 0.0,
            "mass_mean_size": float(np.sum(m * s) / total), "largest_mass_fraction":
            float(m.max() / total), "mass_sum": total, "body_mass": fr.attrs["body_mass_kg"],
            "populations": pops, "fits": fits, "sizes": s, "masses": m,
            "labels": np.asarray(fr["label"].values)}


def up_to_strain(ds: xr.Dataset, strain: float) -> xr.Dataset:
    """The run up to the first frame at which the nominal strain reaches ``strain`` (all of it
    if never), breaks after that frame undone (``break_time`` NaN, ``break_mode`` 0): runs that
    spent time with the platen held (route ``relax``) compared at the same platen travel."""
    eps = stress_strain(ds)["strain"]
    hit = np.flatnonzero(eps >= strain * (1.0 - 1e-9))
    k = int(hit[0]) if hit.size else eps.size - 1
    out = ds.isel(time=slice(0, k + 1)).copy()
    t_end = float(out["time"].values[-1])
    bt = np.asarray(out["break_time"].values, dtype=float).copy()
    late = bt > t_end
    bt[late] = np.nan
    bm = np.asarray(out["break_mode"].values).copy()
    bm[late] = 0
    out["break_time"] = (out["break_time"].dims, bt, out["break_time"].attrs)
    out["break_mode"] = (out["break_mode"].dims, bm, out["break_mode"].attrs)
    return out


def summary(ds: xr.Dataset, *, tensile_strength: float | None = None,
            k_ic: float = 4e6) -> dict:
    """Every scalar observable of a run (nested dict), theory sizes at the burst's rate."""
    sp = specimen(ds)
    sc = scene_of(ds)
    c = stress_strain(ds)
    pk = peak(ds, c)
    b = burst(ds)
    f = fragment_statistics(ds, b["index_end"])
    g = fragment_statistics(ds, -1)
    st = tensile_strength or sc["failure"]["tensile_strength"]
    th = theory_sizes(b["rate"], youngs_modulus=sp["E"], poisson_ratio=sp["nu"],
                      density=sp["rho"], tensile_strength=st, k_ic=k_ic) \
        if np.isfinite(b["rate"]) and b["rate"] > 0 else {}
    return {"specimen": sp, "peak": pk, "sequence": failure_sequence(ds), "burst": b,
            "energy": energy_partition(ds), "fragments": {k: v for k, v in f.items()
                                                          if k not in ("sizes", "masses",
                                                                       "labels")},
            "fragments_final": {k: v for k, v in g.items() if k not in ("sizes", "masses",
                                                                        "labels")},
            "theory": th, "sigma_c": sc["failure"]["compressive_strength"],
            "run_balance_error": float(ds.attrs.get("summary_energy_balance_error", np.nan)),
            "final_strain": float(c["strain"][-1])}
