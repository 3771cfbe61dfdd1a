"""Simulation: set a scene up (lattice, models, arrays, generated step) and run it in chunks."""

from __future__ import annotations

import math
import time as _time

import attrs
import numpy as np

from ..errors import HealthError, ModelError
from ..interfaces import ENERGY_BUCKETS, PHASES, POTENTIAL_BUCKETS, SetupContext, resolve
from ..models.strain.operator import FLAG_NONE
from . import bodies, codegen, schedule, threads, timestep
from .thread_choice import ThreadChoice

#: Intact links an element needs to keep its strain fit (and so its stress) once links have
#: broken, unless the link law says otherwise (``min_intact_links(space)``). With fewer, one-sided
#: stencils make nodal integration unstable: in uniaxial tension with ``mls-stress`` a threshold
#: of 3, 4 or 5 links injected energy at the breaks (balance -18 %, -4.7 %, -0.6 %), 6 closes it to
#: 0.08 % (docs/validation.md §failure). An element next to a crack becomes a stress-free particle.
MIN_INTACT_LINKS = 6


def _pair_keys(pairs: np.ndarray, n: int) -> np.ndarray:
    """One int64 key per unordered element pair (rows of ``pairs``), for sorted lookups."""
    return np.minimum(pairs[:, 0], pairs[:, 1]) * n + np.maximum(pairs[:, 0], pairs[:, 1])


class Simulation:
    """A scene ready to run. ``arrays`` holds the whole state as structure-of-arrays."""

    def __init__(self, scene, plugins=None):
        from ..plugins import get_plugins

        self.scene = scene
        self.plugins = plugins or get_plugins(scene.plugins)
        shape = scene.shape
        self.lattice = lat = shape.build_lattice(scene.lattice) \
            if hasattr(shape, "build_lattice") else scene.lattice.build(shape)
        #: one group of step models per body when the bodies have their own (engine/bodies.py)
        self.groups = groups = bodies.body_groups(scene, lat)
        mat = bodies.MaterialField(groups, lat.n_elements) if groups else scene.material
        X = lat.positions
        if hasattr(shape, "initial_velocity"):
            v = shape.initial_velocity(lat, scene.initial.velocity)
        else:
            v = np.zeros_like(X)
            v[:] = scene.initial.velocity
        self.arrays = a = {
            "x": X.copy(), "X": X.copy(), "v": v, "f": np.zeros_like(X),
            "mass": mat.density * lat.volume, "volume": lat.volume.copy(),
            "links": lat.links.copy(), "energy": np.zeros(len(ENERGY_BUCKETS)),
        }
        self.notes: list[str] = []
        #: arrays that change during a run (the rest are constants): what a restart must save
        self.state_names: set[str] = {"x", "v", "f", "energy"}
        self.kernels, self.derived, self._omega2_extra = [], {}, 0.0
        self.outputs: dict[str, tuple] = {}
        #: output name -> [(group, array name, column)] when bodies have their own models
        self._group_outputs: dict[str, list] = {}
        self._group_arrays, self._group_strain = [], []
        self.strain_model = None
        self._has_failure = scene.failure is not None or any(g.scene.failure is not None
                                                             for g in groups)
        if groups:
            self._setup_groups()
            self.models = _step_models(scene, None, skip=bodies.GROUP_KINDS)
        else:
            self.strain_model = self._strain_for(scene, lat)
            self.models = _step_models(scene, self.strain_model)
        models_by_kind = {p: m for p, _, m in self.models}
        for _, _, model in self.models:  # every refusal before any set-up or compilation
            model.validate(scene)
        for prefix, key, model in self.models:
            ctx = SetupContext(scene=scene, lattice=lat, material=mat, arrays=a,
                               models=models_by_kind, key=key)
            self._add_setup(prefix, key, model, model.setup(ctx))
        kernels = self.kernels
        if self._has_failure:
            self._refuse_unmasked(kernels)
            self._add_failure_arrays()
        if groups:
            self._add_group_views()
        if scene.contact is not None:
            self._add_contact_arrays(SetupContext(scene=scene, lattice=lat, material=mat,
                                                  arrays=a, models=models_by_kind,
                                                  key="contact"))
        kernels.sort(key=lambda pk: PHASES.index(pk[1].phase))
        names = set(codegen.CORE_ARRAYS)
        if scene.contact is not None:
            names.update(("pair_xref", "pair_skin"))
        for prefix, k in kernels:
            if k.phase == "link":  # the engine-written loop's own arrays (of the body group)
                names.update(codegen.scoped(n, k.scope) for n in ("x", "f", "links"))
                names.update(codegen.scoped(n, k.scope) for n in codegen.LINK_LOOP_ARRAYS
                             if codegen.scoped(n, k.scope) in a)
            for s in k.args:
                if s in codegen.SCALARS:
                    continue
                if s in codegen.SCHEDULES:  # made by the step from an array it must have
                    s = codegen.SCHEDULES[s]
                full = resolve(prefix, s)
                if full not in a:
                    raise ModelError(prefix, f"kernel {k.module}.{k.name} asks for array "
                                     f"{s!r}, which no model of this scene provides")
                names.add(full)
        # recomputed at every force evaluation, but read between steps (the time step reads F,
        # the output F, P and sigma): a restart restores them rather than re-evaluating
        self.state_names.update(k for k in ("F", "P", "sigma", "link_f", "link_e") if k in a)
        self.arg_names = sorted(names)
        parallel = threads.parallel_for(lat.n_elements)
        self.module = codegen.build(kernels, self.arg_names, dim=X.shape[1], parallel=parallel)
        # no count asked for: the run picks 1 or all threads by measured speed (thread_choice)
        self._thread_choice = parallel and threads.chosen_by_run()
        #: between-chunk controllers the step's models offer (engine/controller.py); none for
        #: most scenes, which then run no extra Python between chunks
        self.controllers = [m.controller(p) for p, _, m in self.models
                            if callable(getattr(m, "controller", None))]
        self.time = 0.0
        self._setup_time_step()

    # -- set-up -------------------------------------------------------------------------------
    def _strain_for(self, scene, lattice):
        """The scene's strain recovery, or least squares when the link law needs one."""
        strain = scene.strain_recovery
        needs = getattr(scene.link_law, "needs_strain_recovery", lambda space: False)
        if strain is None and needs(lattice.space):
            strain = self.plugins.registry.get("strain_recovery", "least-squares").cls()
            self.notes.append(f"link law {scene.link_law.name!r} needs a strain recovery in "
                              f"{lattice.space}; using 'least-squares'")
        return strain

    def _add_setup(self, prefix, key, model, setup, arrays=None, rename=None, scope="",
                   label="") -> None:
        """Book one model's set-up: its arrays (as ``prefix.name``), kernels, derived values,
        time-step bound and outputs. ``arrays``/``rename``/``scope``: those of a body group
        (the group's own array dict, the kernel-argument renaming, the group's scope)."""
        a = self.arrays
        local = a if arrays is None else arrays
        local.update(setup.shared)
        if arrays is None:
            a.update(setup.shared)
        for name, arr in setup.arrays.items():
            local[f"{prefix}.{name}"] = arr
            if arrays is not None:
                a[f"{scope}_{prefix}.{name}"] = arr
        own = setup.arrays if setup.state is None else setup.state
        full = f"{scope}_{prefix}" if scope else prefix
        self.state_names.update(f"{full}.{name}" for name in own)
        for k in setup.kernels:
            if rename is not None:
                k = attrs.evolve(k, args=tuple(rename(s) for s in k.args),
                                 zero=tuple(rename(z) for z in k.zero), scope=scope)
            self.kernels.append((full, k))
        for k, val in setup.derived.items():
            self.derived[f"{label}{key} ({model.name}): {k}"] = val
        self._omega2_extra += setup.omega2_bound
        for name, (arr, col, units, long_name) in setup.outputs.items():
            if rename is None:
                self.outputs[name] = (resolve(prefix, arr), col, units, long_name)
            else:
                target = f"{full}.{arr[5:]}" if arr.startswith("self.") else rename(arr)
                self._group_outputs.setdefault(name, []).append((scope, target, col))
                self.outputs.setdefault(name, (target, col, units, long_name))

    def _setup_groups(self) -> None:
        """Set up every body group's own models on its own lattice, with views of the global
        arrays (engine/bodies.py); merge the per-element shared arrays into global ones."""
        a, lat = self.arrays, self.lattice
        shared = []
        for g in self.groups:
            strain = self._strain_for(g.scene, g.lattice)
            models = _step_models(g.scene, strain, only=bodies.GROUP_KINDS)
            by_kind = {p: m for p, _, m in models}
            for _, _, model in models:
                model.validate(g.scene)
            ga = {name: g.view(name, a[name]) for name in bodies.CORE}
            ga["links"] = np.ascontiguousarray(g.lattice.links)
            ga["energy"] = a["energy"]
            before = set(ga)
            own: set[str] = set()  # the group's model arrays, filled as the models set up

            def rename(name, g=g, own=own):
                if name in codegen.SCALARS or name in codegen.SCHEDULES or \
                        name in bodies.UNSLICED or \
                        name.startswith("self."):
                    return name
                return f"{g.scope}_{name}" if name in own else codegen.scoped(name, g.scope)

            for prefix, key, model in models:
                ctx = SetupContext(scene=g.scene, lattice=g.lattice, material=g.scene.material,
                                   arrays=ga, models=by_kind, key=g.keys.get(key, key))
                setup = model.setup(ctx)
                own.update(f"{prefix}.{n}" for n in setup.arrays)
                self._add_setup(prefix, g.keys.get(key, key), model, setup, arrays=ga,
                                rename=rename, scope=g.scope, label=f"{g.name}: ")
            shared.append({k: v for k, v in ga.items() if k not in before and k not in own})
            self._group_arrays.append(ga)
            self._group_strain.append(strain)
        merged = bodies.global_shared(self.groups, shared, lat.n_elements, lat.n_links)
        a.update(merged)
        for g, ga, sh in zip(self.groups, self._group_arrays, shared, strict=True):
            for name, arr in sh.items():
                ga[name] = g.view(name, merged[name]) if name in merged else arr
                a[codegen.scoped(name, g.scope)] = ga[name]
        # the scene-level models (a wall's deformed end offset) read one operator
        a.update(bodies.joined_operator(self.groups, self._group_arrays, lat.n_elements))

    def _add_group_views(self) -> None:
        """The views the body groups' kernels ask for (``x@g1``: body 1's rows of x), made now
        that the failure arrays exist; the engine-written link loops also get the group's x, f,
        links (local indices) and link-loop arrays."""
        a = self.arrays
        ga_of = {g.scope: (g, ga) for g, ga in zip(self.groups, self._group_arrays, strict=True)}
        for _, k in self.kernels:
            if not k.scope:
                continue
            g, ga = ga_of[k.scope]
            wanted = [s for s in k.args if s.endswith(f"@{k.scope}")]
            if k.phase == "link":
                wanted += [codegen.scoped(n, k.scope) for n in ("x", "f", "links")]
                wanted += [codegen.scoped(n, k.scope) for n in codegen.LINK_LOOP_ARRAYS
                           if n in a]
            for name in wanted:
                base = name[:-len(k.scope) - 1]
                if name in a:
                    continue
                if base == "links":
                    a[name] = ga["links"]
                elif base in a:
                    a[name] = g.view(base, a[base])

    # -- state access -------------------------------------------------------------------------
    def args(self) -> list[np.ndarray]:
        return [self.arrays[k] for k in self.arg_names]

    def set_state(self, name: str, value: np.ndarray) -> None:
        """Restore one state array (a restart): in place where the shape is unchanged (other
        arrays may be views of it: body groups), else replaced (variable-size state)."""
        a = self.arrays
        old = a.get(name)
        if old is not None and old.shape == value.shape and old.dtype == value.dtype:
            old[...] = value
            return
        a[name] = np.array(value, copy=True)
        for g, ga in zip(self.groups, self._group_arrays, strict=True):
            suffix = f"@{g.scope}"
            if name.endswith(suffix):
                ga[name[:-len(suffix)]] = a[name]

    def advance(self, n_steps: int, dt: float) -> float:
        """Take ``n_steps`` steps of ``dt`` [s] (no output, no dt adaptation), handling link
        breaks between compiled chunks; returns the new time [s]."""
        self.dt = dt
        while n_steps > 0:
            t, taken, broke, moved = self.module.run(n_steps, self.time, dt, *self.args())
            self.time = float(t)
            n_steps -= taken
            self._after_chunk(broke, moved)
        return self.time

    def link_loop(self, prefix: str = "link_law"):
        """The generated loop around the first ``link`` body of model ``prefix`` and its
        argument names: ``fn(*(arrays[n] for n in names))`` adds the link forces to ``f`` and
        returns the link energy [J] (benchmarks and tests call one link law alone)."""
        for k, (p, kern) in enumerate(self.kernels):
            if p == prefix and kern.phase == "link":
                fn = getattr(self.module, f"link_loop{k}")
                names = [n for n in codegen.link_loop_params(p, kern, self.arg_names)]
                return fn, names
        raise KeyError(f"model {prefix!r} has no link body in this scene")

    def compute_forces(self) -> np.ndarray:
        """Evaluate all forces at the current state; returns the force array (n, 2) [N]. Called
        with dt = 0, so that history variables that integrate over a step (friction springs,
        dissipation) do not advance: it can be called any number of times between steps."""
        self.module.forces(self.time, 0.0, *self.args())
        return self.arrays["f"]

    def output_field(self, name: str) -> np.ndarray:
        """Current values of a model-declared output field (see ``Setup.outputs``); with body
        groups, each body's own (NaN on the bodies whose models do not declare it)."""
        arr, col, _, _ = self.outputs[name]
        a = self.arrays[arr]
        if name not in self._group_outputs:
            return a if col is None else a[:, col]
        out = np.full((self.lattice.n_elements,) + (a.shape[1:] if col is None else ()),
                      np.nan)
        scopes = {g.scope: g for g in self.groups}
        for scope, arr, col in self._group_outputs[name]:
            g, values = scopes[scope], self.arrays[arr]
            out[g.e0:g.e1] = values if col is None else values[:, col]
        return out

    def energies(self) -> dict[str, float]:
        e = self.arrays["energy"]
        a = self.arrays
        e[0] = 0.5 * float(np.sum(a["mass"][:, None] * a["v"] ** 2))
        out = {b: float(e[i]) for i, b in enumerate(ENERGY_BUCKETS)}
        # everything held or spent, minus the work boundaries did on the body
        out["total"] = sum(v for b, v in out.items() if b != "boundary_work") \
            - out["boundary_work"]
        return out

    # -- failure: topology events between chunks ------------------------------------------------
    def _add_failure_arrays(self) -> None:
        """Link mask, break records, per-link force vector and free-element mask (failure
        scenes only; a scene without a failure model allocates none of them)."""
        a, lat = self.arrays, self.lattice
        n, m = lat.n_elements, lat.n_links
        a["intact"] = np.ones(m, dtype=np.uint8)
        a["break_time"] = np.full(m, np.nan)
        a["break_mode"] = np.zeros(m, dtype=np.int8)
        a["link_f"] = np.zeros((m, lat.positions.shape[1]))
        a["free"] = np.zeros(n, dtype=np.uint8)
        a["damage"] = np.zeros(n)
        a["fragment"] = np.zeros(n, dtype=np.int64)
        if lat.axisymmetric:
            a["hoop_crack"] = np.zeros(n)
            a["hoop_time"] = np.full(n, np.nan)
            self._hoop_seen = np.zeros(n, dtype=bool)  # rings whose onset has been booked
            self.state_names.update(("hoop_crack", "hoop_time"))
            self.outputs["hoop_crack"] = ("hoop_crack", None, "1", "smeared hoop crack strain "
                                          "(rings cracked along meridians)")
            self.outputs["hoop_time"] = ("hoop_time", None, "s", "time the ring cracked along "
                                         "its meridians (the hoop event; NaN: not cracked)")
        self._intact_seen = np.ones(m, dtype=bool)
        self.state_names.update(("intact", "break_time", "break_mode", "free", "damage",
                                 "fragment"))
        strain_names = ("strain.ptr", "strain.idx", "strain.grad", "strain.sign", "strain.flag",
                        "strain.rows")
        scopes = [""] + [g.scope for g in self.groups]  # the joined operator and the bodies' own
        self.state_names.update(codegen.scoped(k, sc) for k in strain_names for sc in scopes
                                if codegen.scoped(k, sc) in a)
        failures = [self.scene.failure] + [g.scene.failure for g in self.groups]
        modes = {}
        for model in failures:
            modes.update(getattr(model, "modes", {}))
        self.link_outputs = {
            "break_time": ("s", "time the link broke (NaN: intact)"),
            "break_mode": ("1", "how the link broke: 0 intact, "
                           + ", ".join(f"{k} {v}" for k, v in sorted(modes.items()))),
        }
        if "link_scale" in a:
            self.state_names.add("link_scale")
            self.link_outputs["link_damage"] = ("1", "softening damage of the link (1 - force "
                                                     "scale; 1 when broken)")
        self.outputs.update({
            "damage": ("damage", None, "1", "fraction of the element's links that are broken"),
            "fragment": ("fragment", None, "1", "fragment id (connected components of intact "
                                                "links)"),
            "free": ("free", None, "1", "1: element with too few intact neighbours for a "
                                        "strain fit (a free ring / particle without stress)"),
        })
        self.always_outputs = tuple(k for k in ("damage", "fragment", "free", "hoop_crack",
                                                "hoop_time")
                                    if k in self.outputs)
        self.events: list[tuple[float, int, int]] = []
        self._update_topology_outputs()

    def _after_chunk(self, broke: int, moved: int) -> None:
        """Events between compiled chunks: links broke (topology, operator rows, fracture
        energy) and/or the contact list is due (an element moved skin/2, or links broke); then
        the models' controllers (engine/controller.py) see the state after those events."""
        if broke:
            self._links_broken()  # rebuilds the contact list itself
        elif moved and "pairs" in self.arrays:
            self._rebuild_contacts()
        for c in self.controllers:
            c.after_chunk(self, broke)

    # -- contact: candidate pairs of variable size, with their history -------------------------
    def _add_contact_arrays(self, ctx) -> None:
        """Candidate pairs (m, 2), their per-pair state (m, history_width), the positions at the
        last build and half the skin [m]; m changes at every rebuild."""
        from .neighbours import exclusion_csr

        model, a = self.scene.contact, self.arrays
        width = int(model.history_width)
        self._contact_range = float(model.cutoff(ctx))
        # bodies at their own resolution: a pair's range scales with R_i + R_j (the model's
        # range is given for two elements of the lattice's R, the smallest)
        self._range_scale = None
        if self.lattice.element_radius is not None:
            self._range_scale = self._contact_range / (2.0 * self.lattice.section_radius)
            self._contact_range = self._range_scale * 2.0 * float(self.lattice.radii().max())
        skin = model.skin * self.lattice.section_radius
        a["pairs"] = np.zeros((0, 2), dtype=np.int64)
        a["pair_state"] = np.zeros((0, width))
        a["pair_range"] = np.zeros(0)
        a["pair_xref"] = a["x"].copy()
        a["pair_skin"] = np.array([0.5 * skin])
        self._skin = skin
        self.contact_rebuilds = 0
        self._exclusions = exclusion_csr(self.lattice.n_elements, a["links"])
        links, X = a["links"], a["X"]
        keys = _pair_keys(links, len(X))
        order = np.argsort(keys)
        self._link_keys = keys[order]
        self._link_order = order
        rest = np.linalg.norm(X[links[:, 1]] - X[links[:, 0]], axis=1)
        self._link_rest = rest[order]
        self.state_names.update(("pairs", "pair_state", "pair_xref", "pair_range"))
        if "intact" in a:  # links can break: the range their pairs will take (theory §10.2)
            a["contact_rest"] = rest
            self.state_names.add("contact_rest")
        self._rebuild_contacts()

    def _rebuild_contacts(self) -> None:
        from .neighbours import candidate_pairs, exclusion_csr, remap_history

        a = self.arrays
        bad = ~np.isfinite(a["x"]).all(axis=1)
        if bad.any():  # the health check would say so after the chunk: say it here
            i = int(np.flatnonzero(bad)[0])
            raise HealthError(f"t = {self.time:.6g} s: position of element {i} (reference "
                              f"{a['X'][i].tolist()} m) is not finite; {int(bad.sum())} elements "
                              f"affected. The step is unstable: lower time.safety_factor or check "
                              f"the model combination.")
        if "intact" in a:
            self._exclusions = exclusion_csr(self.lattice.n_elements, a["links"],
                                             a["intact"].astype(bool))
        pairs = candidate_pairs(a["x"], self._contact_range + self._skin, *self._exclusions)
        a["pair_state"] = remap_history(a["pairs"], a["pair_state"], pairs)
        a["pairs"] = pairs
        a["pair_range"] = self._pair_ranges(pairs)
        a["pair_xref"][:] = a["x"]
        self.contact_rebuilds += 1

    def _pair_ranges(self, pairs: np.ndarray) -> np.ndarray:
        """Contact range of every candidate pair [m] (docs/theory.md §10.2): the model's range
        2R; for a pair across a broken link its rest length if shorter (on a perturbed or fitted
        lattice a broken link would otherwise start in contact, overlapping), or the distance
        at which its contact pushes with the force the link had when it broke, if shorter still
        (a link broken in compression: ``_touch_at_break``); for never-linked
        elements of one fragment (one body without failure) that lay within the model's
        ``neighbour_distance`` x 2R in the reference lattice, ``neighbour_range`` x 2R."""
        a, model = self.arrays, self.scene.contact
        rng = np.full(len(pairs), self._contact_range)
        if not len(pairs):
            return rng
        i, j = pairs[:, 0], pairs[:, 1]
        if self._range_scale is not None:
            radii = self.lattice.element_radius
            rng = self._range_scale * (radii[i] + radii[j])
        keys = _pair_keys(pairs, len(a["x"]))
        pos = np.minimum(np.searchsorted(self._link_keys, keys), len(self._link_keys) - 1)
        linked = self._link_keys[pos] == keys if len(self._link_keys) else \
            np.zeros(len(pairs), dtype=bool)
        rest = a["contact_rest"][self._link_order] if "contact_rest" in a else self._link_rest
        rng[linked] = np.minimum(rng[linked], rest[pos[linked]])
        factor = getattr(model, "neighbour_range", 1.0)
        if factor < 1.0:
            label = a["fragment"] if "fragment" in a else getattr(self.lattice, "body", None)
            same = np.ones(len(pairs), dtype=bool) if label is None else label[i] == label[j]
            X = a["X"]
            near = np.sum((X[j] - X[i]) ** 2, axis=1) < (
                model.neighbour_distance * 2.0 * self.lattice.section_radius) ** 2
            rng[same & ~linked & near] *= factor
        return rng

    def _refuse_unmasked(self, kernels) -> None:
        """With failure, every loop over the links must skip broken ones: only link bodies
        (phase ``link``, loop written by the engine) and failure kernels may read ``links``."""
        for prefix, k in kernels:
            if codegen.scoped("links", k.scope) in k.args and k.phase not in ("link", "failure"):
                raise ModelError(f"{prefix}", f"kernel {k.module}.{k.name} loops over the links "
                                 f"itself, so it cannot skip broken ones; a model used with a "
                                 f"failure criterion must give a per-link body (phase 'link', "
                                 f"docs/plugins.md)")
        strains = [(self.strain_model, "strain_recovery")] + [
            (st, g.keys["strain_recovery"]) for g, st in zip(self.groups, self._group_strain,
                                                           strict=True)
            if g.scene.failure is not None]
        for strain, key in strains:
            if strain is not None and not callable(getattr(strain, "rebuild", None)):
                raise ModelError(f"{key}.model", f"strain recovery {strain.name!r} cannot "
                                 f"follow broken links (it has no rebuild method)",
                                 value=strain.name)

    def link_output(self, name: str) -> np.ndarray:
        """Current values of a per-link output field (``link_outputs``)."""
        if name == "link_damage":
            return 1.0 - self.arrays["link_scale"]
        return self.arrays[name]

    def _update_topology_outputs(self) -> None:
        from ..analysis.fragments import fragment_labels

        a, n = self.arrays, self.lattice.n_elements
        intact = a["intact"].astype(bool)
        links = a["links"]
        total = np.bincount(links.ravel(), minlength=n)
        broken = np.bincount(links[~intact].ravel(), minlength=n)
        a["damage"][:] = broken / np.maximum(total, 1)
        a["fragment"][:] = fragment_labels(n, links, intact)

    def _links_broken(self) -> None:
        """Links broke (or rings cracked along their meridians) in the last step: rebuild the
        strain operator rows they affect, mark elements left without a fit as free, recompute
        the forces, and book the potential energy released by the topology change as fracture
        energy (docs/theory.md §9)."""
        a = self.arrays
        intact = a["intact"].astype(bool)
        new = np.flatnonzero(self._intact_seen & ~intact)
        cracked = np.isfinite(a["hoop_time"]) if "hoop_time" in a else None
        rings = np.flatnonzero(cracked & ~self._hoop_seen) if cracked is not None else new[:0]
        if new.size == 0 and rings.size == 0:
            return
        for l in new:
            self.events.append((float(a["break_time"][l]), int(l), int(a["break_mode"][l])))
        e = a["energy"]
        held = [ENERGY_BUCKETS.index(b) for b in POTENTIAL_BUCKETS]
        # potential energy with the old topology (links intact, new rings not hoop-cracked) at
        # the current state
        mask = a["intact"].copy()
        a["intact"][:] = self._intact_seen
        onset = a["hoop_time"][rings].copy() if rings.size else None
        if rings.size:
            a["hoop_time"][rings] = np.nan
        self.compute_forces()
        before = float(e[held].sum())
        a["intact"][:] = mask
        if rings.size:
            a["hoop_time"][rings] = onset
            self._hoop_seen = cracked
        self._intact_seen = intact.copy()
        self._update_topology_outputs()  # fragment ids first: the contact list reads them
        if "pairs" in a:  # a broken link's pair may be in contact at once: after "before"
            self._touch_at_break(new)
            self._rebuild_contacts()
        rebuilt = False
        if self.groups:
            for g, ga, strain in zip(self.groups, self._group_arrays, self._group_strain,
                                     strict=True):
                mine = new[(new >= g.l0) & (new < g.l1)] - g.l0
                if strain is not None and mine.size and "strain.ptr" in ga:
                    self._rebuild_strain(strain, g.lattice, ga, intact[g.l0:g.l1],
                                         ga["links"][mine], g.scene.link_law,
                                         self._group_put(g, ga))
                    rebuilt = True
            if rebuilt:
                a.update(bodies.joined_operator(self.groups, self._group_arrays,
                                                self.lattice.n_elements))
        elif self.strain_model is not None and "strain.ptr" in a and new.size:
            self._rebuild_strain(self.strain_model, self.lattice, a, intact, a["links"][new],
                                 self.scene.link_law, a.__setitem__)
            rebuilt = True
        if rebuilt:
            a["free"][:] = a["strain.flag"] >= FLAG_NONE
        self.compute_forces()
        after = float(e[held].sum())
        e[ENERGY_BUCKETS.index("fracture")] += before - after

    def _touch_at_break(self, new: np.ndarray) -> None:
        """The pairs of links ``new`` that broke in compression start their contact from the
        link's force, not from the range 2R (docs/theory.md §10.2): the range becomes the
        distance at the break plus the overlap at which the contact pushes with the link's
        compressive normal force (``overlap_for_force`` of the contact law; none: zero), when
        that is shorter. Elastic links keep 2R (their contact spring is the link's); a
        stress-based law, whose links carry almost nothing, starts touching, with no force and no
        energy. With 2R, an element that crushed left its pairs overlapped by the compression: a
        contact energy that appeared at the event (booked as negative fracture) and a force
        jump that the next steps integrated with a loss of dt^2 |f|^2 / (8 m) per element
        (docs/validation.md §11.12)."""
        a = self.arrays
        if "contact_rest" not in a or not new.size:
            return
        ends = a["links"][new]
        dx = a["x"][ends[:, 1]] - a["x"][ends[:, 0]]
        d = np.linalg.norm(dx, axis=1)
        # the link's force on its first element, along +d in tension (the link loop's record)
        push = np.maximum(0.0, -np.sum(a["link_f"][new] * dx, axis=1) / d)
        rest = a["contact_rest"][new]
        overlap = getattr(self.scene.contact, "overlap_for_force", None)
        if overlap is not None and push.any():
            d = d + overlap(a, ends, push, rest)
        a["contact_rest"][new] = np.minimum(rest, d)

    @staticmethod
    def _rebuild_strain(strain, lattice, arrays, intact, new_links, link_law, put) -> None:
        """Strain operator over the intact links after ``new_links`` broke; an element left
        with too few intact links for a stable fit (the link law says how many) gets no
        strain. ``put(name, array)`` stores a result."""
        for name, arr in strain.rebuild(lattice, arrays, intact, new_links).items():
            put(name, arr)
        rows = arrays.get("strain.rows")  # a link law's race-free row schedule (mls-stress)
        if rows is not None and not schedule.rows_schedule_fits(rows, arrays["strain.ptr"],
                                                                arrays["strain.idx"]):
            # kept when it still fits (a rebuild only removes entries: restarts, which restore
            # it, stay bit for bit); renewed in place otherwise
            rows[...] = schedule.pack_rows_schedule(arrays["strain.ptr"], arrays["strain.idx"])
        need = link_law.min_intact_links(lattice.space) \
            if hasattr(link_law, "min_intact_links") else MIN_INTACT_LINKS
        count = np.bincount(arrays["links"][intact].ravel(), minlength=lattice.n_elements)
        weak = np.flatnonzero((count < need) & (arrays["strain.flag"] < FLAG_NONE))
        if weak.size:
            flag = arrays["strain.flag"].copy()
            flag[weak] = FLAG_NONE
            owner = np.repeat(np.arange(flag.size), np.diff(arrays["strain.ptr"]))
            grad = arrays["strain.grad"].copy()
            grad[np.isin(owner, weak)] = 0.0
            put("strain.flag", flag)
            put("strain.grad", grad)

    def _group_put(self, g, ga):
        """Store a rebuilt array of body group ``g``: into the global array's rows where it is
        one (a view), else as the group's own."""
        def put(name, arr):
            if name in self.arrays and not bodies.group_local(name):
                ga[name][...] = arr
            else:
                ga[name] = arr
                self.arrays[codegen.scoped(name, g.scope)] = arr
        return put

    # -- time step ----------------------------------------------------------------------------
    def _apply_k(self, u: np.ndarray) -> np.ndarray:
        """K u about the current state by a finite difference of the internal forces; the
        state (including plastic variables) is restored afterwards."""
        a = self.arrays
        scale = 1e-7 * self.lattice.section_radius / max(float(np.abs(u).max()), 1e-300)
        a["x"][:] = self._x_base + scale * u
        self.module.internal_forces(0.0, 0.0, *self.args())
        ku = -(a["f"] - self._f_base) / scale
        for k, v in self._saved.items():
            a[k][...] = v
        return ku

    def calibrate_time_step(self, n_iter: int = 80) -> float:
        """Power iteration for dt_crit at the current state [s] (docs/theory.md §5)."""
        a = self.arrays
        self._saved = {k: v.copy() for k, v in a.items()}
        self._x_base = a["x"].copy()
        self.module.internal_forces(0.0, 0.0, *self.args())
        self._f_base = a["f"].copy()
        for k, v in self._saved.items():
            a[k][...] = v
        start = getattr(self, "_mode", None)
        if start is None:  # the same draw omega_max makes in 2D, in the lattice's dimension
            start = np.random.default_rng(1).standard_normal(a["x"].shape)
        w_int, self._mode = timestep.omega_max(self._apply_k, a["mass"], n_iter=n_iter,
                                               start=start)
        del self._saved, self._x_base, self._f_base
        w = math.sqrt(w_int ** 2 + self._omega2_extra * timestep.MARGIN ** 2)
        return 2.0 / w if w > 0 else math.inf

    def _setup_time_step(self) -> None:
        self.dt_crit = self.calibrate_time_step()
        scenes = [(g.lattice, g.scene) for g in self.groups] or [(self.lattice, self.scene)]
        self.dt_crit_lattice = min(timestep.lattice_estimate(lat.section_radius,
                                                             sc.material.p_wave_speed)
                                   for lat, sc in scenes)
        X, links = self.arrays["X"], self.arrays["links"]
        self._L0 = np.linalg.norm(X[links[:, 1]] - X[links[:, 0]], axis=1)
        self._all_intact = np.ones(links.shape[0], dtype=np.uint8)
        self._no_free = np.zeros(X.shape[0], dtype=np.uint8)
        self._dt_cal, self._s_cal = self.dt_crit, 1.0
        tcfg = self.scene.time
        if tcfg.dt == "auto":
            self.dt = tcfg.safety_factor * self.dt_crit
        else:
            self.dt = float(tcfg.dt)
            if self.dt > self.dt_crit:
                raise ModelError("time.dt", f"exceeds the stable limit dt_crit = "
                                 f"{self.dt_crit:.4g} s of this lattice; use dt = \"auto\" or a "
                                 f"value below it", value=self.dt)

    # -- running ------------------------------------------------------------------------------
    def frame_plan(self) -> tuple[np.ndarray, int, float]:
        """(frame times, steps per frame at the initial dt, initial dt)."""
        out, end = self.scene.output, self.scene.time.end
        interval = out.interval if out.interval > 0 else end / out.frames
        n_frames = max(1, int(round(end / interval)))
        interval = end / n_frames
        steps = max(1, math.ceil(interval / self.dt - 1e-9))
        return np.linspace(0.0, end, n_frames + 1), steps, interval / steps

    def _compression(self) -> float:
        a = self.arrays
        has_F = "F" in a
        intact = a.get("intact", self._all_intact)
        measure = timestep.compression_ratio
        if a["x"].shape[1] == 3:  # link stretch in 3D and the 3x3 F's smallest singular value
            from .compression3d import compression_ratio3 as measure
        return measure(a["x"], a["links"], intact, self._L0,
                       a["F"] if has_F else np.zeros((1, 3, 3)), has_F,
                       a.get("free", self._no_free))

    def stable_dt(self, recalibrate: bool = False) -> float:
        """Current step. dt_crit is recalibrated by power iteration at every frame (and whenever
        the lattice has compressed by 10 % since), and scaled by the compression in between:
        dt_crit(t) = dt_cal * s(t) / s_cal with s the smallest link stretch / singular value of F.
        A fixed time.dt is checked against the current limit instead."""
        s = self._compression()
        if recalibrate or s < 0.9 * self._s_cal:
            self._dt_cal, self._s_cal = self.calibrate_time_step(n_iter=30), s
        self.dt_crit_now = self._dt_cal * min(1.0, s / self._s_cal)
        if self.scene.time.dt == "auto":
            return self.scene.time.safety_factor * self.dt_crit_now
        if self.dt > self.dt_crit_now:
            raise HealthError(f"t = {self.time:.6g} s: the fixed time step {self.dt:.4g} s is "
                              f"above the current stable limit {self.dt_crit_now:.4g} s (the "
                              f"lattice has compressed to {s:.3g} of its spacing); use "
                              f'dt = "auto"')
        return self.dt

    def run(self, writer=None, progress=None, chunk: int = 200, *, checkpoint=None,
            resume: tuple[dict, dict] | None = None, stop_after_frame: int | None = None) -> dict:
        """Run to ``time.end``; write every frame to ``writer``; returns a summary dict.

        Steps are taken in compiled chunks of at most ``chunk`` steps; between chunks the step is
        adapted to the lattice compression, and the last step of a frame is shortened so frames
        fall exactly on their times. ``checkpoint(sim, frame, driver)`` is called after every
        frame written (io/checkpoint.py saves it); ``resume`` = (meta, driver) of a loaded
        checkpoint continues after its frame, bit for bit as if the run had not stopped;
        ``stop_after_frame`` ends the run after that frame (tests, staged runs).
        """
        times, _, _ = self.frame_plan()
        health = HealthMonitor(self.scene.health.energy_growth, self.scene.health.inversion,
                               self)
        if resume is None:
            self.compute_forces()
            e = self.energies()
            health.check(self, e, 0.0)
            if writer is not None:
                writer.write_frame(self, e)
            n_steps, dt_min, start = 0, math.inf, 1
            if checkpoint is not None:
                checkpoint(self, 0, self._driver_state(health, n_steps, dt_min))
        else:
            meta, driver = resume
            n_steps, dt_min = self._restore_driver_state(health, meta, driver)
            start = meta["frame"] + 1
            e = self.energies()
        choice = ThreadChoice(threads.current()) if self._thread_choice else None
        t0 = _time.perf_counter()
        try:
            for k in range(start, times.size):
                frame_steps = 0
                first = k > 1
                while self.time < times[k] * (1.0 - 1e-12):
                    dt = self.stable_dt(recalibrate=first)
                    first = False
                    remaining = times[k] - self.time
                    n = min(chunk, max(1, math.ceil(remaining / dt - 1e-9)))
                    if n * dt >= remaining * (1.0 - 1e-12):
                        dt = remaining / n
                    self.dt = dt
                    dt_min = min(dt_min, dt)
                    while n > 0:  # the chunk, in pieces when the thread choice probes
                        piece = n if choice is None else choice.before_chunk(n)
                        t, taken, broke, moved = self.module.run(piece, self.time, dt, *self.args())
                        if choice is not None:
                            choice.after_chunk(taken)
                        self.time = float(t)
                        frame_steps += taken
                        n -= taken
                        self._after_chunk(broke, moved)
                        if broke or moved:
                            break  # the chunk ended early: the next one re-plans the step
                self.time = float(times[k])
                n_steps += frame_steps
                e = self.energies()
                health.check(self, e, self.time)
                if writer is not None:
                    writer.write_frame(self, e)
                if checkpoint is not None and (k % max(1, self.scene.output.checkpoint_every) == 0
                                               or k == times.size - 1):
                    checkpoint(self, k, self._driver_state(health, n_steps, dt_min))
                if progress is not None:
                    progress(self.time, frame_steps)
                if stop_after_frame is not None and k >= stop_after_frame:
                    break
        finally:  # numba back at the count the run started with, however it ends
            if choice is not None:
                choice.restore()
        wall = _time.perf_counter() - t0
        summary = {"steps": n_steps, "dt": self.dt, "dt_min": dt_min, "wall_time_s": wall,
                   "element_steps_per_s": n_steps * self.lattice.n_elements / max(wall, 1e-12),
                   "energy": e, "energy_balance_error": health.balance_error(e),
                   "inverted_triangles": health.inverted,
                   "first_inversion_s": health.first_inversion}
        if "pairs" in self.arrays:
            summary["contact_rebuilds"] = self.contact_rebuilds
        if choice is not None:
            summary["steps_per_thread_count"] = dict(choice.steps_at)
        summary.update(self.observables())
        for c in self.controllers:
            summary.update(c.report(self))
        return summary

    def _driver_state(self, health, n_steps: int, dt_min: float) -> dict:
        """What the driver needs besides the state arrays to go on exactly (io/checkpoint)."""
        d = {"time": self.time, "dt": self.dt, "n_steps": n_steps, "dt_min": dt_min,
             "dt_cal": self._dt_cal, "s_cal": self._s_cal,
             "dt_crit_now": getattr(self, "dt_crit_now", self.dt_crit),
             "health_e0": health.e0, "health_scale": health.scale,
             "health_inverted": health.inverted, "health_first_inversion": health.first_inversion,
             "contact_rebuilds": getattr(self, "contact_rebuilds", 0)}
        if getattr(self, "_mode", None) is not None:
            d["mode"] = self._mode
        if hasattr(self, "_hoop_seen"):
            d["hoop_seen"] = self._hoop_seen
        if hasattr(self, "_intact_seen"):
            d["intact_seen"] = self._intact_seen
            d["events"] = np.asarray(self.events, dtype=float).reshape(-1, 3)
        for i, c in enumerate(self.controllers):
            d[f"controller{i}"] = c.state()
        return d

    def _restore_driver_state(self, health, meta: dict, driver: dict) -> tuple[int, float]:
        self.time, self.dt = float(meta["time"]), float(meta["dt"])
        self._dt_cal, self._s_cal = float(meta["dt_cal"]), float(meta["s_cal"])
        self.dt_crit_now = float(meta["dt_crit_now"])
        health.e0, health.scale = meta["health_e0"], float(meta["health_scale"])
        health.inverted = int(meta["health_inverted"])
        health.first_inversion = float(meta["health_first_inversion"])
        if "pairs" in self.arrays:
            self.contact_rebuilds = int(meta["contact_rebuilds"])
        if "mode" in driver:
            self._mode = driver["mode"]
        if "hoop_seen" in driver:
            self._hoop_seen = driver["hoop_seen"].astype(bool)
        if "intact_seen" in driver:
            self._intact_seen = driver["intact_seen"].astype(bool)
            self.events = [(float(t), int(l), int(m)) for t, l, m in driver["events"]]
        for i, c in enumerate(self.controllers):
            c.restore(driver[f"controller{i}"])
        return int(meta["n_steps"]), float(meta["dt_min"])

    def observables(self) -> dict:
        """Scene observables (docs/theory.md §8): length L_f = max(z + c F_zz) - min(z - c F_zz)
        with c the centre-to-end-face offset carried by the element's recovered F, and the
        maximum radius two ways: element centre + R (the convention of the paper's Table 1
        comparison) and the reconstructed surface, the outer cell edge carried by F,
        r + F_rr sqrt(3)R/2. Without a strain recovery (no F) the offsets are rigid and the edge
        follows the ring's hoop stretch r/r0."""
        x = self.arrays["x"]
        lat = self.lattice
        F = self.arrays.get("F")
        # end faces and outer edges carried by the recovered F where there is one (validation
        # §12: the wall row compresses below its rigid offsets; analysis/taylor_accuracy.py)
        ax = x.shape[1] - 1  # the body's axis: 1 in 2D, z in 3D
        off = lat.surface_offset * (F[:, ax, ax] if F is not None else 1.0)
        out = {"length_m": float(np.max(x[:, ax] + off) - np.min(x[:, ax] - off)),
               "strain_fallback_elements": int(np.count_nonzero(self.arrays.get("strain.flag", 0)))}
        if lat.axisymmetric and "outer" in lat.faces:
            outer = lat.faces["outer"]
            r0 = lat.positions[outer, 0]
            if lat.element_radius is None:
                edge = r0 + 0.5 * math.sqrt(3.0) * lat.section_radius
                out["max_radius_m"] = float(np.max(x[:, 0]) + lat.section_radius)
            else:  # bodies at their own resolution
                edge = r0 + 0.5 * math.sqrt(3.0) * lat.element_radius[outer]
                out["max_radius_m"] = float(np.max(x[:, 0] + lat.element_radius))
            out["max_radius_surface_m"] = float(np.max(
                x[outer, 0] + F[outer, 0, 0] * (edge - r0) if F is not None
                else x[outer, 0] * edge / r0))
        return out


def _step_models(scene, strain, only=None, skip=()) -> list[tuple[str, str, object]]:
    """(array prefix, scene key, model) of the models that contribute to the step, in the order
    of the kinds table; the material joins (after the strain recovery) only when the link law
    asks for its stress update. Shapes and lattices only build the geometry. ``only`` /
    ``skip``: the kinds to keep / leave out (body groups, engine/bodies.py)."""
    def keep(kind):
        return (only is None or kind in only) and kind not in skip

    models = []
    for spec, key, model in scene.models():
        if spec.kind in ("shape", "lattice", "material", "strain_recovery") or \
                not keep(spec.kind):
            continue
        prefix = key.replace(".", "") if spec.many else spec.kind
        models.append((prefix, key, model))
    if getattr(scene.link_law, "needs_stress", False) and keep("material"):
        models.insert(0, ("material", "material", _StressOf(scene.material)))
    if strain is not None and keep("strain_recovery"):
        models.insert(0, ("strain_recovery", "strain_recovery", strain))
    return models


@attrs.frozen
class _StressOf:
    """Adapter: the material's stress update as a model of the step (only when asked for)."""

    material: object

    @property
    def name(self) -> str:
        return self.material.name

    def validate(self, scene) -> None:
        from ..contracts.material import problems

        missing = problems(type(self.material))
        if missing:
            raise ModelError("material.model", f"link law {scene.link_law.name!r} needs a "
                             f"material with a stress update; {self.material.name!r}: "
                             + "; ".join(missing), value=self.material.name)

    def setup(self, ctx):
        return self.material.stress_setup(ctx)


def lattice_triangles(n: int, links: np.ndarray) -> np.ndarray:
    """(t, 3) int64: every triple of mutually linked elements (the lattice's triangles)."""
    from ..models.strain.operator import neighbour_csr

    ptr, idx = neighbour_csr(n, links)
    nbrs = [set(idx[ptr[i]:ptr[i + 1]].tolist()) for i in range(n)]
    tri = [(i, j, k) for i in range(n) for j in nbrs[i] if j > i
           for k in nbrs[i] & nbrs[j] if k > j]
    return np.asarray(tri, dtype=np.int64).reshape(-1, 3)


def signed_areas(x: np.ndarray, tri: np.ndarray) -> np.ndarray:
    a, b, c = x[tri[:, 0]], x[tri[:, 1]], x[tri[:, 2]]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


class HealthMonitor:
    """NaN/Inf, energy-growth and lattice-inversion checks at every frame (stop instead of
    writing garbage)."""

    #: Warn (once) when the fracture bucket is below minus this fraction of the largest energy
    #: of the run: topology events put energy in (a break that leaves more potential energy than
    #: it removes; mls-stress-3d after its first break reached -2.4 x the work, validation
    #: §13.12). Not a stop: a small negative fracture is known for crushed rings with elastic
    #: links (their contacts hold slightly more than the links released: -2.3 % of the input,
    #: validation §11.5, §11.12). The total's fall is not
    #: used: constraints that hold elements fixed remove energy that is not booked.
    NEGATIVE_FRACTURE_WARNING = 0.1

    def __init__(self, growth: float, inversion: str = "off", sim=None):
        self.growth = growth
        self.warned = False
        self.e0 = None
        self.scale = 0.0
        self.inversion = inversion
        self.inverted = 0
        self.first_inversion = math.nan
        self._tet = None  # 3D: the lattice's tetrahedra (engine/inversion3d.py)
        if self.inversion != "off" and sim is not None and sim.arrays["X"].shape[1] == 3:
            from .inversion3d import TetrahedronCheck

            self._tet = TetrahedronCheck.build(sim.arrays["X"], sim.arrays["links"])
        elif self.inversion != "off" and sim is not None:
            a = sim.arrays
            self._tri = lattice_triangles(sim.lattice.n_elements, a["links"])
            self._ref_sign = np.sign(signed_areas(a["X"], self._tri))
            li = {tuple(p): k for k, p in enumerate(a["links"].tolist())}
            self._tri_links = np.array([[li[(t[0], t[1])], li[(t[1], t[2])], li[(t[0], t[2])]]
                                        for t in self._tri.tolist()], dtype=np.int64
                                       ).reshape(-1, 3)

    def check_inversion(self, sim, t: float) -> None:
        """Count the triangles (3D: tetrahedra) of intact links whose orientation has
        flipped."""
        if self.inversion == "off":
            return
        a = sim.arrays
        if self._tet is not None:
            count, i = self._tet.count(a["x"], a.get("intact"))
            what = "tetrahedra"
        else:
            if self._tri.shape[0] == 0:
                return
            flipped = signed_areas(a["x"], self._tri) * self._ref_sign <= 0.0
            if "intact" in a:
                flipped &= a["intact"][self._tri_links].all(axis=1)
            count = int(flipped.sum())
            i = int(self._tri[np.flatnonzero(flipped)[0], 0]) if count else -1
            what = "triangles"
        if count == 0:
            return
        if self.inverted == 0:
            self.first_inversion = t
            msg = (f"t = {t:.6g} s: {count} lattice {what} are inverted (the material has "
                   f"passed through itself; first near element {i}, reference "
                   f"{a['X'][i].tolist()} m). Use a contact law so that unlinked elements "
                   f"repel, a finer lattice or a smaller step; health.inversion = \"warn\" "
                   f"goes on regardless")
            if self.inversion == "stop":
                raise HealthError(msg)
            import warnings

            warnings.warn(msg, RuntimeWarning, stacklevel=2)
        self.inverted = max(self.inverted, count)

    def _warn_negative_fracture(self, e: dict, t: float) -> None:
        fracture = e.get("fracture", 0.0)
        if self.warned or self.scale <= 0.0 \
                or fracture >= -self.NEGATIVE_FRACTURE_WARNING * self.scale:
            return
        import warnings

        self.warned = True
        warnings.warn(f"t = {t:.6g} s: the fracture energy is negative ({fracture:.4g} J, "
                      f"{100 * fracture / self.scale:.3g} % of the largest energy of the run): "
                      f"topology events left more potential energy than they removed, so the "
                      f"results are suspect (docs/validation.md §13.12); lower "
                      f"time.safety_factor, refine, or check the model combination",
                      RuntimeWarning, stacklevel=3)

    def balance_error(self, e: dict) -> float:
        return (e["total"] - self.e0) / self.scale if self.scale > 0 else 0.0

    def check(self, sim: Simulation, e: dict, t: float) -> None:
        a = sim.arrays
        for name in ("x", "v"):
            bad = ~np.isfinite(a[name]).all(axis=1)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise HealthError(f"t = {t:.6g} s: {'position' if name == 'x' else 'velocity'} of "
                                  f"element {i} (reference {a['X'][i].tolist()} m) is not finite; "
                                  f"{int(bad.sum())} elements affected. The step is unstable: "
                                  f"lower time.safety_factor or check the model combination.")
        self.check_inversion(sim, t)
        if self.e0 is None:
            self.e0 = e["total"]
        self.scale = max(self.scale, e["kinetic"] + e["elastic"] + e["boundary_potential"],
                         abs(e["boundary_work"]), abs(e["plastic_work"]))
        err = self.balance_error(e)
        self._warn_negative_fracture(e, t)
        if err > self.growth:
            raise HealthError(f"t = {t:.6g} s: total energy grew by {100 * err:.3g} % of the "
                              f"largest energy in the run (limit health.energy_growth = "
                              f"{self.growth:g}); the run is unstable. Lower time.safety_factor "
                              f"or use a formulation that is stable for this material.")
