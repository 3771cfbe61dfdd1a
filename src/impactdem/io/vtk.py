"""ParaView export: one ``.vtu`` per frame and a ``.pvd`` time collection (``impactdem export``).

Written with meshio from the run file alone. Every element field becomes point data (points =
element centres); links become line cells, with any per-link variable of the run file (dims
``("link",)`` such as ``break_time`` / ``break_mode``, or ``("time", "link")``) as cell data on
them, and ``link_intact`` (1/0 at the frame's time) when the file has ``break_time``.

Coordinates: a plane-strain section is placed at (x, y, 0); an axisymmetric section at (r, 0, z)
so that the z axis of ParaView is the axis of symmetry. With ``revolve = N`` an axisymmetric
section is revolved into N angular copies over 2 pi: points at (r cos t, r sin t, z), (r, z)
vectors rotated with them, and each link swept into a quad (the surface of revolution of the
link), which ParaView renders as the solid's surface. Tensor fields stay per component in their
own basis (rr, zz, rz, tt: cylindrical) as scalars ``name_rr`` etc.

Cell data of the vertex cells (one per element, so that isolated elements are drawn) are NaN for
link variables; ``cell_kind`` is 0 for element vertices and 1 for links (threshold on it).
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

import attrs
import numpy as np
import xarray as xr

from ..errors import SceneError


@attrs.frozen
class VTKOptions:
    """What to export. ``revolve``: angular copies for an axisymmetric run (0: the section only);
    ``stride``: every n-th frame; ``binary``: base64 appended data (ASCII otherwise)."""

    revolve: int = attrs.field(default=0, validator=attrs.validators.ge(0))
    stride: int = attrs.field(default=1, validator=attrs.validators.ge(1))
    binary: bool = True


def _element_fields(ds: xr.Dataset, k: int) -> dict[str, np.ndarray]:
    """Point data of frame ``k``: {name: (n,) scalar or (n, 2) section vector}."""
    out: dict[str, np.ndarray] = {}
    for name, var in ds.data_vars.items():
        dims = var.dims
        if "element" not in dims or name == "link_elements":
            continue
        if dims[0] == "time":
            arr, dims = var.values[k], dims[1:]
        else:
            arr = var.values
        if dims == ("element",):
            out[name] = np.asarray(arr, dtype=np.float64)
        elif dims == ("element", "axis"):
            out[name] = np.asarray(arr, dtype=np.float64)
        elif len(dims) == 2 and dims[0] == "element":
            labels = (ds[dims[1]].values if dims[1] in ds.coords
                      else range(arr.shape[1]))
            for j, lab in enumerate(labels):
                out[f"{name}_{lab}"] = np.asarray(arr[:, j], dtype=np.float64)
    return out


def _numeric(values: np.ndarray) -> np.ndarray:
    """Cell data must be numbers: categorical (string) link data become codes 0..n-1 in sorted
    order of their labels."""
    if values.dtype.kind in "fiub":
        return values.astype(np.float64)
    _, codes = np.unique(values.astype(str), return_inverse=True)
    return codes.astype(np.float64)


def _link_fields(ds: xr.Dataset, k: int, t: float) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for name, var in ds.data_vars.items():
        if name == "link_elements":
            continue
        if var.dims == ("link",):
            out[name] = _numeric(var.values)
        elif var.dims == ("time", "link"):
            out[name] = _numeric(var.values[k])
    if "break_time" in ds and ds["break_time"].dims == ("link",):
        bt = ds["break_time"].values.astype(np.float64)
        out["link_intact"] = (~(bt <= t)).astype(np.float64)  # NaN / inf: never broke
    return out


def _section_points(x: np.ndarray, axisymmetric: bool) -> np.ndarray:
    """(n, 2) section coordinates or vectors -> (n, 3): (r, 0, z) or (x, y, 0); a 3D run's
    (n, 3) as it is."""
    if x.shape[1] == 3:
        return np.asarray(x, dtype=np.float64)
    p = np.zeros((x.shape[0], 3))
    if axisymmetric:
        p[:, 0], p[:, 2] = x[:, 0], x[:, 1]
    else:
        p[:, :2] = x
    return p


def frame_mesh(ds: xr.Dataset, k: int, options: VTKOptions = VTKOptions()):
    """The meshio.Mesh of frame ``k`` of the run Dataset ``ds``."""
    import meshio

    axisymmetric = ds.attrs.get("space") == "axisymmetric"
    if options.revolve and not axisymmetric:
        raise SceneError("--revolve", "only an axisymmetric run can be revolved",
                         value=ds.attrs.get("space"))
    x = ds["position"].values[k] if "position" in ds else ds["reference_position"].values
    t = float(ds["time"].values[k])
    links = ds["link_elements"].values.astype(np.int64)
    n, m = x.shape[0], links.shape[0]
    pfields = _element_fields(ds, k)
    lfields = _link_fields(ds, k, t)
    if not options.revolve:
        points = _section_points(x, axisymmetric)
        pdata = {name: (_section_points(a, axisymmetric) if a.ndim == 2 else a)
                 for name, a in pfields.items()}
        cells = [("vertex", np.arange(n)[:, None]), ("line", links)]
        cdata = {name: [np.full(n, np.nan), a] for name, a in lfields.items()}
        cdata["cell_kind"] = [np.zeros(n), np.ones(m)]
        return meshio.Mesh(points, cells, point_data=pdata, cell_data=cdata)
    nt = options.revolve
    theta = 2.0 * math.pi * np.arange(nt) / nt
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]  # (nt, 1)

    def rotate(v):  # (n, 2) (r, z) -> (nt * n, 3)
        return np.stack([(c * v[:, 0]).ravel(), (s * v[:, 0]).ravel(),
                         np.tile(v[:, 1], nt)], axis=1)

    points = rotate(x)
    pdata = {name: (rotate(a) if a.ndim == 2 else np.tile(a, nt)) for name, a in pfields.items()}
    pdata["theta"] = np.repeat(theta, n)
    ring = np.arange(nt)[:, None] * n
    nxt = np.roll(np.arange(nt), -1)[:, None] * n
    i, j = links[:, 0][None, :], links[:, 1][None, :]
    quads = np.stack([ring + i, ring + j, nxt + j, nxt + i], axis=-1).reshape(-1, 4)
    cells = [("vertex", np.arange(nt * n)[:, None]), ("quad", quads)]
    cdata = {name: [np.full(nt * n, np.nan), np.tile(a, nt)] for name, a in lfields.items()}
    cdata["cell_kind"] = [np.zeros(nt * n), np.ones(nt * m)]
    return meshio.Mesh(points, cells, point_data=pdata, cell_data=cdata)


def write_pvd(path: Path, entries: list[tuple[float, str]]) -> None:
    """A ParaView time collection: ``entries`` = (time [s], file name relative to the .pvd)."""
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    lines += [f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(f)}/>'
              for t, f in entries]
    lines += ["  </Collection>", "</VTKFile>", ""]
    Path(path).write_text("\n".join(lines))


def export_vtk(run_path, out_dir, options: VTKOptions = VTKOptions()) -> Path:
    """Write ``out_dir/<stem>_<frame>.vtu`` for every ``stride``-th frame and
    ``out_dir/<stem>.pvd``; returns the .pvd path."""
    from .netcdf import RunFileError, open_run

    try:
        ds = open_run(run_path)
    except (OSError, ValueError, RunFileError) as e:
        raise SceneError("RUN", f"not a readable run file ({e})", value=str(run_path)) from e
    if "link_elements" not in ds or "time" not in ds.dims:
        raise SceneError("RUN", "not an impactdem run file (no link_elements / time)",
                         value=str(run_path))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = Path(run_path).stem
    frames = list(range(0, ds.sizes["time"], options.stride))
    if frames[-1] != ds.sizes["time"] - 1:
        frames.append(ds.sizes["time"] - 1)  # always the last frame
    entries = []
    for k in frames:
        name = f"{stem}_{k:04d}.vtu"
        mesh = frame_mesh(ds, k, options)
        mesh.write(out / name, file_format="vtu", binary=options.binary)
        entries.append((float(ds["time"].values[k]), name))
    pvd = out / f"{stem}.pvd"
    write_pvd(pvd, entries)
    return pvd


__all__ = ["VTKOptions", "export_vtk", "frame_mesh", "write_pvd"]
