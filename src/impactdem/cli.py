"""Command line: ``impactdem run | check | plugins | models | bench``.

Exit status: 0 success, 1 runtime failure (health check), 2 bad scene, path or usage,
130 interrupted (SIGINT), 143 terminated (SIGTERM).
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import sys

import click

from .errors import ImpactDEMError


def _fail(e: ImpactDEMError, scene_path=None):
    from .errors import SceneError

    if scene_path is not None and isinstance(e, SceneError) and not e.source:
        e = e.with_source(str(scene_path))  # errors raised while setting the models up
    click.echo(f"impactdem: error: {e}", err=True)
    sys.exit(e.exit_code)


def _load(scene_path, overrides, notes=None):
    from .config import load_scene

    return load_scene(scene_path, overrides, notes=notes)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, tuple | list):
        return " / ".join(_fmt(x) for x in v)
    return str(v)


#: The arguments of the current invocation (for the run file's ``history``).
_ARGV: list[str] = []


class _Main(click.Group):
    """The command group; remembers its arguments, however it is invoked (shell, CliRunner)."""

    def main(self, args=None, *a, **kw):
        global _ARGV
        _ARGV = [str(x) for x in (sys.argv[1:] if args is None else args)]
        return super().main(args, *a, **kw)


@click.group(cls=_Main, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="impactdem")
@click.pass_context
def main(ctx):
    """impactdem: bonded DEM with meshless strain recovery for impact and fragmentation."""
    # from here on SIGINT / SIGTERM end the command with 130 / 143 and one line (commands that
    # write files install their own handler, which cleans up first)
    sig = _Signals().__enter__()
    ctx.call_on_close(sig.__exit__)


_set = click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
                    help="override a scene key, e.g. --set lattice.elements_across=16")


def _modelled_extent(lat, X) -> dict:
    """The lattice's extent including the elements' own size [m]: (across, along) in 2D (an
    axisymmetric section from the axis), (x, y, z) in 3D (to the elements' planar faces)."""
    offsets = getattr(lat, "surface_offsets", None)
    if X.shape[1] == 3 and offsets is not None:
        return {"modelled extent (x, y, z) [m]": tuple(
            float((X[:, c] + offsets[:, c]).max() - (X[:, c] - offsets[:, c]).min())
            for c in range(3))}
    half = math.sqrt(3) / 2 * lat.section_radius
    across = X[:, 0].max() + half - (0.0 if lat.axisymmetric else X[:, 0].min() - half)
    along = (X[:, 1] + lat.surface_offset).max() - (X[:, 1] - lat.surface_offset).min()
    return {"modelled extent (across, along) [m]": (float(across), float(along))}


def derived_quantities(sim) -> dict:
    scene, lat, a = sim.scene, sim.lattice, sim.arrays
    mat = scene.material
    times, steps, dt = sim.frame_plan()
    d = {"space": lat.space, "elements": lat.n_elements, "links": lat.n_links,
         "section radius R [m]": lat.section_radius,
         **_modelled_extent(lat, a["X"]),
         "element mass min/max [kg]": (float(a["mass"].min()), float(a["mass"].max())),
         "total mass [kg]": float(a["mass"].sum()),
         "p-wave speed c_p [m/s]": mat.p_wave_speed, "bar wave speed c_0 [m/s]":
             mat.bar_wave_speed, "shear wave speed c_s [m/s]": mat.shear_wave_speed}
    d.update(sim.derived)
    d.update({"dt_crit (power iteration) [s]": sim.dt_crit,
              "dt_crit (pairwise lattice sqrt(3)/2 d/c_p) [s]": sim.dt_crit_lattice,
              "dt (initial; adapted to the lattice compression when auto) [s]": dt,
              "steps (at the initial dt)": steps * (times.size - 1), "frames": times.size})
    return d


#: Above this many elements ``run`` estimates the memory before building the lattice (below it
#: the set-up needs well under 1 GiB: ~1 kB per element measured, docs/validation.md).
PREFLIGHT_ELEMENTS = 200_000

_out = click.option("-o", "--output", "out", type=click.Path(), help="netCDF output file")
_overwrite = click.option("--overwrite", is_flag=True, help="replace an existing output file")
_force = click.option("--force", is_flag=True,
                      help="go ahead even if the memory estimate exceeds the available memory")


class _Signals:
    """SIGINT and SIGTERM end the command at once, whatever runs (numba's compiler included):
    the handler runs ``cleanup(code, what)`` itself -- close the run file with its status,
    release the lock, say so in one line -- and leaves with ``os._exit(130 / 143)``.

    It does not raise: an exception raised in a signal handler can be swallowed (inside a
    ctypes callback of llvmlite it is printed as "Exception ignored" and the compile goes on)
    or rewrapped (during an import, as a RuntimeError from ``__set_name__``), and then ends in a
    traceback. Python runs the handler between bytecodes, never inside a netCDF or numba call,
    so the file is in a consistent state when ``cleanup`` closes it. While ``busy`` (the command
    is already finishing) signals are ignored. Inside :meth:`deferred` (the run file is being
    created and not yet in ``cleanup``'s hands) a signal is held and acted on when the block
    ends, so no run file is left with the status ``running`` by a live-then-gone writer."""

    CODES = {signal.SIGINT: (130, "interrupted"), signal.SIGTERM: (143, "terminated")}

    def __init__(self, cleanup=None):
        self.cleanup = cleanup
        self.received = None
        self.busy = False
        self.holding = False
        self.held = None
        self._old = {}

    @contextlib.contextmanager
    def deferred(self):
        """Hold SIGINT / SIGTERM until the block ends (then act on the first one held)."""
        self.holding = True
        try:
            yield
        finally:
            self.holding = False
            if self.held is not None:
                self._handle(self.held, None)

    def _handle(self, signum, frame):
        if self.busy or self.received is not None:
            return
        if self.holding:
            self.held = self.held or signum
            return
        self.received = signum
        code, what = self.CODES[signum]
        message = f"impactdem: {what}; nothing was written"
        try:
            if self.cleanup is not None:
                message = self.cleanup(what)
        except BaseException as e:  # noqa: BLE001 -- leaving anyway; say what went wrong
            message = f"impactdem: {what}; closing the output failed: {e}"
        sys.stdout.flush()
        sys.stderr.write(message + "\n")
        sys.stderr.flush()
        os._exit(code)

    def __enter__(self):
        try:
            self._old = {s: signal.signal(s, self._handle) for s in self.CODES}
        except ValueError:  # not the main thread: leave the handlers alone
            self._old = {}
        return self

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)


def _overflow(e: ArithmeticError):
    from .errors import SceneError

    return SceneError("scene", f"the set-up failed with {type(e).__name__} ({e}): the inputs' "
                      f"magnitudes do not combine into a computable model; check lengths, "
                      f"moduli and densities")


def _close(st) -> None:
    if st["bar"] is not None:
        st["bar"].close()
    if st["lock"] is not None:
        st["lock"].release()


def _check_path(path, overwrite: bool, *, for_run: bool):
    from .io.outpath import check_output_path

    return check_output_path(path, overwrite=overwrite, must_not_exist=for_run)


def _preflight(scene, force: bool, echo):
    """Memory estimate before the lattice is built; refuses (exit 2) if it exceeds the
    available memory unless ``force``. Returns the Estimate or None for small scenes."""
    from .engine.estimate import counts, estimate, frame_count
    from .errors import SceneError

    frame_count(scene)
    n, nl, _ = counts(scene)
    if n <= PREFLIGHT_ELEMENTS:
        return None
    est = estimate(scene)
    for k, v in est.lines():
        echo(f"  {k}: {_fmt(v)}")
    if not est.fits and not force:
        gib = 2.0 ** 30
        raise SceneError("lattice", f"the scene needs about {est.peak_bytes / gib:.3g} GiB at "
                         f"set-up ({est.elements:,} elements, {est.links:,} links, "
                         f"{est.state_bytes / gib:.3g} GiB of state) but "
                         f"{est.available_bytes / gib:.3g} GiB are available; use a coarser "
                         f"lattice (elements_across / section_radius) or pass --force")
    return est


@main.command()
@click.argument("scene_path", type=click.Path())
@_set
@_out
@_overwrite
@_force
@click.option("--pilot", is_flag=True, help="estimate the steps by running a coarse copy "
              "(~600 elements) of the scene to the end with the same time-step law")
def check(scene_path, overrides, out, overwrite, force, pilot):
    """Validate SCENE and print the derived quantities and the cost estimate (nothing is run).

    The output path is checked as `run` would check it."""
    from .engine import Simulation
    from .engine.estimate import estimate
    from .io.netcdf import plan_fields
    from .io.outpath import OutputLock, output_path

    notes: list[str] = []
    try:
        scene = _load(scene_path, overrides, notes)
        path = output_path(scene, out)
        abspath = _check_path(path, overwrite, for_run=False)
        if abspath.exists() and not overwrite:
            notes.append(f"output {str(path)!r} exists: run will refuse it without --overwrite")
        holder = OutputLock(abspath).holder()
        if holder:
            notes.append(f"output {str(path)!r} is being written by another run (pid "
                         f"{holder}): run will refuse it until that run ends")
        est = _preflight(scene, force, click.echo)
        if est is not None and not est.fits:
            notes.append("the memory estimate exceeds the available memory (--force)")
        sim = Simulation(scene)
        _, field_notes = plan_fields(sim)
        est = estimate(scene, sim=sim, pilot=pilot)
    except ImpactDEMError as e:
        _fail(e, scene_path)
    except ArithmeticError as e:
        _fail(_overflow(e), scene_path)
    click.echo(f"scene {sim.scene.name!r} ({scene_path}): OK")
    for note in [*notes, *sim.notes, *field_notes]:
        click.echo(f"note: {note}")
    click.echo(f"  output: {path}")
    for k, v in derived_quantities(sim).items():
        click.echo(f"  {k}: {_fmt(v)}")
    for k, v in est.lines():
        click.echo(f"  {k}: {_fmt(v)}")


class _Progress:
    """A tqdm bar on a terminal; otherwise (CI, nohup, a batch queue) one plain line per output
    frame on stderr with time, step, dt and energies, like LAMMPS' thermo output."""

    def __init__(self, sim, writer, mode):
        import time

        from tqdm import tqdm

        self.sim, self.writer, self.steps, self.t0 = sim, writer, 0, time.perf_counter()
        self.mode = mode if mode != "auto" else ("bar" if sys.stderr.isatty() else "lines")
        self.last = 0.0
        self.bar = None
        if self.mode == "bar":
            self.bar = tqdm(total=sim.scene.time.end * 1e6, unit="us", file=sys.stderr,
                            bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} us [{elapsed}<"
                                       "{remaining}{postfix}]")

    def __call__(self, t, steps):
        import time

        self.steps += steps
        elapsed = max(time.perf_counter() - self.t0, 1e-9)
        if self.bar is not None:
            self.bar.set_postfix_str(f"{self.steps / elapsed:.3g} steps/s")
            self.bar.update(t * 1e6 - self.last)
            self.last = t * 1e6
        elif self.mode == "lines":
            e = self.writer.last_energies
            energies = "  ".join(f"{k} {v:.5g}" for k, v in e.items() if v or k == "total")
            click.echo(f"frame {self.writer.frame - 1}  t {t:.6e} s  step {self.steps}  "
                       f"dt {self.sim.dt:.4e} s  wall {elapsed:.1f} s  E[J]: {energies}",
                       err=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


@main.command()
@click.argument("scene_path", type=click.Path())
@_out
@_set
@click.option("--progress/--no-progress", default=None,
              help="progress bar (default: a bar on a terminal, else a line per frame)")
@_overwrite
@_force
@click.option("--restart", "restart", type=click.Path(dir_okay=False), default=None,
              metavar="RUN.nc", help="continue RUN.nc from its last complete checkpoint "
              "(RUN.nc.ckpt.npz), with the same scene and --set overrides")
@click.option("--threads", "n_threads", default=None, metavar="N",
              help="threads of the compiled step (default: the scene's `threads`, else "
                   "$IMPACTDEM_THREADS, else all cores for lattices of 200,000 elements or "
                   "more and one below); 1 runs the serial step (results agree to round-off "
                   "for any N)")
def run(scene_path, out, overrides, progress, overwrite, force, restart, n_threads):
    """Run SCENE and write the frames to a netCDF file.

    The output must not exist (or --overwrite) and is locked for the run: a second run on the
    same file is refused. The file's `status` attribute says how the run ended. Every
    output.checkpoint_every frames the full state goes to RUN.nc.ckpt.npz; --restart RUN.nc
    continues from there, bit for bit as if the run had not stopped. Exit status: 0 complete,
    1 stopped by a health check, 2 bad scene / path / too large, 130 SIGINT, 143 SIGTERM (frames
    written so far are kept)."""
    from pathlib import Path

    from .engine import Simulation
    from .errors import SceneError
    from .io import RunWriter
    from .io import checkpoint as ckpt
    from .io.outpath import OutputLock, output_path
    from .io.provenance import provenance

    notes: list[str] = []
    st = {"lock": None, "writer": None, "bar": None, "sim": None, "path": None}

    def cleanup(what):
        w, lock, bar = st["writer"], st["lock"], st["bar"]
        if bar is not None:
            bar.close()
        if w is not None:
            w.finish(what)
            msg = (f"impactdem: {what} at t = {st['sim'].time:.6g} s; {w.frame} frames kept "
                   f"in {st['path']}")
        else:
            msg = f"impactdem: {what} during set-up; nothing was written"
        if lock is not None:
            lock.release()
        return msg

    with _Signals(cleanup) as sig:
        try:
            from .engine import threads as _threads

            scene = _load(scene_path, overrides, notes)
            # before the step is built (1 thread = the serial module): --threads, else the
            # scene's top-level `threads`, else IMPACTDEM_THREADS, else all cores
            if n_threads is not None:
                _threads.apply(n_threads)
            else:
                _threads.apply(scene.threads, key="threads")
            if restart is not None:
                st["path"] = path = Path(restart)
                if not path.is_file():
                    raise SceneError("--restart", "no such run file", value=str(path))
                st["lock"] = lock = OutputLock(path).acquire()
                st["sim"] = sim = Simulation(scene)
                resume = ckpt.load(sim, path)
                with sig.deferred():  # the file is ours again only once st holds it
                    st["writer"] = writer = RunWriter.reopen(path, sim, resume[0]["frame"] + 1)
                click.echo(f"note: restarting {path} after frame {resume[0]['frame']} "
                           f"(t = {resume[0]['time']:.6g} s)", err=True)
            else:
                resume = None
                st["path"] = path = output_path(scene, out)
                _check_path(path, overwrite, for_run=False)
                st["lock"] = lock = OutputLock(path).acquire()
                _check_path(path, overwrite, for_run=True)  # exists? (now no one else writes)
                _preflight(scene, force, lambda s: click.echo(s, err=True))
                st["sim"] = sim = Simulation(scene)
                with sig.deferred():  # the file exists before st holds its writer
                    st["writer"] = writer = RunWriter(
                        path, sim, extra_attrs=provenance(["impactdem", *_ARGV]))
            for note in [*notes, *sim.notes, *writer.notes]:
                click.echo(f"note: {note}", err=True)
            mode = {None: "auto", True: "bar", False: "none"}[progress]
            st["bar"] = bar = _Progress(sim, writer, mode)
            every = scene.output.checkpoint_every
            save = (lambda s, k, d: ckpt.save(s, path, k, d)) if every > 0 else None
            summary = sim.run(writer=writer, progress=bar, checkpoint=save, resume=resume)
            sig.busy = True
            writer.finish("complete", **{f"summary_{k}": v for k, v in summary.items()
                                         if isinstance(v, int | float)})
        except ImpactDEMError as e:
            sig.busy = True
            writer = st["writer"]
            if writer is not None:
                writer.finish(f"stopped: {e}")
                click.echo(f"impactdem: {writer.frame} frames kept in {path}", err=True)
            _close(st)
            _fail(e, None if writer is not None else scene_path)
        except ArithmeticError as e:
            sig.busy = True
            if st["writer"] is not None:
                st["writer"].finish(f"stopped: {type(e).__name__}: {e}")
            _close(st)
            _fail(_overflow(e) if st["writer"] is None else e, scene_path)
        except MemoryError:
            sig.busy = True
            writer = st["writer"]
            if writer is not None:
                writer.finish("stopped: out of memory")
            _close(st)
            click.echo("impactdem: error: out of memory"
                       + (f"; {writer.frame} frames kept in {path}" if writer is not None else
                          " during set-up (check prints the memory estimate)"), err=True)
            sys.exit(1)
        except KeyboardInterrupt:  # only if our handler is not installed (not the main thread)
            sig.busy = True
            click.echo(cleanup("interrupted"), err=True)
            sys.exit(130)
        except BaseException as e:
            sig.busy = True
            if st["writer"] is not None:
                st["writer"].finish(f"stopped: internal error: {type(e).__name__}: {e}")
            _close(st)
            raise
    lock.release()
    bar.close()
    click.echo(f"wrote {path} ({writer.frame} frames)")
    click.echo(f"  steps: {summary['steps']}  dt: {summary['dt']:.4g} s  wall: "
               f"{summary['wall_time_s']:.2f} s  ({summary['element_steps_per_s']:.3g} "
               f"element-steps/s)")
    if "steps_per_thread_count" in summary:  # the run chose (engine/thread_choice.py)
        shares = ", ".join(f"{n} at {k}" for k, n in summary["steps_per_thread_count"].items())
        click.echo(f"  threads chosen by measured speed: steps {shares} thread(s)")
    click.echo(f"  energy balance error: {100 * summary['energy_balance_error']:.3g} %")
    if sim.lattice.axisymmetric:
        click.echo(f"  final length: {summary['length_m'] * 1e3:.4g} mm   max radius: "
                   f"{summary['max_radius_m'] * 1e3:.4g} mm (element centre + R), "
                   f"{summary['max_radius_surface_m'] * 1e3:.4g} mm (reconstructed surface)")
    if summary["strain_fallback_elements"]:
        click.echo(f"  strain recovery fell back at {summary['strain_fallback_elements']} elements")


@main.command()
@click.argument("run_path", type=click.Path(exists=True, dir_okay=False))
@click.option("-o", "--output", "out", type=click.Path(), help="PNG file (default RUN.png)")
@click.option("--frame", default=-1, show_default=True,
              help="frame index to draw (negative: from the end)")
@click.option("--fe", "fe", type=click.IntRange(min=1), default=None, metavar="N",
              help="overlay the reference FE outline run at N x 10N elements (Taylor bar: "
                   "a cylinder on a rigid wall)")
def plot(run_path, out, frame, fe):
    """Draw the deformed section (coloured by plastic strain) and the outer profile r(z)."""
    from .plot import plot_run

    try:
        click.echo(f"wrote {plot_run(run_path, out, frame=frame, fe_resolution=fe)}")
    except ImpactDEMError as e:
        _fail(e)
    except (OSError, KeyError, ValueError, IndexError) as e:
        click.echo(f"impactdem: error: {run_path}: not an impactdem run file ({e})", err=True)
        sys.exit(2)


@main.command()
def plugins():
    """List the plugins with their version and what each registers."""
    from .plugins import get_plugins

    p = get_plugins()
    for name, models in p.registered.items():
        click.echo(f"{name} ({p.versions.get(name, '?')})")
        for m in models:
            click.echo(f"    {m}")
    for f in getattr(p, "failed", ()):
        click.echo(f"{f.plugin} ({f.package}) FAILED to {f.stage}: {f.error}")
    for d in getattr(p, "duplicates", ()):
        click.echo(f"duplicate: {d}")


@main.command()
@click.argument("kind", required=False)
@click.option("--show", "show", metavar="NAME", help="print the parameters of one model")
def models(kind, show):
    """List models (of KIND), or --show NAME for parameters, units, defaults and docs."""
    import inspect

    from .errors import SceneError
    from .interfaces import KINDS
    from .params import describe
    from .plugins import get_plugins

    reg = get_plugins().registry
    if kind is not None and kind.replace("-", "_") not in KINDS:
        _fail(SceneError("KIND", "unknown model kind", value=kind, allowed=KINDS))
    kind = kind.replace("-", "_") if kind else None
    entries = reg.entries(kind)
    if show:
        entries = [e for e in entries if e.name == show]
        if not entries:
            names = sorted({e.name for e in reg.entries(kind)})
            _fail(SceneError("--show", "no such model", value=show, allowed=names))
        for e in entries:
            click.echo(f"{e.kind} {e.name!r} (plugin {e.plugin})")
            doc = inspect.getdoc(e.cls) or ""
            click.echo("  " + doc.replace("\n", "\n  "))
            for row in describe(e.cls):
                choices = f" one of {', '.join(row['choices'])}" if row["choices"] else ""
                click.echo(f"    {row['name']} [{row['units']}] = {row['default']!r}: "
                           f"{row['doc']}{choices}")
        return
    for e in entries:
        doc = (inspect.getdoc(e.cls) or "").split("\n")[0]
        click.echo(f"{e.kind:16s} {e.name:22s} {doc}  [{e.plugin}]")


@main.command()
@click.option("--links", "n_links", default=100_000, show_default=True,
              type=click.IntRange(min=100, max=50_000_000), help="approximate number of links")
@click.option("--repeat", default=5, show_default=True, type=click.IntRange(min=1, max=1000),
              help="timed repetitions (best of)")
@click.option("--threads", "n_threads", default=None, metavar="N",
              help="threads of the compiled step (default: $IMPACTDEM_THREADS, else all cores)")
def bench(n_links, repeat, n_threads):
    """Time the elastic link step against a STREAM-triad bandwidth measured in this process."""
    from .bench import run_benchmarks
    from .engine import threads as _threads

    try:
        _threads.apply(n_threads)
    except ImpactDEMError as e:
        _fail(e)
    run_benchmarks(n_links=n_links, repeat=repeat, echo=click.echo)


from .cli_fragments import register as _register_fragments  # noqa: E402
from .cli_results import register as _register_results  # noqa: E402

_register_fragments(main)
_register_results(main)


if __name__ == "__main__":
    main()
