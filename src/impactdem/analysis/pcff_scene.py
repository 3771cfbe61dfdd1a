"""Scene of the alumina post-compressive-failure fragmentation (PCFF) study (issue 8).

A brittle alumina specimen (physics.md §5.2 values) between a fixed lower platen and an upper
platen driven at constant speed, as a scene dict for ``impactdem.analysis.scenes.make`` or a TOML
file (``examples/alumina_pcff*.toml`` are written from here by ``benchmarks/alumina_pcff.py
--write-examples``).

- **Specimen** (an assumption: the sources give no dimensions): diameter D, height 2D; D = 5 mm
  (default) and 10 mm for the size effect. Axisymmetric: a cylinder (ring elements); plane
  strain: the axial section D x 2D (a prism, the twin).
- **Lower platen**: a fixed rigid wall with Coulomb friction ``friction`` (the platen friction
  parameter). **Upper platen**: the top element row moves down at ``speed`` [m/s] after a ramp
  over ``ramp_transits`` axial wave transits H/c_0, axially only (frictionless upper platen).
- **Failure**: ``max-stress``: links break in tension at Weibull-distributed strengths
  (characteristic sigma_t at the fixed reference volume ``PCFFConfig.reference_volume``,
  modulus m, ``seed``); an element whose
  smallest principal stress is below -sigma_c loses all its links (crushing). Elastic links
  (the paper's eq. (1); nu = 0.22 <= 1/4 is stable), regular lattice.
- **Contact** ``coulomb`` between unlinked elements with the same friction (fragments collide
  and slide) and quasi-static ``steps_per_contact = 2``.
- **Quasi-static route** ``quasi_static``: ``none``, the platen at constant speed throughout;
  ``relax``, the ``controlled-velocity`` boundary (models/relaxation.py): after an isolated
  pre-peak break (none other within ``relax_window`` D/c_L) the platen stops over
  ``relax_ramp`` H/c_0, the specimen is damped (c = pi c_0 / H) until KE/U <
  ``relax_ke_ratio``, and the platen restarts over the same ramp; a cascade is never damped and
  the controller is off after the peak (docs/theory.md §12). The run may get
  ``relax_budget`` H/c_0 more time for the holds (default 0: a run with holds ends at a smaller
  platen travel, by ``speed`` x the integral of (1 - speed factor) over time).
- **Output**: position, velocity and force every frame (the platen force is the driven row's
  force, analysis/pcff.py).
- **Time**: the run ends at ``end_strain`` x sigma_c/E of nominal strain (half the ramp
  counted); frames every ``frame_interval`` [s].
- **Load axis** (plane strain): along x by default, across the lattice columns: the end faces
  are then flat columns and the links lie at 30 and 90 degrees to the load, so the lateral
  (splitting) tension is read by the 90-degree links. Along y the links lie along the load, the
  crushed elements keep carrying it through contact in straight columns and there is no load
  drop (measured; docs/validation.md §11).
"""

from __future__ import annotations

import math

import attrs

from ..errors import SceneError
from ..params import param
from .pcff import p_wave_speed

#: physics.md §5.2 defaults (SI)
ALUMINA = {"model": "elastic", "density": 3900.0, "youngs_modulus": 370e9,
           "poisson_ratio": 0.22}
SIGMA_T = 300e6        # Pa, characteristic link tensile strength
SIGMA_C = 2.5e9        # Pa, element compressive strength
K_IC = 4e6             # Pa m^0.5
REFERENCE_RADIUS = 0.18e-3  # m, element radius at which sigma_t is the link strength


ROUTES = ("none", "relax")


def _route(inst, attribute, value):
    if value not in ROUTES:
        raise SceneError(attribute.name, "unknown quasi-static route", value=value,
                         allowed=ROUTES)


@attrs.frozen
class PCFFConfig:
    """Parameters of one PCFF run (SI units)."""

    space: str = param("plane-strain", doc="plane-strain or axisymmetric",
                       choices=("plane-strain", "axisymmetric"))
    link_law: str = param("elastic", doc="elastic (the paper's springs) or mls-stress (the "
                          "stress-based default: smeared hoop cracking, i.e. meridian cracks, "
                          "in axisymmetry)", choices=("elastic", "mls-stress"))
    diameter: float = param(5e-3, units="m", doc="specimen diameter D (height 2D)")
    section_radius: float = param(0.18e-3, units="m", doc="element radius R")
    speed: float = param(1.0, units="m/s", doc="upper platen speed after the ramp")
    friction: float = param(0.3, units="1", doc="platen (and fragment) Coulomb friction")
    weibull_modulus: float = param(10.0, units="1", doc="Weibull modulus of the link strengths")
    seed: int = param(0, doc="seed of the link strengths and of the lattice perturbation")
    perturbation: float = param(0.0, units="1", doc="random jitter of the element centres / R "
                                "(the lower wall is lowered by as much, so no element starts "
                                "inside it)")
    load_axis: str = param("x", doc="plane strain: the axis the specimen is loaded along (x: "
                           "across the lattice columns, whose links then lie at 30 and 90 "
                           "degrees to the load; y: along them, with links along the load)",
                           choices=("x", "y"))
    contact_stiffness: float = param(1.0, units="1", doc="contact penalty / link stiffness")
    tensile_strength: float = param(SIGMA_T, units="Pa", doc="characteristic link strength")
    compressive_strength: float = param(SIGMA_C, units="Pa", doc="element crushing stress")
    ramp_transits: float = param(8.0, units="1", doc="platen ramp time / (H / c_0)")
    end_strain: float = param(1.8, units="1", doc="run to this multiple of the nominal strain "
                              "sigma_c / E (past the first load drop and the crushing peak)")
    frame_interval: float = param(0.25e-6, units="s", doc="time between output frames")
    quasi_static: str = param("relax", doc="none: the platen runs at constant speed throughout; "
                              "relax: after an isolated pre-peak break the platen is held and "
                              "the specimen damped until KE/U < relax_ke_ratio, then loading "
                              "resumes (models/relaxation.py, docs/theory.md §12)",
                              validator=_route)
    relax_window: float = param(3.0, units="1", doc="relax: look-ahead after a break / (D / c_L)")
    relax_ramp: float = param(1.0, units="1", doc="relax: platen stop / restart ramp / (H / c_0)")
    relax_ke_ratio: float = param(1e-4, units="1", doc="relax: end a hold below this KE/U")
    relax_budget: float = param(0.0, units="1", doc="relax: run time added for the holds / "
                                "(H / c_0); 0 keeps the frame grid of route none, so a run "
                                "without a hold is the same run bit for bit (any other end time "
                                "moves the frames, hence the steps, and the post-peak "
                                "fragmentation differs chaotically: docs/validation.md §11.2.1)")

    @property
    def reference_volume(self) -> float:
        """[m^3] Weibull V0: the mean link volume 2 sqrt(3) R0^2 w of the R0 = 180 um lattice of
        the D = 5 mm specimen (w = 1 m in plane strain, 2 pi r with the mean link radius
        r = (2/3) 2.5 mm in axisymmetry), the same in every run, so that sigma_t is the
        characteristic strength of a link of that size: smaller links are stronger by
        (V0 / V)^(1/m), a larger specimen holds more links (the weakest-link size effect)."""
        w = 2.0 * math.pi * (2.0 / 3.0) * 2.5e-3 if self.space == "axisymmetric" else 1.0
        return 2.0 * math.sqrt(3.0) * REFERENCE_RADIUS ** 2 * w

    @property
    def height(self) -> float:
        """[m] specimen height H = 2 D"""
        return 2.0 * self.diameter

    @property
    def c0(self) -> float:
        """[m/s] bar wave speed sqrt(E / rho)"""
        return math.sqrt(ALUMINA["youngs_modulus"] / ALUMINA["density"])

    @property
    def c_l(self) -> float:
        """[m/s] P-wave speed sqrt((lambda + 2 mu) / rho)"""
        return p_wave_speed(ALUMINA)

    @property
    def relax_damping(self) -> float:
        """[1/s] hold damping c = pi c_0 / H: the angular frequency of the lowest axial mode
        of the specimen between the platens, so that mode is damped at half its critical
        value and every faster mode decays as exp(-c t / 2) (docs/theory.md §12)"""
        return math.pi * self.c0 / self.height

    @property
    def ramp_time(self) -> float:
        """[s]"""
        return self.ramp_transits * self.height / self.c0

    @property
    def expected_peak_time(self) -> float:
        """[s] time at which the nominal strain reaches sigma_c / E (ramp counted as half)."""
        strain = self.compressive_strength / ALUMINA["youngs_modulus"]
        return 0.5 * self.ramp_time + strain * self.height / self.speed

    @property
    def end_time(self) -> float:
        """[s] when the nominal strain reaches ``end_strain`` sigma_c / E."""
        strain = self.end_strain * self.compressive_strength / ALUMINA["youngs_modulus"]
        extra = self.relax_budget * self.height / self.c0 if self.quasi_static == "relax" else 0
        return 0.5 * self.ramp_time + strain * self.height / self.speed + extra


def pcff_scene(cfg: PCFFConfig = PCFFConfig(), name: str = "alumina_pcff") -> dict:
    """The scene dict of ``cfg`` (see the module docstring)."""
    axisym = cfg.space == "axisymmetric"
    along_x = not axisym and cfg.load_axis == "x"
    z = "z" if axisym else cfg.load_axis
    face, velocity = ("right", [-cfg.speed, 0.0]) if along_x else ("top", [0.0, -cfg.speed])
    # the wall touches the end elements' surfaces: rows start at 0 with a flat surface offset,
    # columns at sqrt(3) R / 2 with the offset R
    wall = (math.sqrt(3.0) / 2.0 - 1.0) * cfg.section_radius if along_x else 0.0
    wall -= cfg.perturbation * cfg.section_radius
    if axisym:
        body = {"shape": "cylinder", "radius": 0.5 * cfg.diameter, "length": cfg.height}
    elif along_x:
        body = {"shape": "rectangle", "width": cfg.height, "height": cfg.diameter}
    else:
        body = {"shape": "rectangle", "width": cfg.diameter, "height": cfg.height}
    data = {
        "name": name,
        "description": f"alumina {cfg.space} specimen D = {cfg.diameter * 1e3:g} mm, H = 2D, "
                       f"compressed to post-compressive-failure fragmentation",
        "body": body,
        "lattice": {"model": "hexagonal", "section_radius": cfg.section_radius,
                    "perturbation": cfg.perturbation, "seed": cfg.seed},
        "material": dict(ALUMINA),
        "link_law": {"model": cfg.link_law},
        "failure": {"model": "max-stress", "tensile_strength": cfg.tensile_strength,
                    "compressive_strength": cfg.compressive_strength,
                    "weibull_modulus": cfg.weibull_modulus, "seed": cfg.seed,
                    "reference_volume": cfg.reference_volume},
        "contact": {"model": "coulomb", "friction": cfg.friction, "steps_per_contact": 2.0,
                    "stiffness_factor": cfg.contact_stiffness},
        "boundary": [
            {"model": "rigid-wall", "axis": z, "friction": cfg.friction,
             "position": wall},
            {"model": "velocity", "face": face, "velocity": velocity,
             "components": [z], "ramp_time": cfg.ramp_time},
        ],
        "time": {"end": cfg.end_time},
        "output": {"interval": cfg.frame_interval, "fields": ["position", "velocity", "force"]},
    }
    if cfg.quasi_static == "relax":
        data["boundary"][1].update(
            model="controlled-velocity", window=cfg.relax_window * cfg.diameter / cfg.c_l,
            hold_ramp=cfg.relax_ramp * cfg.height / cfg.c0, damping=cfg.relax_damping,
            ke_ratio=cfg.relax_ke_ratio, min_hold=2.0 * cfg.height / cfg.c0)
    if axisym:
        data["strain_recovery"] = {"model": "least-squares"}
    return data


def run_to_file(data: dict, path) -> dict:
    """Run the scene dict ``data``, frames to the netCDF file ``path`` (replaced); returns the
    run summary (steps, wall time, energy balance error, ...)."""
    from pathlib import Path

    from ..io import RunWriter
    from . import scenes

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.exists():
        path.unlink()
    sim = scenes.make(data)
    writer = RunWriter(str(path), sim)
    try:
        summary = sim.run(writer=writer)
        writer.set_attrs(status="complete", **{f"summary_{k}": v for k, v in summary.items()
                                               if isinstance(v, int | float)})
    finally:
        writer.close()
    return summary
