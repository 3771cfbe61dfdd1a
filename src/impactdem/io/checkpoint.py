"""Checkpoints: the full state of a run at an output frame, beside the run file
(``RUN.nc.ckpt.npz``), written atomically (temporary file + rename), so that a run stopped in any
way (SIGINT, SIGTERM, SIGKILL, a health stop) can go on from its last complete checkpoint with
``impactdem run SCENE --restart RUN.nc`` and produce the same numbers, bit for bit, as if it had
not stopped.

What is saved: every array the engine marks as state (``Simulation.state_names``: positions,
velocities, forces, energy buckets, the models' own state, the failure and contact arrays of
variable size, the strain operator once links have broken), and the driver's scalars (time,
step, the time-step calibration and its power-iteration vector, the health monitor, the step
count), with a hash of the resolved scene so that a restart with another scene is refused.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from ..engine.schedule import pack_rows_schedule
from ..errors import SceneError


def checkpoint_path(run_path) -> Path:
    return Path(f"{run_path}.ckpt.npz")


def scene_hash(scene) -> str:
    from .netcdf import resolved_scene
    from .tomlwrite import dumps

    data = resolved_scene(scene)
    data.get("output", {}).pop("path", None)  # where the file goes is not the physics
    return hashlib.sha256(dumps(data).encode()).hexdigest()[:16]


def save(sim, run_path, frame: int, driver: dict) -> Path:
    """Write the checkpoint of ``sim`` after output frame ``frame`` (atomic)."""
    path = checkpoint_path(run_path)
    arrays = {f"state/{k}": sim.arrays[k] for k in sorted(sim.state_names) if k in sim.arrays}
    for k, v in driver.items():
        if isinstance(v, np.ndarray):
            arrays[f"driver/{k}"] = v
    meta = {k: v for k, v in driver.items() if not isinstance(v, np.ndarray)}
    meta.update(frame=int(frame), scene_hash=scene_hash(sim.scene))
    arrays["meta"] = np.array(json.dumps(meta))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)
    return path


def load(sim, run_path) -> tuple[dict, dict]:
    """(meta, driver arrays) of the checkpoint of ``run_path``; the state arrays go into
    ``sim.arrays`` (replacing those set up, whatever their size)."""
    path = checkpoint_path(run_path)
    if not path.is_file():
        raise SceneError("--restart", "no checkpoint beside the run file (the run wrote none: "
                         "output.checkpoint_every = 0, or it stopped before its first frame)",
                         value=str(path))
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        if meta.get("scene_hash") != scene_hash(sim.scene):
            raise SceneError("--restart", "the checkpoint was written by a different scene "
                             "(resolved scene hash differs); restart with the scene the run "
                             "was started with, and the same --set overrides", value=str(path))
        driver = {}
        for key in z.files:
            if key.startswith("state/"):
                sim.set_state(key[6:], z[key])
            elif key.startswith("driver/"):
                driver[key[7:]] = z[key].copy()
        for name in [k for k in sim.arrays if k.split("@")[0] == "strain.rows"
                     and f"state/{k}" not in z.files]:
            # a checkpoint from before its link law shared a row schedule (session 20: elastic
            # and mls-shear in axisymmetry): the schedule of the restored operator
            scope = name[len("strain.rows"):]
            sim.arrays[name][...] = pack_rows_schedule(sim.arrays["strain.ptr" + scope],
                                                       sim.arrays["strain.idx" + scope])
    return meta, driver
