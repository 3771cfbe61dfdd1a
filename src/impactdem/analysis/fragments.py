"""Fragments of a run: connected components of the intact links, with mass, size, centroid and
velocity of each (SI units).

A fragment is a maximal set of elements joined by intact links. An element with no intact link
is a fragment of its own. At frame time ``t`` a link is intact when its ``break_time`` is NaN or
later than ``t``; a run file without ``break_time`` (no failure model) has every link intact.

Equivalent sizes (both reported for every fragment):

- ``section_area`` A [m^2]: the summed cross-section cell areas of the fragment's elements, in
  the reference configuration. Plane strain: A_i = V_i / thickness (the ``thickness`` attribute
  of the file, else ``body.thickness`` of the resolved scene, else 1 m). Axisymmetric:
  A_i = V_i / (2 pi r_i) with r_i the reference radius (Pappus: this is the cell area).
- ``section_size`` sqrt(4 A / pi) [m]: the diameter of the circle of the same section area.
- ``size`` [m]: plane strain, the section size (a fragment is a prism through the thickness);
  axisymmetric, a fragment is a set of rings, so the diameter of the sphere of the same
  volume, (6 V / pi)^(1/3); 3D (FCC lattice, ``space = "3d"``), the same volume-equivalent
  sphere diameter (6 V / pi)^(1/3) of the fragment's reference volume V = sum V_i (the fragment
  is a solid; no section is defined, so ``section_area`` and ``section_size`` are NaN).

Centroid and velocity are mass-weighted means of the element centres and velocities in the
modelled plane, (r, z) or (x, y), or in space (x, y, z) for a 3D run, where they are the
fragment's centre of mass and its momentum over its mass. In axisymmetry this is the centroid of
the fragment's section weighted by ring mass, not the 3D centre of mass (which lies on the
axis), and the r component of the velocity is the mean radial speed, not a momentum. A 3D model
cut by symmetry planes (a quarter bar) reports the fragments of the modelled part: a fragment
that touches a plane is the modelled part of a fragment of the whole body.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import xarray as xr
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


def fragment_labels(n_elements: int, links: np.ndarray, intact: np.ndarray) -> np.ndarray:
    """Fragment label (n_elements,) int64 of every element: the connected components of the
    graph whose edges are the intact links.

    Labels are 0..k-1, numbered in the order of the smallest element index of each component
    (element 0 is always in fragment 0), so the result does not depend on the link order.
    ``links`` is (m, 2) int64, ``intact`` (m,) bool.
    """
    links = np.asarray(links, dtype=np.int64).reshape(-1, 2)
    intact = np.asarray(intact, dtype=bool).reshape(-1)
    if intact.shape[0] != links.shape[0]:
        raise ValueError(f"intact has {intact.shape[0]} entries for {links.shape[0]} links")
    if n_elements == 0:
        return np.zeros(0, dtype=np.int64)
    if links.size and (links.min() < 0 or links.max() >= n_elements):
        raise ValueError(f"link element indices must lie in [0, {n_elements})")
    e = links[intact]
    graph = coo_matrix((np.ones(e.shape[0], dtype=np.int8), (e[:, 0], e[:, 1])),
                       shape=(n_elements, n_elements)).tocsr()
    _, raw = connected_components(graph, directed=False)
    # first element of each raw label, then rank the labels by it
    _, first = np.unique(raw, return_index=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return rank[raw].astype(np.int64)


def intact_links(ds: xr.Dataset, t: float) -> np.ndarray:
    """(n_links,) bool: links not broken by time ``t`` [s] (all, without ``break_time``)."""
    n_links = ds.sizes.get("link", 0)
    if "break_time" not in ds:
        return np.ones(n_links, dtype=bool)
    bt = np.asarray(ds["break_time"].values, dtype=float)
    return np.isnan(bt) | (bt > t)


def _thickness(ds: xr.Dataset) -> float:
    if "thickness" in ds.attrs:
        return float(ds.attrs["thickness"])
    text = ds.attrs.get("scene_toml")
    if text:
        try:
            body = tomllib.loads(str(text)).get("body", {})
        except tomllib.TOMLDecodeError:
            body = {}
        if "thickness" in body:
            return float(body["thickness"])
    return 1.0


def _require(ds: xr.Dataset, *names: str) -> None:
    missing = [n for n in names if n not in ds]
    if missing:
        raise ValueError(f"the run file has no {', '.join(map(repr, missing))} "
                         f"(needed for fragments; position and velocity come from "
                         f"output.fields)")


def fragments(ds: xr.Dataset, time: int = -1) -> xr.Dataset:
    """One row per fragment (dimension ``fragment``) at frame ``time`` of a run.

    ``time`` is a frame *index* into ``ds.time`` (not a time in s); negative values count from
    the last frame (-1, the default, is the last). Returns the variables ``mass`` [kg],
    ``elements`` (element count), ``volume`` [m^3], ``section_area`` [m^2], ``size`` and
    ``section_size`` [m] (see the module docstring for their definitions), ``centroid`` and
    ``velocity`` (fragment, axis) [m, m/s], mass-weighted means; plus ``label`` (element) the
    fragment of every element. Fragments are numbered by their smallest element index.
    """
    _require(ds, "link_elements", "mass", "volume", "position", "velocity")
    n_frames = ds.sizes["time"]
    if not -n_frames <= time < n_frames:
        raise IndexError(f"time index {time} is out of range for {n_frames} frames "
                         f"(allowed: {-n_frames} .. {n_frames - 1})")
    t = float(ds["time"].values[time])
    mass = np.asarray(ds["mass"].values, dtype=float)
    volume = np.asarray(ds["volume"].values, dtype=float)
    n = mass.shape[0]
    links = np.asarray(ds["link_elements"].values, dtype=np.int64).reshape(-1, 2)
    labels = fragment_labels(n, links, intact_links(ds, t))
    k = int(labels.max()) + 1 if n else 0
    x = np.asarray(ds["position"].isel(time=time).values, dtype=float)
    v = np.asarray(ds["velocity"].isel(time=time).values, dtype=float)
    space = ds.attrs.get("space")
    axisym = space == "axisymmetric"
    solid = axisym or space == "3d"  # size: the volume-equivalent sphere diameter
    if axisym:
        ref = (ds["reference_position"].values if "reference_position" in ds
               else ds["position"].isel(time=0).values)
        area = volume / (2.0 * math.pi * np.asarray(ref, dtype=float)[:, 0])
    elif space == "3d":
        area = np.full(n, np.nan)  # no section of a 3D fragment
    else:
        area = volume / _thickness(ds)
    m_f = np.bincount(labels, weights=mass, minlength=k)
    v_f = np.bincount(labels, weights=volume, minlength=k)
    a_f = np.bincount(labels, weights=area, minlength=k)
    count = np.bincount(labels, minlength=k).astype(np.int64)
    d = x.shape[1]
    centroid = np.empty((k, d))
    velocity = np.empty((k, d))
    for c in range(d):
        centroid[:, c] = np.bincount(labels, weights=mass * x[:, c], minlength=k) / m_f
        velocity[:, c] = np.bincount(labels, weights=mass * v[:, c], minlength=k) / m_f
    section_size = np.sqrt(4.0 * a_f / math.pi)
    size = np.cbrt(6.0 * v_f / math.pi) if solid else section_size
    axis = ds["axis"].values if "axis" in ds.coords or "axis" in ds else np.arange(d)
    frag = np.arange(k)
    out = xr.Dataset(
        {
            "mass": ("fragment", m_f, {"units": "kg", "long_name": "fragment mass"}),
            "elements": ("fragment", count, {"units": "1", "long_name": "element count"}),
            "volume": ("fragment", v_f, {"units": "m3", "long_name": "fragment volume"}),
            "section_area": ("fragment", a_f, {
                "units": "m2", "long_name": "summed reference cross-section cell area (NaN "
                                            "in 3D)"}),
            "size": ("fragment", size, {
                "units": "m", "long_name": "equivalent size: (6V/pi)^(1/3) (axisymmetric, 3D) "
                                           "or sqrt(4A/pi) (plane strain)"}),
            "section_size": ("fragment", section_size, {
                "units": "m", "long_name": "equivalent section size sqrt(4A/pi) (NaN in 3D)"}),
            "centroid": (("fragment", "axis"), centroid, {
                "units": "m", "long_name": "mass-weighted mean element centre"}),
            "velocity": (("fragment", "axis"), velocity, {
                "units": "m/s", "long_name": "mass-weighted mean element velocity"}),
            "label": ("element", labels, {"units": "1", "long_name": "fragment of each element"}),
        },
        coords={"fragment": frag, "axis": axis},
        attrs={"time_s": t, "time_index": int(time % n_frames), "space": ds.attrs.get("space", ""),
               "body_mass_kg": float(mass.sum())},
    )
    return out


def size_distribution(sizes) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative size distribution: ``(s, N)`` with ``s`` the sizes sorted in decreasing order
    and ``N[i]`` the number of fragments of size >= ``s[i]`` (the usual N(>s) of fragmentation
    studies, ties counted together), so N runs from the count of the largest size up to the
    number of fragments."""
    s = np.sort(np.asarray(sizes, dtype=float).ravel())[::-1]
    # number of entries >= s[i] in the decreasing array: position of the last equal entry + 1
    asc = s[::-1]
    n = asc.size - np.searchsorted(asc, s, side="left")
    return s, n.astype(np.int64)
