"""Streamed netCDF4 run files: each frame is appended and synced, so an interrupted run leaves a
readable file with the frames so far. Read back with :func:`open_run` as an xarray Dataset.

The file is self-describing (CF-1.10 and UGRID-1.0 conventions, see docs/validation.md
"Reliability"): ``Conventions``, ``history`` (the command line), ``date_created``, the project
version and git commit; ``time`` is the CF time coordinate (``standard_name = "time"``,
``axis = "T"``, units ``s`` of simulated time); the lattice is a UGRID 1-D mesh ``mesh`` whose
nodes are the elements and whose edges are the links (``link_elements``, ``start_index = 0``).
The global attribute ``status`` says how the run ended: ``running`` while it is written (a run
killed with SIGKILL leaves ``running`` in the file, and :func:`open_run` reports ``killed`` when
no live writer holds the file's lock), then ``complete``, ``interrupted`` (SIGINT), ``terminated``
(SIGTERM) or ``stopped: <reason>``.

Reading while a run writes: the writer does not take HDF5's own file lock (it sets
``HDF5_USE_FILE_LOCKING=FALSE`` before netCDF4 is imported, unless the variable is already set;
:mod:`impactdem.io.outpath` keeps a second writer out instead), so :func:`open_run`, xarray and
``ncdump`` can open the file at any time. A frame is complete once its ``time`` is written (it is
written last, then the file is synced); :func:`open_run` drops a trailing frame whose time is
still missing and retries a read that races a sync.
"""

from __future__ import annotations

import os

os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")  # before HDF5 is initialised

import json  # noqa: E402
import sys  # noqa: E402
import time as _time  # noqa: E402

import attrs  # noqa: E402
import netCDF4  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from .. import __version__  # noqa: E402
from ..errors import ImpactDEMError, SceneError  # noqa: E402
from ..models.strain.measures import strain_from_F  # noqa: E402
from ..models.strain.measures3d import strain3_from_F  # noqa: E402
from .provenance import provenance  # noqa: E402
from .tomlwrite import dumps  # noqa: E402

STRAIN_COMPONENTS = {"axisymmetric": ("rr", "zz", "rz", "tt"),
                     "plane-strain": ("xx", "yy", "xy", "zz"),
                     "3d": ("xx", "yy", "zz", "xy", "yz", "xz")}  # models/strain/measures3d.py
#: Per-element fields the writer itself provides: name -> (units, long_name).
CORE_FIELDS = {"position": ("m", "element centre"), "velocity": ("m/s", "element velocity"),
               "force": ("N", "total force on element")}
#: Fields that some models provide (a scene without them says so instead of failing).
MODEL_FIELDS_ELSEWHERE = ("strain", "plastic_strain", "stress")
CONVENTIONS = "CF-1.10 UGRID-1.0"


def plan_fields(sim) -> tuple[list[str], list[str]]:
    """(fields this scene writes, notes on requested fields it cannot write).

    Raises SceneError for a name that no model knows, listing what this scene can write."""
    requested = list(dict.fromkeys(sim.scene.output.fields))
    # fields a model kind always writes when present (failure: damage, fragment, free, ...)
    requested += [k for k in getattr(sim, "always_outputs", ()) if k not in requested]
    can = dict.fromkeys(CORE_FIELDS)
    if "F" in sim.arrays:
        can["strain"] = None
    can.update(dict.fromkeys(sim.outputs))
    can.update(dict.fromkeys(getattr(sim, "link_outputs", {})))
    missing = []
    for name in requested:
        if name in can:
            continue
        if name not in MODEL_FIELDS_ELSEWHERE:
            raise SceneError("output.fields", "unknown output field", value=name,
                             allowed=list(can))
        missing.append(name)
    notes, scene = [], sim.scene
    if "strain" in missing:
        notes.append(f"output.fields: not writing strain (no model of this {sim.lattice.space} "
                     f"scene computes a deformation gradient: link law "
                     f"{scene.link_law.name!r}, no strain recovery)")
    other = [m for m in missing if m != "strain"]
    if other:
        notes.append(f"output.fields: not writing {', '.join(other)} (no model of this scene "
                     f"declares {'it' if len(other) == 1 else 'them'}: material "
                     f"{scene.material.name!r}, link law {scene.link_law.name!r})")
    return [n for n in requested if n in can], notes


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


class RunFileError(ImpactDEMError):
    """A file that cannot be read as an impactdem run file. Exit status 2."""

    exit_code = 2


class RunWriter:
    """Create the file, write the static part (status ``running``), append frames with
    :meth:`write_frame`, and :meth:`finish` with the final status."""

    def __init__(self, path, sim, *, extra_attrs: dict | None = None):
        import numba

        self.path = str(path)
        scene, lat, a = sim.scene, sim.lattice, sim.arrays
        fields, self.notes = plan_fields(sim)
        self.fields = set(fields)
        self.has_strain = "F" in a and "strain" in self.fields
        self.measure = scene.output.strain_measure
        self.link_outputs = dict(getattr(sim, "link_outputs", {}) or {})
        self.energy_names = list(sim.energies())
        self.last_energies: dict[str, float] = {}
        # the static part goes to a hidden file that is renamed into place once complete, so
        # the run file, whenever it exists, is a readable run file (even after SIGKILL)
        final = os.path.abspath(self.path)
        part = os.path.join(os.path.dirname(final),
                            f".{os.path.basename(final)}.{os.getpid()}.part")
        _remove_stale_parts(final)
        ds = self.ds = netCDF4.Dataset(part, "w", format="NETCDF4")
        ds.createDimension("time", None)
        ds.createDimension("element", lat.n_elements)
        ds.createDimension("link", lat.n_links)
        ds.createDimension("axis", a["X"].shape[1])
        ds.createDimension("pair", 2)
        self._mesh(lat, a)
        t = self._var("time", "f8", ("time",), "s", "simulation time", fill_value=np.nan)
        t.standard_name, t.axis = "time", "T"
        t.comment = ("elapsed simulated time since the start of the run (no calendar); "
                     "NaN marks a frame that is still being written")
        self._var("reference_position", "f8", ("element", "axis"), "m",
                  "element centre in the reference configuration", node=True)[:] = a["X"]
        self._var("section_radius", "f8", ("element",), "m",
                  "element section radius R", node=True)[:] = lat.radii()
        self._var("volume", "f8", ("element",), "m3", "element (cell) volume",
                  node=True)[:] = a["volume"]
        self._var("mass", "f8", ("element",), "kg", "element mass", node=True)[:] = a["mass"]
        for name, (units, long_name) in CORE_FIELDS.items():
            if name in self.fields:
                self._var(name, "f8", ("time", "element", "axis"), units, long_name, node=True)
        self.model_fields = {k: v for k, v in sim.outputs.items() if k in self.fields}
        # a field is per element (one value) when it names a column or a 1-D array, a tensor
        # (one value per component) otherwise
        self.scalar_fields = {k for k, v in self.model_fields.items()
                              if v[1] is not None or sim.arrays[v[0]].ndim == 1}
        if self.has_strain or any(k not in self.scalar_fields for k in self.model_fields):
            comps = STRAIN_COMPONENTS[lat.space]
            ds.createDimension("component", len(comps))
            label = self._var("component", str, ("component",), "1", "tensor component (label)")
            label[:] = np.array(comps, dtype=object)
        if self.has_strain:
            self._var("strain", "f4", ("time", "element", "component"), "1",
                      f"recovered strain ({self.measure})", node=True)
            if "strain.flag" in a:
                self._var("strain_fallback", "i1", ("element",), "1",
                          "strain fit level: 0 as requested, 1 degraded (quadratic -> linear), "
                          "2 none (singular or badly conditioned)", node=True)[:] = a["strain.flag"]
        for name, (_, _col, units, long_name) in self.model_fields.items():
            dims = ("time", "element") if name in self.scalar_fields else \
                ("time", "element", "component")
            self._var(name, "f4", dims, units, long_name, node=True)
        for name, (units, long_name) in self.link_outputs.items():
            var = self._var(name, "f8", ("link",), units, long_name)
            var.mesh, var.location = "mesh", "edge"
            var.comment = "value at the latest frame (overwritten at every frame)"
        for b in self.energy_names:
            self._var(f"energy_{b}", "f8", ("time",), "J", f"{b.replace('_', ' ')} energy")
        attrs_ = {"Conventions": CONVENTIONS, "title": f"impactdem run: {scene.name}",
                  "references": "docs/theory.md of the impactdem project",
                  "status": "running", "writer_pid": os.getpid()}
        attrs_.update(provenance())
        attrs_.update({
            "scene_toml": dumps(resolved_scene(scene)), "scene_source": scene.source,
            "space": lat.space, "plugins": json.dumps(sim.plugins.versions),
            "impactdem_version": __version__, "numba_version": numba.__version__,
            "numpy_version": np.__version__, "python_version": sys.version.split()[0],
            "dt_s": sim.frame_plan()[2],  # the step run() uses
            "dt_crit_s": sim.dt_crit})
        attrs_.update(extra_attrs or {})
        for k, v in attrs_.items():
            if v == "":
                continue
            ds.setncattr(k, v if not isinstance(v, dict) else json.dumps(v))
        ds.close()
        os.replace(part, final)
        self.ds = netCDF4.Dataset(final, "a")
        self.frame = 0

    @classmethod
    def reopen(cls, path, sim, frame: int) -> RunWriter:
        """Continue an existing run file at frame index ``frame`` (a restart): the static part
        stays, frames from ``frame`` on are overwritten, the status is ``running`` again."""
        self = cls.__new__(cls)
        self.path = str(path)
        fields, self.notes = plan_fields(sim)
        self.fields = set(fields)
        self.has_strain = "F" in sim.arrays and "strain" in self.fields
        self.measure = sim.scene.output.strain_measure
        self.link_outputs = dict(getattr(sim, "link_outputs", {}) or {})
        self.energy_names = list(sim.energies())
        self.last_energies = {}
        self.model_fields = {k: v for k, v in sim.outputs.items() if k in self.fields}
        self.scalar_fields = {k for k, v in self.model_fields.items()
                              if v[1] is not None or sim.arrays[v[0]].ndim == 1}
        self.ds = netCDF4.Dataset(self.path, "a")
        missing = [n for n in ("time", *(f for f in self.fields if f in CORE_FIELDS))
                   if n not in self.ds.variables]
        if missing or self.ds.dimensions["element"].size != sim.lattice.n_elements:
            self.ds.close()
            raise RunFileError(f"{path}: not the run file of this scene (missing {missing} or "
                               f"another element count)")
        n = self.ds.dimensions["time"].size
        if n > frame:  # frames written after the checkpoint: they will be written again
            self.ds["time"][frame:n] = np.nan
        self.frame = frame
        self.set_attrs(status="running", writer_pid=os.getpid(),
                       restarts=int(getattr(self.ds, "restarts", 0)) + 1)
        return self

    def _mesh(self, lat, a) -> None:
        """UGRID-1.0 1-D mesh topology: nodes = elements, edges = links."""
        ds = self.ds
        axis = self._var("axis", str, ("axis",), "1", "coordinate axis (label)")
        axis[:] = np.array(lat.axis_names, dtype=object)
        coords = []
        for k, name in enumerate(lat.axis_names):
            v = self._var(f"element_{name}", "f8", ("element",), "m",
                          f"reference {name} of the element centre (mesh node coordinate)")
            v[:] = a["X"][:, k]
            coords.append(f"element_{name}")
        mesh = ds.createVariable("mesh", "i4", ())
        mesh.cf_role = "mesh_topology"
        mesh.long_name = "lattice: elements as nodes, links as edges"
        mesh.topology_dimension = np.int32(1)
        mesh.node_coordinates = " ".join(coords)
        mesh.node_dimension = "element"
        mesh.edge_node_connectivity = "link_elements"
        mesh.edge_dimension = "link"
        mesh[...] = 0  # a container variable; the value carries no meaning
        links = self._var("link_elements", "i8", ("link", "pair"), "1",
                          "indices of the two elements of each link")
        links.cf_role = "edge_node_connectivity"
        links.start_index = np.int64(0)
        links[:] = lat.links

    def _var(self, name, dtype, dims, units, long_name, *, node=False, fill_value=None):
        var = self.ds.createVariable(name, dtype, dims, zlib=False, fill_value=fill_value)
        if units:
            var.units = units
        var.long_name = long_name
        if node:
            var.mesh, var.location = "mesh", "node"
        return var

    def write_frame(self, sim, energies: dict) -> None:
        """Append one frame; ``time`` is written last, so a frame whose time is missing (NaN)
        was cut short and :func:`open_run` leaves it out."""
        k, a, ds = self.frame, sim.arrays, self.ds
        if "position" in self.fields:
            ds["position"][k] = a["x"]
        if "velocity" in self.fields:
            ds["velocity"][k] = a["v"]
        if "force" in self.fields:
            ds["force"][k] = a["f"]
        if self.has_strain:
            ds["strain"][k] = strain3_from_F(a["F"], self.measure) if a["X"].shape[1] == 3 \
                else strain_from_F(a["F"], self.measure)
        for name in self.model_fields:
            ds[name][k] = sim.output_field(name)
        for name in self.link_outputs:
            ds[name][:] = sim.link_output(name)
        for b, val in energies.items():
            if f"energy_{b}" in ds.variables:
                ds[f"energy_{b}"][k] = val
        ds["time"][k] = sim.time
        ds.sync()
        self.last_energies = dict(energies)
        self.frame += 1

    def set_attrs(self, **kw) -> None:
        for k, v in kw.items():
            self.ds.setncattr(k, v if not isinstance(v, dict) else json.dumps(v))
        self.ds.sync()

    def frames_complete(self) -> int:
        """Frames whose time is written (complete frames; :func:`open_run` reads just those).
        ``frame`` can lag by one when a signal handler runs between the last write of a frame
        and the counter's increment."""
        if not self.ds.isopen():
            return self.frame
        return int(np.isfinite(np.ma.filled(self.ds["time"][:], np.nan)).sum())

    def finish(self, status: str, **kw) -> None:
        """Record the final ``status`` (and ``date_finished``) and close the file."""
        from .provenance import utc_now

        if self.ds.isopen():
            self.frame = self.frames_complete()
            self.set_attrs(status=status, date_finished=utc_now(), frames=self.frame, **kw)
            self.close()

    def close(self) -> None:
        if self.ds.isopen():
            self.ds.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _remove_stale_parts(final: str) -> None:
    """Remove half-written static parts left by writers of ``final`` that were killed (the
    caller holds the output lock, so no live writer owns one)."""
    import glob

    d, name = os.path.split(final)
    for stale in glob.glob(os.path.join(glob.escape(d), f".{glob.escape(name)}.*.part")):
        try:
            os.remove(stale)
        except OSError:
            pass


def open_run(path, *, lazy: bool = False, retries: int = 5) -> xr.Dataset:
    """Open a run file as a labelled xarray Dataset (loaded into memory unless ``lazy``).

    Works while the run is still being written: a trailing frame whose ``time`` is not yet
    written is dropped (``ds.attrs["status"]`` is then ``running``), and a read that races the
    writer's sync is retried up to ``retries`` times (0.2 s apart)."""
    path = str(path)
    if not os.path.exists(path):
        raise RunFileError(f"{path}: no such file")
    for attempt in range(retries + 1):
        try:
            ds = xr.open_dataset(path) if lazy else xr.load_dataset(path)
            break
        except ValueError as e:  # no backend recognises it
            raise RunFileError(f"{path}: not an impactdem run file (not netCDF: "
                               f"{str(e).splitlines()[0][:120]})") from None
        except (OSError, RuntimeError) as e:  # HDF errors: maybe a race with the writer
            if attempt == retries:
                raise RunFileError(
                    f"{path}: not an impactdem run file, or not readable now ({e}). If another "
                    f"program is writing it with HDF5 file locking on, read with "
                    f"HDF5_USE_FILE_LOCKING=FALSE") from None
            _time.sleep(0.2)
    if "time" in ds.dims and ds.sizes["time"] and "time" in ds.variables:
        done = np.isfinite(ds["time"].values)
        if not done.all():
            ds = ds.isel(time=np.flatnonzero(done))
    if ds.attrs.get("status") == "running":
        from .outpath import OutputLock

        if OutputLock(path).holder() is None:  # no live writer: it was killed (SIGKILL)
            ds.attrs["status"] = "killed (no writer holds the lock; the frames so far are " \
                                 "complete)"
    return ds
