"""Streamed netCDF4 run files: each frame is appended and synced, so an interrupted run leaves a
readable file with the frames so far. Read back with :func:`open_run` as an xarray Dataset."""

from __future__ import annotations

import json
import sys

import attrs
import netCDF4
import numpy as np
import xarray as xr

from .. import __version__
from ..interfaces import ENERGY_BUCKETS
from ..models.strain.measures import strain_from_F
from .tomlwrite import dumps

STRAIN_COMPONENTS = {"axisymmetric": ("rr", "zz", "rz", "tt"),
                     "plane-strain": ("xx", "yy", "xy", "zz")}


def resolved_scene(scene) -> dict:
    """The scene with every default filled in, as plain TOML-able data."""

    def model_table(m, selector="model"):
        d = {selector: m.name}
        d.update({k: (list(v) if isinstance(v, tuple) else v)
                  for k, v in attrs.asdict(m, recurse=False).items()
                  if attrs.fields_dict(type(m))[k].init})
        return {k: v for k, v in d.items() if v is not None}

    def plain(obj):
        return {k: (list(v) if isinstance(v, tuple) else v)
                for k, v in attrs.asdict(obj, recurse=False).items()}

    out = {"name": scene.name, "description": scene.description,
           "allow_unstable": scene.allow_unstable, "plugins": list(scene.plugins),
           "body": model_table(scene.shape, "shape"), "lattice": model_table(scene.lattice),
           "material": model_table(scene.material), "link_law": model_table(scene.link_law)}
    for key in ("strain_recovery", "failure", "contact"):
        m = getattr(scene, key)
        if m is not None:
            out[key] = model_table(m)
    out.update({k: plain(getattr(scene, k)) for k in ("initial", "time", "output", "health")})
    if scene.boundary:
        out["boundary"] = [model_table(b) for b in scene.boundary]
    return out


class RunWriter:
    """Create the file, write the static part, append frames with :meth:`write_frame`."""

    def __init__(self, path, sim, *, extra_attrs: dict | None = None):
        import numba

        self.path = str(path)
        scene, lat, a = sim.scene, sim.lattice, sim.arrays
        self.fields = set(scene.output.fields)
        self.has_strain = "F" in a and "strain" in self.fields
        self.measure = scene.output.strain_measure
        ds = self.ds = netCDF4.Dataset(self.path, "w", format="NETCDF4")
        ds.createDimension("time", None)
        ds.createDimension("element", lat.n_elements)
        ds.createDimension("link", lat.n_links)
        ds.createDimension("axis", 2)
        ds.createDimension("pair", 2)
        self._var("axis", str, ("axis",), "1", "coordinate axis (label)")[:] = np.array(
            lat.axis_names, dtype=object)
        self._var("time", "f8", ("time",), "s", "simulation time")
        self._var("reference_position", "f8", ("element", "axis"), "m",
                  "element centre in the reference configuration")[:] = a["X"]
        self._var("section_radius", "f8", ("element",), "m",
                  "element section radius R")[:] = lat.section_radius
        self._var("volume", "f8", ("element",), "m3", "element (cell) volume")[:] = a["volume"]
        self._var("mass", "f8", ("element",), "kg", "element mass")[:] = a["mass"]
        self._var("link_elements", "i8", ("link", "pair"), "1",
                  "indices of the two elements of each link")[:] = lat.links
        if "position" in self.fields:
            self._var("position", "f8", ("time", "element", "axis"), "m", "element centre")
        if "velocity" in self.fields:
            self._var("velocity", "f8", ("time", "element", "axis"), "m/s", "element velocity")
        if "force" in self.fields:
            self._var("force", "f8", ("time", "element", "axis"), "N", "total force on element")
        self.model_fields = {k: v for k, v in sim.outputs.items() if k in self.fields}
        if self.has_strain or any(v[1] is None for v in self.model_fields.values()):
            comps = STRAIN_COMPONENTS[lat.space]
            ds.createDimension("component", len(comps))
            label = self._var("component", str, ("component",), "1", "tensor component (label)")
            label[:] = np.array(comps, dtype=object)
        if self.has_strain:
            self._var("strain", "f4", ("time", "element", "component"), "1",
                      f"recovered strain ({self.measure})")
            if "strain.flag" in a:
                self._var("strain_fallback", "i1", ("element",), "1",
                          "strain fit level: 0 as requested, 1 degraded (quadratic -> linear), "
                          "2 none (singular or badly conditioned)")[:] = a["strain.flag"]
        for name, (_, col, units, long_name) in self.model_fields.items():
            dims = ("time", "element") if col is not None else ("time", "element", "component")
            self._var(name, "f4", dims, units, long_name)
        for b in [*ENERGY_BUCKETS, "total"]:
            if b.startswith("spare"):
                continue
            self._var(f"energy_{b}", "f8", ("time",), "J", f"{b.replace('_', ' ')} energy")
        ds.setncattr("title", f"impactdem run: {scene.name}")
        ds.setncattr("scene_toml", dumps(resolved_scene(scene)))
        ds.setncattr("scene_source", scene.source)
        ds.setncattr("space", lat.space)
        ds.setncattr("plugins", json.dumps(sim.plugins.versions))
        ds.setncattr("impactdem_version", __version__)
        ds.setncattr("numba_version", numba.__version__)
        ds.setncattr("numpy_version", np.__version__)
        ds.setncattr("python_version", sys.version.split()[0])
        ds.setncattr("dt_s", sim.frame_plan()[2])  # the step run() uses
        ds.setncattr("dt_crit_s", sim.dt_crit)
        for k, v in (extra_attrs or {}).items():
            ds.setncattr(k, v)
        ds.sync()
        self.frame = 0

    def _var(self, name, dtype, dims, units, long_name):
        var = self.ds.createVariable(name, dtype, dims, zlib=False)
        if units:
            var.units = units
        var.long_name = long_name
        return var

    def write_frame(self, sim, energies: dict) -> None:
        k, a, ds = self.frame, sim.arrays, self.ds
        ds["time"][k] = sim.time
        if "position" in self.fields:
            ds["position"][k] = a["x"]
        if "velocity" in self.fields:
            ds["velocity"][k] = a["v"]
        if "force" in self.fields:
            ds["force"][k] = a["f"]
        if self.has_strain:
            ds["strain"][k] = strain_from_F(a["F"], self.measure)
        for name in self.model_fields:
            ds[name][k] = sim.output_field(name)
        for b, val in energies.items():
            ds[f"energy_{b}"][k] = val
        ds.sync()
        self.frame += 1

    def set_attrs(self, **kw) -> None:
        for k, v in kw.items():
            self.ds.setncattr(k, v if not isinstance(v, dict) else json.dumps(v))
        self.ds.sync()

    def close(self) -> None:
        if self.ds.isopen():
            self.ds.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def open_run(path, *, lazy: bool = False) -> xr.Dataset:
    """Open a run file as a labelled xarray Dataset (loaded into memory unless ``lazy``)."""
    return xr.open_dataset(path) if lazy else xr.load_dataset(path)
