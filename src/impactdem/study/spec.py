"""Study files (``impactdem study STUDY.toml``): a scene, fixed overrides, and the points.

    scene = "../taylor_bar.toml"        # relative to the study file
    kind = "sweep"                      # or "convergence" (see impactdem.study.convergence)
    name = "yield_sweep"                # default: the file's stem

    [set]                               # overrides applied to every point (any --set key)
    "time.end" = 20e-6
    "lattice.elements_across" = 6

    [grid]                              # the Cartesian product of these values
    "material.yield_stress" = [300e6, 400e6]
    "link_law.alpha" = [0.02, 0.03]

    # or, instead of [grid]: a list of resolutions (the values of resolution_key)
    resolutions = [4, 6, 8]
    resolution_key = "lattice.elements_across"

    [cluster]                           # a local dask.distributed cluster (--scheduler: existing)
    workers = 2
    threads_per_worker = 1

    [output]
    dir = "yield_sweep"                 # results: DIR/study.nc, DIR/runs/point_XXX.nc

Keys in ``[set]`` and ``[grid]`` may be quoted dotted keys or TOML tables; both flatten to the
dotted override keys of ``--set``. Errors name the study file and the bad key.
"""

from __future__ import annotations

import itertools
import tomllib
from pathlib import Path

import attrs

from ..errors import SceneError
from ..io.tomlwrite import _value as toml_value

KINDS = ("sweep", "convergence")
TOP_KEYS = ("scene", "kind", "name", "description", "set", "grid", "resolutions",
            "resolution_key", "cluster", "output", "convergence")
REFERENCES = ("fe", "finest", "richardson", "run")


def flatten(table: dict, prefix: str = "") -> dict:
    """{"a": {"b": 1}, "c.d": 2} -> {"a.b": 1, "c.d": 2}."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def override(key: str, value) -> str:
    """The ``--set`` string for ``key = value``."""
    return f"{key}={toml_value(value)}"


@attrs.frozen
class ConvergenceSpec:
    """``[convergence]``: what the errors are measured against.

    reference: "fe" (the in-project axisymmetric FE, impactdem.reference, for a cylinder on a
    rigid wall), "finest" (the finest point of the study), "richardson" (extrapolated from the
    three finest points, or the two finest with a given ``order``), "run" (a run file
    ``reference_run`` with its summary observables). observables: names returned by the scene's
    ``Simulation.observables()``; empty: every floating-point one.
    """

    reference: str = "finest"
    fe_resolution: int = 8  #: FE elements across the radius (axial: in proportion)
    order: float | None = None  #: Richardson order p (None: estimated from three points)
    reference_run: str = ""
    observables: tuple[str, ...] = ()


@attrs.frozen
class StudySpec:
    """A validated study file."""

    path: Path
    scene: Path
    name: str
    kind: str = "sweep"
    description: str = ""
    fixed: dict = attrs.field(factory=dict)  #: dotted key -> value, every point
    grid: dict = attrs.field(factory=dict)  #: dotted key -> list of values (ordered)
    workers: int = 2
    threads_per_worker: int = 1
    out_dir: Path = Path(".")
    convergence: ConvergenceSpec = ConvergenceSpec()

    @property
    def dims(self) -> tuple[str, ...]:
        return tuple(self.grid)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.grid.values())

    def points(self) -> list[tuple[tuple[int, ...], dict]]:
        """[(grid index, {key: value})] in C order."""
        idx = itertools.product(*(range(n) for n in self.shape))
        return [(i, {k: self.grid[k][j] for k, j in zip(self.dims, i, strict=True)})
                for i in idx]

    def overrides(self, point: dict, extra=()) -> list[str]:
        """The --set strings of one point: the study's [set], the command line's, the point's."""
        return ([override(k, v) for k, v in self.fixed.items()] + list(extra)
                + [override(k, v) for k, v in point.items()])


def _err(path, key, problem, value=None, allowed=None):
    return SceneError(key, problem, value=value, allowed=allowed, source=str(path))


def _int(path, table, key, default, minimum=1):
    v = table.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise _err(path, key, f"must be an integer >= {minimum}", value=v)
    return v


def load_study(path, *, out_dir=None) -> StudySpec:
    """Read and validate a study file (raises :class:`SceneError`, exit status 2)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as e:
        raise _err(path, "STUDY", f"cannot read the study file: {e.strerror}") from None
    except tomllib.TOMLDecodeError as e:
        raise _err(path, "STUDY", f"not valid TOML: {e}") from None
    for k in data:
        if k not in TOP_KEYS:
            raise _err(path, k, "unknown key of a study file", value=k, allowed=TOP_KEYS)
    if "scene" not in data or not isinstance(data["scene"], str):
        raise _err(path, "scene", "required: the scene TOML file, relative to the study file")
    scene = (path.parent / data["scene"]).resolve()
    if not scene.is_file():
        raise _err(path, "scene", "no such scene file", value=str(scene))
    kind = data.get("kind", "sweep")
    if kind not in KINDS:
        raise _err(path, "kind", "unknown study kind", value=kind, allowed=KINDS)
    fixed = flatten(data.get("set", {}))
    if "grid" in data and "resolutions" in data:
        raise _err(path, "grid", "give either [grid] or resolutions, not both")
    if "resolutions" in data:
        res = data["resolutions"]
        key = data.get("resolution_key", "lattice.elements_across")
        if not isinstance(res, list) or not res:
            raise _err(path, "resolutions", "must be a non-empty list", value=res)
        grid = {key: res}
    else:
        grid = flatten(data.get("grid", {}))
    if not grid:
        raise _err(path, "grid", "no study points: give [grid] (key = [values, ...]) or "
                   "resolutions = [...]")
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            raise _err(path, f"grid.{k}", "must be a non-empty list of values", value=v)
        if len(set(map(repr, v))) != len(v):
            raise _err(path, f"grid.{k}", "has repeated values", value=v)
        if k in fixed:
            raise _err(path, f"grid.{k}", "is also fixed in [set]", value=fixed[k])
    cluster = data.get("cluster", {})
    for k in cluster:
        if k not in ("workers", "threads_per_worker"):
            raise _err(path, f"cluster.{k}", "unknown key", value=k,
                       allowed=["workers", "threads_per_worker"])
    output = data.get("output", {})
    for k in output:
        if k != "dir":
            raise _err(path, f"output.{k}", "unknown key", value=k, allowed=["dir"])
    name = data.get("name", path.stem)
    if out_dir is None:
        out_dir = path.parent / output.get("dir", name)
    conv = ConvergenceSpec()
    if kind == "convergence":
        conv = _convergence(path, data.get("convergence", {}), grid)
    elif "convergence" in data:
        raise _err(path, "convergence", "only for kind = \"convergence\"", value=kind)
    return StudySpec(path=path, scene=scene, name=name, kind=kind,
                     description=data.get("description", ""), fixed=fixed, grid=grid,
                     workers=_int(path, cluster, "workers", 2),
                     threads_per_worker=_int(path, cluster, "threads_per_worker", 1),
                     out_dir=Path(out_dir), convergence=conv)


def _convergence(path, table: dict, grid: dict) -> ConvergenceSpec:
    allowed = [f.name for f in attrs.fields(ConvergenceSpec)]
    for k in table:
        if k not in allowed:
            raise _err(path, f"convergence.{k}", "unknown key", value=k, allowed=allowed)
    if len(grid) != 1:
        raise _err(path, "grid", "a convergence study varies exactly one key (the resolution)",
                   value=list(grid))
    (key, values), = grid.items()
    if not all(isinstance(v, int | float) and not isinstance(v, bool) and v > 0
               for v in values):
        raise _err(path, "resolutions", "must be positive numbers (elements across)",
                   value=values)
    ref = table.get("reference", "finest")
    if ref not in REFERENCES:
        raise _err(path, "convergence.reference", "unknown reference", value=ref,
                   allowed=REFERENCES)
    need = {"finest": 2, "richardson": 3 if table.get("order") is None else 2}.get(ref, 1)
    if len(values) < need:
        raise _err(path, "resolutions", f"reference {ref!r} needs at least {need} resolutions",
                   value=values)
    run = table.get("reference_run", "")
    if ref == "run":
        if not run:
            raise _err(path, "convergence.reference_run", "required for reference = \"run\"")
        run = str((path.parent / run).resolve())
    order = table.get("order")
    if order is not None and (not isinstance(order, int | float) or order <= 0):
        raise _err(path, "convergence.order", "must be a positive number", value=order)
    obs = table.get("observables", [])
    if not isinstance(obs, list) or not all(isinstance(o, str) for o in obs):
        raise _err(path, "convergence.observables", "must be a list of names", value=obs)
    return ConvergenceSpec(reference=ref, fe_resolution=_int(path, table, "fe_resolution", 8),
                           order=None if order is None else float(order),
                           reference_run=run, observables=tuple(obs))
