"""Run the points of a study on dask.distributed and gather them into one xarray Dataset.

Each point is one engine run (:func:`run_point`, executed on a worker) that writes its own run
file and returns a flat dict of numbers; every exception of a point, and a worker lost under a
point, is caught and reported as that point's status — the other points go on. The Dataset has
one dimension per study parameter (the dotted override keys, the grid values as coordinates),
``status`` / ``error`` / ``run_file`` strings, and one float variable per summary number
(NaN where a point failed).
"""

from __future__ import annotations

import json
import sys
import time
import traceback
from pathlib import Path

import numpy as np
import xarray as xr

from .spec import StudySpec

#: summary numbers every point reports besides the scene's observables
RUN_NUMBERS = ("steps", "dt", "dt_min", "wall_time_s", "setup_time_s", "element_steps_per_s",
               "energy_balance_error", "elements", "links")


def run_point(scene_path: str, overrides: list[str], run_file: str) -> dict:
    """One engine run of ``scene_path`` with ``overrides``; the frames go to ``run_file``.

    Returns {"status": "ok" | "failed: ...", "error": "", numbers...}. Never raises: a failed
    point is data (a refused scene, a health stop and a crash of the code alike)."""
    from ..config import load_scene
    from ..engine import Simulation
    from ..errors import ImpactDEMError
    from ..io import RunWriter

    t0 = time.perf_counter()
    out = {"status": "ok", "error": "", "run_file": run_file}
    writer = None
    try:
        sim = Simulation(load_scene(scene_path, overrides))
        Path(run_file).parent.mkdir(parents=True, exist_ok=True)
        writer = RunWriter(run_file, sim, extra_attrs={"study_overrides": json.dumps(overrides)})
        setup = time.perf_counter() - t0
        summary = sim.run(writer=writer)
        writer.set_attrs(status="complete", **{f"summary_{k}": v for k, v in summary.items()
                                               if isinstance(v, int | float)})
    except ImpactDEMError as e:
        kind = "refused" if e.exit_code == 2 else "stopped"
        if writer is not None:
            writer.set_attrs(status=f"stopped: {e}")
        out.update(status=f"failed ({kind})", error=str(e))
        return out
    except Exception as e:  # noqa: BLE001 -- a point's crash must not end the study
        if writer is not None:
            writer.set_attrs(status=f"crashed: {e!r}")
        out.update(status="failed (crash)",
                   error="".join(traceback.format_exception_only(e)).strip())
        return out
    finally:
        if writer is not None:
            writer.close()
    out.update({k: v for k, v in summary.items() if isinstance(v, int | float)
                and not isinstance(v, bool)})
    out["setup_time_s"] = setup
    out["elements"] = sim.lattice.n_elements
    out["links"] = sim.lattice.n_links
    out["observables"] = sorted(k for k, v in sim.observables().items() if isinstance(v, float))
    return out


class Cluster:
    """A dask.distributed Client: on ``scheduler`` when given, else on a new local cluster of
    process workers (closed on exit)."""

    def __init__(self, scheduler: str | None = None, workers: int = 2,
                 threads_per_worker: int = 1):
        self.scheduler, self.workers, self.threads = scheduler, workers, threads_per_worker
        self.cluster = self.client = None

    def __enter__(self):
        import logging

        from dask.distributed import Client, LocalCluster

        if self.scheduler:
            self.client = Client(self.scheduler, timeout="30s")
        else:
            self.cluster = LocalCluster(n_workers=self.workers,
                                        threads_per_worker=self.threads, processes=True,
                                        dashboard_address=":0", silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
        return self.client

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _reporter(total: int, progress: bool | None, echo):
    """A tqdm bar on a terminal, else one line per finished point (CI, batch jobs)."""
    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else progress
    if show:
        bar = tqdm(total=total, unit="point", file=sys.stderr)
        return lambda label, res: (bar.update(1), bar.set_postfix_str(res["status"])), bar.close
    done = [0]

    def line(label, res):
        done[0] += 1
        wall = res.get("wall_time_s")
        extra = (f", {res['steps']} steps, {wall:.2f} s" if wall is not None
                 else f": {res.get('error', '')}")
        echo(f"study: {done[0]}/{total} {label}: {res['status']}{extra}")
    return line, lambda: None


def run_points(client, tasks: list[tuple[str, list[str], str]], labels: list[str],
               progress: bool | None = None, echo=None, function=run_point) -> list[dict]:
    """Submit ``function(*task)`` for each of ``tasks`` (scene, overrides, run file) and wait
    for all; results in task order. A task whose worker died is reported as failed, like any
    other failure."""
    from dask.distributed import as_completed

    echo = echo or (lambda s: print(s, file=sys.stderr, flush=True))
    stamp = time.time_ns()
    futures = [client.submit(function, *t, pure=False, key=f"impactdem-point-{i}-{stamp}")
               for i, t in enumerate(tasks)]
    index = {f.key: i for i, f in enumerate(futures)}
    results: list[dict | None] = [None] * len(tasks)
    update, close = _reporter(len(tasks), progress, echo)
    try:
        for fut in as_completed(futures):
            i = index[fut.key]
            try:
                res = fut.result()
            except Exception as e:  # noqa: BLE001 -- e.g. KilledWorker: the point failed
                res = {"status": "failed (worker lost)", "run_file": tasks[i][2],
                       "error": "".join(traceback.format_exception_only(e)).strip()}
            results[i] = res
            update(labels[i], res)
    finally:
        close()
    return results


def point_label(point: dict) -> str:
    return " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                    for k, v in point.items())


def gather(spec: StudySpec, points, results: list[dict], extra_overrides=()) -> xr.Dataset:
    """One Dataset indexed by the study parameters."""
    shape = spec.shape
    coords = {k: np.asarray(v) for k, v in spec.grid.items()}
    numbers = [k for k in RUN_NUMBERS if any(k in r for r in results)]
    observables = sorted({o for r in results for o in r.get("observables", [])})
    numbers += [k for k in sorted({k for r in results for k, v in r.items()
                                   if isinstance(v, int | float) and not isinstance(v, bool)})
                if k not in numbers]
    data = {}
    for name in numbers:
        arr = np.full(shape, np.nan)
        for (idx, _), r in zip(points, results, strict=True):
            if name in r:
                arr[idx] = r[name]
        data[name] = (spec.dims, arr)
    for name in ("status", "error", "run_file"):
        arr = np.empty(shape, dtype=object)
        for (idx, _), r in zip(points, results, strict=True):
            arr[idx] = str(r.get(name, ""))
        data[name] = (spec.dims, arr)
    ds = xr.Dataset(data, coords=coords)
    units = {"dt": "s", "dt_min": "s", "wall_time_s": "s", "setup_time_s": "s",
             "element_steps_per_s": "1/s", "energy_balance_error": "1", "steps": "1",
             "elements": "1", "links": "1"}
    for name in numbers:
        ds[name].attrs["units"] = units.get(name, "m" if name.endswith("_m") else "1")
    ds["wall_time_s"].attrs["long_name"] = "wall time of the stepping (excluding set-up)"
    ds.attrs.update(title=f"impactdem study: {spec.name}", study_kind=spec.kind,
                    study_file=str(spec.path), scene=str(spec.scene),
                    fixed_overrides=json.dumps(spec.overrides({}, extra_overrides)),
                    observables=json.dumps(observables),
                    failed_points=int(sum(r["status"] != "ok" for r in results)))
    return ds


def run_study(spec: StudySpec, client, *, extra_overrides=(), progress: bool | None = None,
              echo=None) -> xr.Dataset:
    """Run every point of ``spec`` on ``client``; keep each run file under ``out_dir/runs``,
    write ``out_dir/study.nc`` and return the Dataset."""
    points = spec.points()
    runs = spec.out_dir / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    tasks = [(str(spec.scene), spec.overrides(p, extra_overrides),
              str((runs / f"point_{n:03d}.nc").resolve())) for n, (_, p) in enumerate(points)]
    results = run_points(client, tasks, [point_label(p) for _, p in points], progress, echo)
    ds = gather(spec, points, results, extra_overrides)
    ds.to_netcdf(spec.out_dir / "study.nc")
    return ds
