"""One validated description of a grain-scale (DEM) sand-transport run, in natural units.

Natural units: mean grain diameter d = 1, grain density rho_p = 1 (grain mass pi d^3/6), buoyancy-reduced gravity
g~ = 1 pointing down (-z), fluid density 1/s, wind shear stress tau = u*^2/s, velocities in sqrt(g~ d), times in
sqrt(d/g~). A :class:`Scene` is read from / written to YAML with nested sections (``fluid``, ``wind``, ``domain``,
``grains``, ``contact``, ``time``, ``coupling``, ``initial``, ``outputs``); keys are addressed with dots
(``fluid.tau``) by :func:`Scene.with_overrides` and ``aeolian dem scene --set``.

Validation errors are ``ValueError`` naming the key, the value and the fix. A time step above t_c/10 (Hooke) or
t_c/15 (Hertz) is rejected, above t_c/20 it warns (t_c: binary contact time of two mean grains).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import json
import math
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from aeolian import paper, presets

GRAIN_MASS = math.pi / 6.0  # mass of a grain of diameter 1 and density 1
R_EFF = 0.25  # effective radius r_i r_j / (r_i + r_j) of two mean grains, the radius the Hertz law is set for
# Head-on overlap bound (in d, Scene.head_on_overlap at the run's fastest grain speed) above which a run's summary
# warns that its contacts are too soft: at 1 d two grains meeting head on would pass through each other (grains
# tunnel through the bed, presets.py). The bound is about twice the largest overlap in the one run measured (quick
# sweep, s = 2e5: bound 1.45 d, contact dumps 0.77 d): the fastest grains fly high and hit the bed at a slant.
# The advice brings the bound to SAFE_OVERLAP.
SOFT_OVERLAP, SAFE_OVERLAP = 1.0, 0.5
GLUED_LAYER_KINDS = ("random", "row")  # domain.glued_layer: a slice of the random packing, or a regular row
PACKING = 0.55  # volume fraction of the settled bed, used only to turn bed_depth into a grain count


def _err(key: str, value: Any, fix: str) -> ValueError:
    return ValueError(f"scene key '{key}' = {value!r}: {fix}")


@functools.lru_cache(maxsize=256)
def hertz_collision(kn: float, m_eff: float, r_eff: float, gamma_n: float, speed: float = 1.0) -> tuple[float, float]:
    """Head-on collision of the engines' Hertz law, m_eff x'' = -sqrt(R_eff x) (k_n x + m_eff gamma_n x'), at impact
    speed `speed`: (normal restitution, contact duration), the rebound speed and the time when the overlap x
    returns to zero (attractive force allowed, as in both engines)."""
    from scipy.integrate import solve_ivp

    def rhs(_t, y):
        return [y[1], -math.sqrt(r_eff * max(y[0], 0.0)) * (kn * y[0] + m_eff * gamma_n * y[1]) / m_eff]

    def separated(_t, y):
        return y[0]
    separated.terminal, separated.direction = True, -1
    t_scale = 2.87 * (m_eff**2 / (r_eff * (0.75 * kn) ** 2 * speed)) ** 0.2  # the elastic contact time
    sol = solve_ivp(rhs, (0.0, 50 * t_scale), [0.0, speed], events=separated, rtol=1e-10, atol=1e-13,
                    max_step=t_scale / 200)
    if not sol.t_events[0].size:
        return 0.0, math.inf
    return -float(sol.y_events[0][0][1]) / speed, float(sol.t_events[0][0])


def hertz_restitution(kn: float, m_eff: float, r_eff: float, gamma_n: float, speed: float = 1.0) -> float:
    """Normal restitution of the engines' Hertz law at impact `speed` (:func:`hertz_collision`)."""
    return hertz_collision(kn, m_eff, r_eff, gamma_n, speed)[0]


@functools.lru_cache(maxsize=64)
def hertz_damping(kn: float, m_eff: float, r_eff: float, restitution: float, speed: float = 1.0) -> float:
    """gamma_n that gives the Hertz law of :func:`hertz_restitution` the restitution `restitution` at `speed`."""
    from scipy.optimize import brentq

    if restitution >= 1.0:
        return 0.0
    hi = 1.0
    while hertz_restitution(kn, m_eff, r_eff, hi, speed) > restitution:
        hi *= 4.0
    return float(brentq(lambda g: hertz_restitution(kn, m_eff, r_eff, g, speed) - restitution, 0.0, hi,
                        xtol=1e-10, rtol=1e-10))


@dataclass
class Fluid:
    s: float = 2000.0  # grain/fluid density ratio
    v_s: float = 30.0  # terminal settling velocity (sets nu through the drag law, Eq. S1)
    tau: float = 0.05  # wind shear stress, tau = u*^2 / s
    drag_law: Any = "duran"  # "duran" [24, 0.5, 2] | "kamath" [32, 1, 1.5] | [Re_c, C_d_inf, m]  (Eq. S1)


@dataclass
class Wind:
    closure: str = "mixing_length"  # "mixing_length" (Eq. S2, R_c) | "fully_rough" (l_m = kappa (z - z_s))
    Rc: float = paper.R_C  # Eq. S2
    z0: float = paper.Z0  # roughness of the fully rough closure
    dz: float = 0.5  # bin width of the wind grid and of the drag-force density (grain diameters)
    top: float = 150.0  # height of the reflective top and of the wind grid's upper end
    wall_depth: float = 1.0  # mixing_length: the wind's wall (u_x = 0) lies this far below the bed surface


@dataclass
class Domain:
    kind: str = "quasi2d"  # "quasi2d" (Delta_y = 1, grains move in the x-z plane) | "3d"
    Lx: float = 100.0  # Delta_x, periodic
    Ly: float = 1.0  # Delta_y, periodic (quasi2d: must be 1)
    bed_depth: float = 10.0  # settled bed thickness in grain diameters (sets the number of grains)
    # "random": the glued layer is the bottom slice of the settled random packing; "row": a regular row of grains on
    # the floor that the bed settles on (it orders the bed above it: for studies of the bed's effect)
    glued_layer: str = "random"


@dataclass
class Grains:
    d_min: float = 0.9  # uniform diameter distribution [d_min, d_max], mean 1
    d_max: float = 1.1


@dataclass
class Contact:
    law: str = "hooke"  # "hooke" (linear spring-dashpot) | "hertz"; tangential history + Coulomb friction
    restitution: float = 0.9  # normal restitution coefficient of a binary collision
    friction: float = 0.5  # Coulomb friction coefficient
    t_c: float = 0.03  # binary contact time of two mean grains (sets k_n and gamma_n)
    kt_over_kn: float = 2.0 / 7.0  # tangential stiffness ratio (Silbert et al. 2001)
    # gamma_t / gamma_n. 0: no tangential dashpot, the spring alone capped at mu |F_n|, the same law in both engines.
    # Above 0 the engines' caps differ (LAMMPS caps spring + dashpot; LIGGGHTS the spring, dashpot only while sticking)
    tangential_damping: float = 0.0


@dataclass
class Time:
    dt: Any = "auto"  # time step; "auto" = t_c / 20. Rejected above t_c/10 (hertz t_c/15), warns above t_c/20
    duration: float = 200.0  # transport time to simulate
    # cap of the run's extension: a run whose Q(t) is not steady at `duration` (aeolian.dem.record) goes on in steps
    # of a quarter of `duration` until it is, or until this time; None (null): `duration`, no extension
    max_duration: Any = None


@dataclass
class Coupling:
    every: int = 10  # steps between drag-force updates (fix external's Ncall)
    wind_every: int = 100  # steps between wind-profile solves (multiple of `every`)
    window: float = 1.5  # time constant of the moving average of the fully rough closure's z_s


@dataclass
class Initial:
    condition: str = "launch"  # "launch": top grains launched into the wind | "rest": bed at rest
    launch_fraction: float = 0.05  # fraction of mobile grains launched (condition "launch")
    launch_speed: float = 5.0  # launch speed (sqrt(g d)), 45 degrees downwind-up


@dataclass
class DumpSpec:
    every: float = 0.0  # time between frames; 0 = no dump
    start: float = 0.0  # first time to dump


@dataclass
class Outputs:
    series_every: float = 0.5  # time between rows of series.csv
    restart_every: float = 50.0  # time between restart files
    atoms: DumpSpec = field(default_factory=DumpSpec)  # per-atom dump: id type radius x y z vx vy vz
    contacts: DumpSpec = field(default_factory=DumpSpec)  # per-contact dump: atoms, branch vector, forces
    profiles: DumpSpec = field(default_factory=DumpSpec)  # in-situ height profiles (no dump needed)
    profile_dz: float = 0.25  # bin width of the in-situ profiles


@dataclass
class Scene:
    name: str = "scene"
    seed: int = 10007  # prime > 10000 (LIGGGHTS wants such seeds)
    preset: Any = None  # reserved: "fast" | "accurate" (benchmark presets)
    fluid: Fluid = field(default_factory=Fluid)
    wind: Wind = field(default_factory=Wind)
    domain: Domain = field(default_factory=Domain)
    grains: Grains = field(default_factory=Grains)
    contact: Contact = field(default_factory=Contact)
    time: Time = field(default_factory=Time)
    coupling: Coupling = field(default_factory=Coupling)
    initial: Initial = field(default_factory=Initial)
    outputs: Outputs = field(default_factory=Outputs)

    # ---------------------------------------------------------------- derived quantities
    @property
    def drag_triple(self) -> tuple[float, float, float]:
        """[Re_c, C_d_inf, m] of Eq. S1."""
        law = self.fluid.drag_law
        return paper.DRAG_PRESETS[law] if isinstance(law, str) else tuple(float(v) for v in law)

    @property
    def u_star(self) -> float:
        return math.sqrt(self.fluid.s * self.fluid.tau)  # tau = u*^2 / s

    @property
    def nu(self) -> float:
        """Kinematic viscosity from v_s through the drag law (force balance of Eq. S1 with gravity)."""
        return _nu_from_vs(self.fluid.v_s, self.fluid.s, self.drag_triple)

    @property
    def duration_cap(self) -> float:
        """The longest the run may go on to reach a steady state: time.max_duration, or time.duration if null."""
        return self.time.duration if self.time.max_duration is None else float(self.time.max_duration)

    @property
    def dt(self) -> float:
        return self.contact.t_c / presets.DEFAULT_STEPS_PER_CONTACT if self.time.dt == "auto" else float(self.time.dt)

    @property
    def box_Ly(self) -> float:
        """y-length of the engine box. Quasi-2D grains sit in one plane, so the box is widened past the largest
        diameter (a sphere never touches its own periodic image); Delta_y = 1 stays the normalising width."""
        return self.domain.Ly if self.domain.kind == "3d" else max(self.domain.Ly, 1.2 * self.grains.d_max)

    @property
    def mean_volume(self) -> float:
        a, b = self.grains.d_min, self.grains.d_max  # <d^3> of a uniform distribution
        return math.pi / 6.0 * (b**4 - a**4) / (4.0 * (b - a)) if b > a else math.pi / 6.0 * a**3

    @property
    def n_grains(self) -> int:
        d = self.domain
        return max(1, int(round(PACKING * d.Lx * d.Ly * d.bed_depth / self.mean_volume)))

    def contact_coefficients(self) -> dict[str, float]:
        """Spring-dashpot coefficients for two mean grains (m_eff = m/2) from t_c and e.

        Linear spring-dashpot, m_eff x'' = -k_n x - m_eff gamma_n x': e = exp(-gamma_n t_c / 2) and
        t_c = pi / sqrt(k_n/m_eff - gamma_n^2/4) (Schaefer, Dippel & Wolf 1996; Silbert et al. 2001, PRE 64 051302).
        gamma_n multiplies the effective mass in both engines (LAMMPS gran/hooke/history; LIGGGHTS hooke/stiffness
        with absolute_damping off). Hertz: k_n is chosen so that the Hertz contact time at impact speed 1 equals
        t_c, t_c = 2.87 (m_eff^2 / (R_eff E*^2 v))^(1/5) with F = (4/3) E* sqrt(R_eff) delta^(3/2), k_n = 4/3 E*;
        both engines scale the dashpot by sqrt(R_eff delta) too, so gamma_n is solved for e at impact speed 1
        (:func:`hertz_damping`; the restitution of this law falls slowly with the impact speed).
        """
        c = self.contact
        m_eff = GRAIN_MASS / 2.0
        if c.law == "hooke":
            gamma_n = -2.0 * math.log(c.restitution) / c.t_c
            kn = m_eff * ((math.pi / c.t_c) ** 2 + gamma_n**2 / 4.0)
        else:
            e_star = math.sqrt(m_eff**2 / (R_EFF * 1.0)) * (2.87 / c.t_c) ** 2.5
            kn = 4.0 / 3.0 * e_star
            gamma_n = hertz_damping(kn, m_eff, R_EFF, c.restitution)
        return {"kn": kn, "kt": c.kt_over_kn * kn, "gamma_n": gamma_n, "gamma_t": c.tangential_damping * gamma_n,
                "friction": c.friction, "m_eff": m_eff}

    def head_on_overlap(self, speed: float) -> float:
        """Peak overlap (in d) of two mean grains meeting head on at relative speed `speed`, undamped (an upper
        bound): Hooke delta = v sqrt(m_eff / k_n) ~ v t_c / pi; Hertz, from (8/15) E* sqrt(R_eff) delta^(5/2) =
        m_eff v^2 / 2 with E* = 3 k_n / 4."""
        c = self.contact_coefficients()
        if self.contact.law == "hooke":
            return speed * math.sqrt(c["m_eff"] / c["kn"])
        e_star = 0.75 * c["kn"]  # k_n = (4/3) E*
        return (15.0 * c["m_eff"] * speed**2 / (16.0 * e_star * math.sqrt(R_EFF))) ** 0.4

    # ---------------------------------------------------------------- (de)serialisation
    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def to_yaml(self) -> str:
        """The scene as a file that loads back to the same scene. Its preset's keys are already among the values, so
        the file says `preset: null` (a comment names the preset): loading a file re-applies a named preset over
        the file's values, which would undo a key set after the preset (e.g. a halved time.dt)."""
        data = self.to_dict()
        head = ""
        if data.get("preset") is not None:
            head = f"# preset {data['preset']!r} applied: its keys are the values below (preset: null, so that loading\n" \
                   f"# this file does not apply it again over keys set after it)\n"
            data["preset"] = None
        return head + yaml.safe_dump(data, sort_keys=False)

    def save(self, path) -> Path:
        """Write the scene as YAML (:meth:`to_yaml`) to `path`, atomically. Returns the path."""
        from aeolian.dem.record import write_text

        write_text(path, self.to_yaml())
        return Path(path)

    @classmethod
    def from_dict(cls, data: dict) -> "Scene":
        if not isinstance(data, dict):
            raise ValueError(f"a scene is a YAML mapping of sections, got {type(data).__name__}; "
                             "start from `aeolian dem example smoke`")
        scene = _build(cls, data, "")
        scene.validate()
        return scene

    @classmethod
    def load(cls, path) -> "Scene":
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"scene file {path} does not exist; make one with `aeolian dem example smoke > {path}`")
        data = read_yaml(path, "scene file") or {}
        if isinstance(data, dict) and data.get("preset") is not None:  # the preset's keys win over the file's
            presets.apply(data, data["preset"])
        return cls.from_dict(data)

    def with_overrides(self, assignments: list[str] | dict) -> "Scene":
        """A new validated scene with dotted keys set, e.g. ["fluid.tau=0.06", "domain.Lx=200"] (values in YAML)."""
        data = self.to_dict()
        items = assignments.items() if isinstance(assignments, dict) else [_split(a) for a in assignments]
        for key, value in items:
            node, parts = data, key.split(".")
            for p in parts[:-1]:
                if not isinstance(node.get(p), dict):
                    raise _err(key, value, f"'{p}' is not a section; sections are {sorted(k for k, v in data.items() if isinstance(v, dict))}")
                node = node[p]
            if parts[-1] not in node:
                raise _err(key, value, f"unknown key; valid keys here are {sorted(node)}")
            node[parts[-1]] = _yaml_value(key, value) if isinstance(value, str) else value
            if key == "preset":  # the preset's keys are set here: later assignments win over them
                presets.apply(data, node["preset"])
        return Scene.from_dict(data)

    # ---------------------------------------------------------------- hashing
    def bed_keys(self) -> dict:
        """Keys that determine the prepared bed (every run sharing them reuses it)."""
        from aeolian.decks import BED_VERSION

        domain = dataclasses.asdict(self.domain)
        if domain["glued_layer"] == "random":  # the default recipe keeps the hash of the beds made before the key
            del domain["glued_layer"]
        return {"domain": domain, "grains": dataclasses.asdict(self.grains),
                "contact": dataclasses.asdict(self.contact), "dt": self.dt, "seed": self.seed,
                "top": self.wind.top, "recipe": BED_VERSION}

    def bed_hash(self) -> str:
        return hashlib.sha1(json.dumps(self.bed_keys(), sort_keys=True).encode()).hexdigest()[:12]

    # ---------------------------------------------------------------- validation
    def validate(self) -> "Scene":
        f, w, dom, g, c, t, cp, ini, o = (self.fluid, self.wind, self.domain, self.grains, self.contact, self.time,
                                          self.coupling, self.initial, self.outputs)
        _positive("fluid.s", f.s)
        if f.s <= 1:
            raise _err("fluid.s", f.s, "the density ratio must exceed 1 (sand in air: ~2000)")
        _positive("fluid.v_s", f.v_s)
        _positive("fluid.tau", f.tau)
        law = f.drag_law
        if isinstance(law, str):
            if law not in paper.DRAG_PRESETS:
                raise _err("fluid.drag_law", law, f"use one of {sorted(paper.DRAG_PRESETS)} or a triple [Re_c, C_d_inf, m]")
        elif not (isinstance(law, (list, tuple)) and len(law) == 3 and all(_num(v) and v > 0 for v in law)):
            raise _err("fluid.drag_law", law, "a user drag law is three positive numbers [Re_c, C_d_inf, m] (Eq. S1)")
        if w.closure not in ("mixing_length", "fully_rough"):
            raise _err("wind.closure", w.closure, "use 'mixing_length' (Eq. S2) or 'fully_rough'")
        for k in ("Rc", "z0", "dz", "top"):
            _positive(f"wind.{k}", getattr(w, k))
        if not (_num(w.wall_depth) and 0 <= w.wall_depth <= dom.bed_depth):
            raise _err("wind.wall_depth", w.wall_depth, f"a depth in [0, bed_depth = {dom.bed_depth}] below the bed "
                       "surface (1 measured stable; deeper walls let the wind blow through the bed in bursts)")
        if dom.kind not in ("quasi2d", "3d"):
            raise _err("domain.kind", dom.kind, "use 'quasi2d' (Delta_y = 1) or '3d'")
        for k in ("Lx", "Ly", "bed_depth"):
            _positive(f"domain.{k}", getattr(dom, k))
        if dom.glued_layer not in GLUED_LAYER_KINDS:
            raise _err("domain.glued_layer", dom.glued_layer,
                       f"use one of {list(GLUED_LAYER_KINDS)} (docs/dem.md, \"Decks\": bed preparation)")
        if dom.kind == "quasi2d" and dom.Ly != 1:
            raise _err("domain.Ly", dom.Ly, "a quasi2d domain has Delta_y = 1; use domain.kind: 3d for a wider box")
        if dom.kind == "3d" and dom.Ly < 2 * g.d_max:
            raise _err("domain.Ly", dom.Ly, f"a 3d box needs Delta_y >= 2 d_max = {2 * g.d_max}; use quasi2d for one layer")
        if dom.Lx < 4 * g.d_max:
            raise _err("domain.Lx", dom.Lx, "the periodic length must hold several grains (>= 4 d_max)")
        if not (0 < g.d_min <= g.d_max):
            raise _err("grains.d_min", g.d_min, f"need 0 < d_min <= d_max = {g.d_max}")
        if abs((g.d_min + g.d_max) / 2 - 1) > 1e-9:
            raise _err("grains.d_max", g.d_max, f"the mean diameter is the unit length: choose d_min + d_max = 2 (d_min = {g.d_min})")
        if c.law not in ("hooke", "hertz"):
            raise _err("contact.law", c.law, "use 'hooke' (spring-dashpot) or 'hertz'")
        if not (0 < c.restitution <= 1):
            raise _err("contact.restitution", c.restitution, "use a value in (0, 1]; sand: 0.9")
        if not c.friction >= 0:
            raise _err("contact.friction", c.friction, "use a non-negative Coulomb coefficient; sand: 0.5")
        _positive("contact.t_c", c.t_c)
        _positive("contact.kt_over_kn", c.kt_over_kn)
        if not c.tangential_damping >= 0:
            raise _err("contact.tangential_damping", c.tangential_damping,
                       "use gamma_t/gamma_n >= 0; 0 (no tangential dashpot) gives the same law on both engines")
        if t.dt != "auto":
            _positive("time.dt", t.dt)
            n, m = presets.MIN_STEPS_PER_CONTACT[c.law], presets.DEFAULT_STEPS_PER_CONTACT
            if t.dt > c.t_c / n:
                raise _err("time.dt", t.dt, f"the step must resolve a contact: dt <= t_c/{n} = {c.t_c / n:.4g} for "
                           f"the {c.law} law (recommended t_c/{m} = {c.t_c / m:.4g}, or time.dt: auto)")
            if t.dt > c.t_c / m:
                warnings.warn(f"scene key 'time.dt' = {t.dt} exceeds t_c/{m} = {c.t_c / m:.4g}: contacts are resolved "
                              f"by fewer than {m} steps, the restitution misses by more than "
                              f"{presets.STEP_ERROR_TOLERANCE:.0%} on average; prefer time.dt: auto", stacklevel=2)
        _positive("time.duration", t.duration)
        if t.max_duration is not None and not (_num(t.max_duration) and t.max_duration >= t.duration):
            raise _err("time.max_duration", t.max_duration, f"the cap of the run's extension until steady must be a "
                       f"time >= time.duration = {t.duration:g}, or null for no extension")
        if not (isinstance(cp.every, int) and cp.every >= 1):
            raise _err("coupling.every", cp.every, "a whole number of steps >= 1 (10 is measured cheap and accurate)")
        if not (isinstance(cp.wind_every, int) and cp.wind_every >= cp.every and cp.wind_every % cp.every == 0):
            raise _err("coupling.wind_every", cp.wind_every, f"a whole multiple of coupling.every = {cp.every}")
        if cp.window < 5 * cp.wind_every * self.dt:
            raise _err("coupling.window", cp.window, f"the averaging time of z_s must span >= 5 wind updates "
                       f"({5 * cp.wind_every * self.dt:.4g} time units), so that the wind's origin moves smoothly "
                       "between updates (default 1.5)")
        if ini.condition not in ("launch", "rest"):
            raise _err("initial.condition", ini.condition, "use 'launch' (grains launched into the wind) or 'rest'")
        if not (0 <= ini.launch_fraction <= 1):
            raise _err("initial.launch_fraction", ini.launch_fraction, "a fraction in [0, 1]")
        if not ini.launch_speed >= 0:
            raise _err("initial.launch_speed", ini.launch_speed, "a non-negative speed")
        if w.top < dom.bed_depth + 20:
            raise _err("wind.top", w.top, f"the reflective top must be far above the hops: >= bed_depth + 20 = {dom.bed_depth + 20}")
        _positive("outputs.series_every", o.series_every)
        _positive("outputs.restart_every", o.restart_every)
        _positive("outputs.profile_dz", o.profile_dz)
        for k in ("atoms", "contacts", "profiles"):
            spec = getattr(o, k)
            if not (spec.every >= 0 and spec.start >= 0):
                raise _err(f"outputs.{k}.every", spec.every, "non-negative times (every: 0 switches the output off)")
        if not (isinstance(self.seed, int) and self.seed > 10000 and _is_prime(self.seed)):
            raise _err("seed", self.seed, f"use a prime above 10000 (LIGGGHTS requires it), e.g. {_next_prime(max(self.seed if isinstance(self.seed, int) else 0, 10001))}")
        if self.preset is not None and self.preset not in presets.PRESETS:
            raise _err("preset", self.preset, f"use null or one of {sorted(presets.PRESETS)} (aeolian/presets.py)")
        try:
            nu = self.nu
        except Exception as exc:  # no root: the settling velocity cannot be reached with this drag law
            raise _err("fluid.v_s", f.v_s, f"no viscosity gives this settling velocity with drag law {self.drag_triple} ({exc})")
        if not (math.isfinite(nu) and nu > 0):
            raise _err("fluid.v_s", f.v_s, "gives no positive viscosity; lower v_s")
        return self


# ---------------------------------------------------------------------------------------------------- helpers
def _yaml_problem(exc: yaml.YAMLError) -> str:
    """'line L, column C: what' of a YAML error (one line; the position is where the parser stopped)."""
    mark = getattr(exc, "problem_mark", None)
    what = " ".join(str(getattr(exc, "problem", None) or exc).split())
    return f"line {mark.line + 1}, column {mark.column + 1}: {what}" if mark is not None else what


def read_yaml(path, what: str = "YAML file"):
    """The data of the YAML file `path`; a syntax error is a one-line ValueError naming the file, the line and the
    fix (the CLIs turn it into exit code 2)."""
    try:
        return yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{what} {path}: YAML syntax error at {_yaml_problem(exc)}; fix the YAML there (indent "
                         "nested keys with spaces, write `key: value`, quote values holding ':' or '#'), or start "
                         "from `aeolian dem example smoke`") from None


def _yaml_value(key: str, value: str):
    """The YAML value of a --set assignment."""
    try:
        return yaml.safe_load(value)
    except yaml.YAMLError as exc:
        raise _err(key, value, f"not a YAML value ({_yaml_problem(exc)}); quote strings, write lists as [a, b]") \
            from None


def _nu_from_vs(v_s: float, s: float, law: tuple[float, float, float]) -> float:
    """nu such that the Eq. S1 drag at |u_r| = v_s balances the grain weight (:mod:`aeolian.drag`, imported here so
    that reading a scene does not load scipy's root finders)."""
    from aeolian import drag

    return float(drag.viscosity_from_settling(v_s, s, law))


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _positive(key: str, value) -> None:
    if not (_num(value) and value > 0):
        raise _err(key, value, "must be a positive finite number")


def _is_prime(n: int) -> bool:
    return n > 1 and all(n % p for p in range(2, int(n**0.5) + 1))


def _next_prime(n: int) -> int:
    while not _is_prime(n):
        n += 1
    return n


def _split(assignment: str) -> tuple[str, str]:
    if "=" not in assignment:
        raise ValueError(f"--set {assignment!r}: write key=value with a dotted key, e.g. fluid.tau=0.06")
    k, v = assignment.split("=", 1)
    return k.strip(), v.strip()


def _build(cls, data: dict, prefix: str):
    """Dataclass `cls` from a mapping, rejecting unknown keys and coercing ints to floats where a float is meant."""
    names = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(names))
    if unknown:
        key = prefix + unknown[0]
        raise _err(key, data[unknown[0]], f"unknown key; valid keys{' in ' + prefix.rstrip('.') if prefix else ''} are {sorted(names)}")
    kwargs = {}
    defaults = cls()
    for name, fdef in names.items():
        if name not in data:
            continue
        value, default = data[name], getattr(defaults, name)
        if dataclasses.is_dataclass(default):
            if not isinstance(value, dict):
                raise _err(prefix + name, value, f"a section (mapping) with keys {[f.name for f in fields(default)]}")
            kwargs[name] = _build(type(default), value, prefix + name + ".")
        elif isinstance(default, float) and _num(value):
            kwargs[name] = float(value)
        elif isinstance(default, int) and not isinstance(default, bool) and isinstance(value, float) and value.is_integer():
            kwargs[name] = int(value)
        else:
            kwargs[name] = copy.deepcopy(value)
    return cls(**kwargs)


def example_path(name: str) -> Path:
    return Path(__file__).parent / "examples" / f"{name}.yaml"


EXAMPLES = ("smoke", "quick", "paper")


def resolve(name_or_file: str) -> Scene:
    """A scene from a file path or the name of a packaged example (smoke, quick, paper)."""
    if name_or_file in EXAMPLES:
        return Scene.load(example_path(name_or_file))
    p = Path(name_or_file)
    if not p.exists():
        raise FileNotFoundError(f"scene {name_or_file!r} is neither a file nor an example; examples are {list(EXAMPLES)}")
    return Scene.load(p)
