"""The fragmentation figure of a run with broken links (``impactdem plot RUN.nc``), like Fig. 4
of the paper: the section at four stages (peak; end of the first burst; the largest stress after
it; last frame) coloured by fragment (elements of debris fragments, at most 2 elements, in grey;
broken links as black ticks at their midpoints), the nominal stress-strain curve with the four
stages marked, and the cumulative fragment-size distribution N(>s) at the last frame on log axes
with the exponential and Weibull fits and the Grady, Glenn-Chudnovsky and Zhou-Molinari-Ramesh
sizes at the first burst's effective strain rate (analysis/pcff.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_pcff(ds, out) -> Path:
    """Write the figure of run ``ds`` (an open Dataset) to the PNG ``out``; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection

    from .analysis import pcff
    from .analysis.fragments import fragments, size_distribution

    out = Path(out)
    curve = pcff.stress_strain(ds)
    pk = pcff.peak(ds, curve)
    b = pcff.burst(ds)
    t = np.asarray(ds["time"].values, dtype=float)
    after = np.nan_to_num(curve["stress"][b["index_end"]:], nan=-np.inf)
    second = b["index_end"] + int(np.argmax(after))
    stages = [("peak", pk["index"]), ("end of the first burst", b["index_end"]),
              ("largest stress after it", second), ("last frame", t.size - 1)]
    links = np.asarray(ds["link_elements"].values, dtype=np.int64)
    bt = np.asarray(ds["break_time"].values, dtype=float)
    R = float(ds["section_radius"].values[0])
    mm = 1e3
    fig = plt.figure(figsize=(14, 8.5))
    grid = fig.add_gridspec(2, 4, height_ratios=[1.25, 1])
    cmap = plt.get_cmap("tab20")
    for k, (label, i) in enumerate(stages):
        ax = fig.add_subplot(grid[0, k])
        fr = fragments(ds, i)
        lab = np.asarray(fr["label"].values)
        n_el = np.asarray(fr["elements"].values)[lab]
        colours = np.where(n_el[:, None] <= 2, np.array([[0.6, 0.6, 0.6, 1.0]]),
                           cmap(lab % 20))
        x = np.asarray(ds["position"].values[i])
        coll = EllipseCollection(2 * R * mm, 2 * R * mm, 0.0, units="xy",
                                 offsets=x * mm, transOffset=ax.transData,
                                 facecolors=colours, edgecolors="none")
        ax.add_collection(coll)
        gone = np.flatnonzero(bt <= t[i])
        mid = 0.5 * (x[links[gone, 0]] + x[links[gone, 1]]) * mm
        ax.plot(mid[:, 0], mid[:, 1], "k.", ms=1.5)
        ax.set_aspect("equal")
        ax.autoscale_view()
        a0, a1 = (str(v) for v in ds["axis"].values)
        ax.set_xlabel(f"{a0} [mm]")
        if k == 0:
            ax.set_ylabel(f"{a1} [mm]")
        ax.set_title(f"{label}\nt = {t[i] * 1e6:.2f} us, {fr.sizes['fragment']} fragments, "
                     f"{gone.size} links broken", fontsize=8)
    ax = fig.add_subplot(grid[1, :2])
    ax.plot(curve["strain"] * 1e3, curve["stress"] / 1e6, "k-", lw=1)
    for label, i in stages:
        ax.plot(curve["strain"][i] * 1e3, curve["stress"][i] / 1e6, "o", label=label)
    ax.axhline(pcff.scene_of(ds)["failure"]["compressive_strength"] / 1e6, color="r", ls=":",
               label="sigma_c (element criterion)")
    ax.set_xlabel("nominal strain [1e-3]")
    ax.set_ylabel("nominal stress [MPa]")
    ax.set_title(f"peak {pk['stress'] / 1e6:.0f} MPa; max KE/U before it "
                 f"{pk['ke_over_elastic']:.1e}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax = fig.add_subplot(grid[1, 2:])
    f = pcff.fragment_statistics(ds, -1)
    s, n = size_distribution(f["sizes"])
    ax.loglog(s * mm, n, "ko", ms=3, label=f"DEM, {f['count']} fragments")
    grid_s = np.geomspace(max(s.min(), 1e-7), s.max(), 100)
    mean = f["fits"]["exponential_mean"]
    ax.loglog(grid_s * mm, f["count"] * np.exp(-grid_s / mean), "b--", lw=1,
              label=f"exponential, mean {mean * mm:.3f} mm")
    k_w, lam = f["fits"]["weibull_shape"], f["fits"]["weibull_scale"]
    if np.isfinite(k_w):
        ax.loglog(grid_s * mm, f["count"] * np.exp(-(grid_s / lam) ** k_w), "g-.", lw=1,
                  label=f"Weibull, shape {k_w:.2f}")
    sp = pcff.specimen(ds)
    if np.isfinite(b["rate"]) and b["rate"] > 0:
        th = pcff.theory_sizes(b["rate"], youngs_modulus=sp["E"], poisson_ratio=sp["nu"],
                               density=sp["rho"],
                               tensile_strength=pcff.scene_of(ds)["failure"]["tensile_strength"],
                               k_ic=4e6)
        for (name, v), c in zip(th.items(), ("r", "m", "c"), strict=True):
            ax.axvline(v * mm, color=c, ls=":", label=f"{name} {v * mm:.3f} mm")
    ax.set_ylim(0.5, 2.0 * f["count"])
    ax.set_xlabel("fragment size s [mm]")
    ax.set_ylabel("N(>= s)")
    ax.set_title(f"last frame; theory (K_IC 4 MPa m^0.5) at the first burst's strain rate "
                 f"{b['rate']:.3g} 1/s", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.suptitle(f"{ds.attrs.get('title', '')}", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
