"""Render a :class:`~aeolian.scene.Scene` into LAMMPS and LIGGGHTS input decks (Jinja2 templates).

Two decks per engine, both readable and runnable by hand (minus the wind, which the coupling loop adds):

* ``bed``: grains fall from a loose random cloud (a data file written here) and settle under gravity on the floor;
  the layers the flat floor orders are cut away (CUT_DEPTH), the rest lowered onto the floor, and its lowest
  GLUED_LAYERS, a slice of the random packing, become type 2, the glued layer (the paper's "grain layer at the bottom
  is glued to the ground"); the bed is written as a data file reused by every run on the same bed. With
  ``domain.glued_layer: row`` the cloud settles instead on a regular row of glued grains on the floor (ROW_SPACING),
  which nothing cuts: the ordered floor, for studies of what it does to the bed.
* ``transport``: reads the bed (or a restart), sets the contact law, integrator, gravity, walls, the initial
  condition and the dumps the scene asks for.

Atom types: 1 mobile grain, 2 glued grain (same material, in no integrator/gravity/wall/drag group), and in LIGGGHTS
3 the elastic frictionless top wall. Natural units (LAMMPS/LIGGGHTS ``units lj``): d = 1, rho_p = 1, g~ = 1.
"""

from __future__ import annotations

import math
from pathlib import Path

import jinja2
import numpy as np

from aeolian.scene import Scene

ENGINES = ("lammps", "liggghts")
SUFFIX = {"lammps": "lmp", "liggghts": "lig"}
TEMPLATES = Path(__file__).resolve().parent.parent / "templates"
ROW_SPACING = 1.0  # d_max: the glued row of domain.glued_layer = row (gaps narrower than any grain)
LOOSE_SPACING = 1.6  # d_max: the spacing of the loose lattice the bed's grains fall from (room for a random jitter)
BED_VERSION = 4  # part of the bed hash: beds of an earlier recipe (a regular glued row, one glued layer, a fixed settling time) are not reused
# Neighbour skin in units of d_max. The lists are exact for any skin (rebuilt when a grain moved skin/2), so this is
# speed only: saltating grains (20-30 d per time unit, 0.03-0.05 d per step) crossed a 0.1 d_max skin every ~2.5
# steps (537 rebuilds in 1333 coupled steps, smoke restart at t = 10). Bare atom-steps per CPU second from that
# restart, skin 0.1 -> 0.5 d_max: LAMMPS 1000 grains 2.95e6 -> 7.2e6, 4000 grains 2.98e6 -> 5.59e6, LIGGGHTS 1000
# grains 3.0e6 -> 4.9e6 (loaded machine; benchmarks/bench_dem.py prints the old-skin row next to the default).
NEIGHBOR_SKIN = 0.5
# LAMMPS neighbour-bin edge in units of the neighbour cutoff (d_max + skin); 0 = the engine's default (1/2), as in
# the LIGGGHTS decks. Bins of the whole cutoff (1.0) find every contact at a step (tests/test_dem_decks.py) and spare a
# tall box most of its empty bins (BENCHMARKS.md, "Neighbour bins"), but over long runs they moved the smoke scene's
# bed where the default bins and LIGGGHTS agree (docs/validation.md, "Neighbour bins and the bed"). Not adopted until
# that is understood.
NEIGHBOR_BIN = 0.0


def _env(engine: str) -> jinja2.Environment:
    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r} is not known; use one of {list(ENGINES)}")
    # the engine's own templates first, then those both engines share (templates/settle_loop.j2)
    loader = jinja2.FileSystemLoader([str(TEMPLATES / engine), str(TEMPLATES)])
    env = jinja2.Environment(loader=loader, undefined=jinja2.StrictUndefined,
                             keep_trailing_newline=True, trim_blocks=False)
    env.globals["pairs"] = _pairs
    return env


def _pairs(grain: float, wall: float) -> str:
    """3x3 peratomtypepair matrix: grain-grain values for types 1,2, `wall` for any pair with type 3 (top wall)."""
    rows = []
    for i in (1, 2, 3):
        rows.append(" ".join(f"{(wall if 3 in (i, j) else grain):.10g}" for j in (1, 2, 3)))
    return " ".join(rows)


LAMMPS_PAIRS = ("granular", "legacy")  # pair granular | gran/<law>/history (1.5x faster): one law, two levers
# Transport decks take pair granular: r - delta/2 in the torque, LIGGGHTS' lever, and LIGGGHTS' Q; the legacy style
# (r) gives a higher Q (measured: BENCHMARKS.md, "Engine agreement"). Beds settle at rest, where overlaps are ~1e-3 d
# and the lever does not matter: they keep the faster legacy style.
TRANSPORT_PAIR = "granular"


def _base_context(scene: Scene, engine: str, lammps_pair: str = "legacy") -> dict:
    if lammps_pair not in LAMMPS_PAIRS:
        raise ValueError(f"lammps_pair {lammps_pair!r}: use one of {list(LAMMPS_PAIRS)}")
    c = scene.contact_coefficients()
    c["law"] = scene.contact.law
    t_c = scene.contact.t_c
    return {
        "scene": scene,
        "c": c,
        "dt": scene.dt,
        "skin": NEIGHBOR_SKIN * scene.grains.d_max,
        "binsize": NEIGHBOR_BIN * neighbor_cutoff(scene),
        "top": scene.wind.top,
        "planar": scene.domain.kind == "quasi2d",
        "y_plane": scene.box_Ly / 2.0,
        "thermo_every": max(1, int(round(10.0 / scene.dt))),
        "bed_hash": scene.bed_hash(),
        "n_grains": scene.n_grains,
        "t_c": t_c,
        "lammps_pair": lammps_pair,
    }


def neighbor_cutoff(scene: Scene) -> float:
    """The engines' neighbour cutoff: the contact range of the largest pair (d_max) plus the skin."""
    return (1.0 + NEIGHBOR_SKIN) * scene.grains.d_max


# ------------------------------------------------------------------------------------------------ lattice
def lattice_atoms(scene: Scene) -> np.ndarray:
    """Initial positions of the bed's grains: rows (id, type, diameter, density, x, y, z), mobile (type 1).

    A loose lattice of spacing LOOSE_SPACING d_max, each grain displaced at random by up to the gap it leaves
    (no two grains touch), so that the grains fall as a random cloud, not as a crystal, onto the flat floor; the
    bed deck glues the lowest layer of the settled packing (type 2, :func:`render_bed`). With
    ``domain.glued_layer: row`` the cloud falls instead onto a regular row of glued grains (type 2, spacing
    ROW_SPACING d_max) on the floor."""
    rng = np.random.default_rng(scene.seed)
    g, dom = scene.grains, scene.domain
    planar = dom.kind == "quasi2d"
    n_total = settled_grains(scene)
    diam = rng.uniform(g.d_min, g.d_max, n_total) if g.d_max > g.d_min else np.full(n_total, g.d_min)
    a = LOOSE_SPACING * g.d_max
    nx, ny, ax, ay = _grid(scene, a)
    jitter = 0.5 * (min(ax, a) - g.d_max)  # at most half the smallest gap: no overlap
    rows = []
    z0 = 0.5 * g.d_max + 0.05
    if dom.glued_layer == "row":  # a regular row of glued grains on the floor, the cloud a jitter clear above it
        nxg, nyg, axg, ayg = _grid(scene, ROW_SPACING * g.d_max)
        for k in range(nxg * nyg):
            iy, ix = divmod(k, nxg)
            y = scene.box_Ly / 2.0 if planar else (iy + 0.5) * ayg
            rows.append((k + 1, 2, diam[k], 1.0, (ix + 0.5) * axg, y, 0.5 * diam[k]))
        z0 += g.d_max + jitter
    per_layer = nx * ny
    nz = math.ceil((n_total - len(rows)) / per_layer)
    top_needed = z0 + nz * a
    if top_needed > 0.8 * scene.wind.top:
        raise ValueError(f"scene key 'wind.top' = {scene.wind.top}: the initial cloud ({nz} layers) reaches {top_needed:.1f}; "
                         "raise wind.top or lower domain.bed_depth")
    for k in range(n_total - len(rows)):
        iz, rem = divmod(k, per_layer)
        iy, ix = divmod(rem, nx)
        x = (ix + 0.5) * ax + rng.uniform(-jitter, jitter)
        y = scene.box_Ly / 2.0 if planar else (iy + 0.5) * ay + rng.uniform(-jitter, jitter)
        z = z0 + iz * a + rng.uniform(-jitter, jitter)
        i = len(rows)
        rows.append((i + 1, 1, diam[i], 1.0, x % dom.Lx, y % scene.box_Ly, max(z, 0.5 * diam[i])))
    return np.array(rows, dtype=float)


def _grid(scene: Scene, spacing: float) -> tuple[int, int, float, float]:
    """Columns along x and y of a layer of at least `spacing` in the scene's box (one along y in quasi-2D), and
    their spacings, which fill the periodic box."""
    dom = scene.domain
    nx = max(1, int(dom.Lx // spacing))
    ny = 1 if dom.kind == "quasi2d" else max(1, int(dom.Ly // spacing))
    return nx, ny, dom.Lx / nx, (scene.box_Ly if dom.kind == "quasi2d" else dom.Ly) / ny


# The flat floor orders the grains that settle on it into rows for ~3 d; the bed deck settles CUT_DEPTH more, cuts
# the grains below CUT_DEPTH away and lowers the rest onto the floor, so that the bed's bottom layer, which it glues,
# is a slice of the random packing, not a row on a plane.
CUT_DEPTH = 3.0


def settled_grains(scene: Scene) -> int:
    """Grains that settle in the bed deck: the scene's bed and the CUT_DEPTH layer it cuts away (none cut on a
    glued row)."""
    if scene.domain.glued_layer == "row":
        return scene.n_grains
    return int(round(scene.n_grains * (scene.domain.bed_depth + CUT_DEPTH) / scene.domain.bed_depth))


# A bed is at rest when its fastest grain is slower than SETTLE_SPEED sqrt(g d); the deck checks every SETTLE_CHECK
# time units and gives up after UNDAMPED_CHECKS checks of the undamped relaxation (why not a fixed settling time:
# docs/validation.md, "The bed")
SETTLE_SPEED = 0.01
SETTLE_CHECK = 1.0
UNDAMPED_CHECKS = 100
GLUED_LAYERS = 2.0  # thickness of the glued slice in d_max: one random layer has holes a grain can fall through


def bed_cut(scene: Scene) -> dict:
    """The bed deck's cut: grains with centres below `cut` go; the rest move down by `shift`, so the lowest centres
    sit half a d_max above the floor; those below `glue` (GLUED_LAYERS d_max higher) become the glued layer (type 2).
    Two layers: through a single random layer a mobile grain finds holes down to the floor (a frictional wall that
    then takes stress the glued layer should: measured, glued force 7-14 tau on Delta_x = 60 beds, grains lost through
    the floor in sheet flow)."""
    dmax = scene.grains.d_max
    if scene.domain.glued_layer == "row":  # the row is glued from the start, nothing is cut
        return {"cut": None, "shift": 0.0, "glue": 0.5 * dmax}
    return {"cut": CUT_DEPTH, "shift": CUT_DEPTH - 0.5 * dmax, "glue": (0.5 + GLUED_LAYERS) * dmax}


def lattice_data(scene: Scene, ntypes: int) -> str:
    """A read_data file (atom_style sphere / granular: id type diameter density x y z), same for both engines."""
    atoms = lattice_atoms(scene)
    if ntypes < 2:
        raise ValueError("the lattice needs at least 2 atom types (1 mobile, 2 glued)")
    lines = [f"# aeolian lattice for scene '{scene.name}' (bed hash {scene.bed_hash()})", "",
             f"{len(atoms)} atoms", f"{ntypes} atom types", "",
             f"0.0 {scene.domain.Lx:.10g} xlo xhi", f"0.0 {scene.box_Ly:.10g} ylo yhi", f"0.0 {scene.wind.top:.10g} zlo zhi",
             "", "Atoms", ""]
    for i, t, d, rho, x, y, z in atoms:
        lines.append(f"{int(i)} {int(t)} {d:.10g} {rho:.10g} {x:.10g} {y:.10g} {z:.10g}")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------------ decks
def render_bed(scene: Scene, engine: str, lattice_file: str, out_data: str) -> str:
    """The bed-preparation deck. Settling, checked every SETTLE_CHECK time units, until the fastest grain is slower
    than SETTLE_SPEED: under viscous damping (at most three times the fall of the cloud's top at the lightest grain's
    terminal speed, plus 100), then undamped (at most UNDAMPED_CHECKS checks after a first 5 time units); times in
    natural units, converted to steps with the scene's dt."""
    ctx = _base_context(scene, engine)
    a = LOOSE_SPACING * scene.grains.d_max
    per_layer = max(1, int(scene.domain.Lx // a)) * (1 if scene.domain.kind == "quasi2d" else max(1, int(scene.domain.Ly // a)))
    height = a * math.ceil(settled_grains(scene) / per_layer)
    # viscous force per velocity: the lightest grain falls at most at m g / gamma; a weaker damping settles sooner but
    # orders the bed more (docs/validation.md, "The bed")
    gamma = 1.0
    terminal = math.pi / 6.0 * scene.grains.d_min**3 / gamma
    damped = 3.0 * height / terminal + 100.0
    ctx.update(lattice_data=lattice_file, out_data=out_data, settle_gamma=gamma, **bed_cut(scene),
               v_rest=SETTLE_SPEED, chunk=max(1, int(round(SETTLE_CHECK / scene.dt))),
               damped_checks=int(math.ceil(damped / SETTLE_CHECK)), undamped_checks=UNDAMPED_CHECKS,
               relax_steps=int(round(5.0 / scene.dt)))
    return _env(engine).get_template(f"bed.{SUFFIX[engine]}.j2").render(ctx)


def dump_context(scene: Scene, outdir: str | Path, engine: str, steps: dict | None = None) -> dict:
    """Dump part of the template context: intervals in steps (0 = off) and file patterns under `outdir`."""
    dt = scene.dt
    o = scene.outputs
    outdir = Path(outdir)
    ext = "local" if engine == "lammps" else "local"
    return {
        "atoms_every": int(round(o.atoms.every / dt)) if o.atoms.every > 0 else 0,
        "contacts_every": int(round(o.contacts.every / dt)) if o.contacts.every > 0 else 0,
        "atoms_file": str(outdir / "dumps" / "atoms.*.dump"),
        "contacts_file": str(outdir / "dumps" / f"contacts.*.{ext}"),
    }


def launch_selection(scene: Scene, ids: np.ndarray, z: np.ndarray, types: np.ndarray) -> np.ndarray:
    """Ids of the grains launched by the 'launch' initial condition: the highest `launch_fraction` of mobile grains."""
    mobile = types == 1
    n = int(round(scene.initial.launch_fraction * mobile.sum()))
    if n == 0:
        return np.array([], dtype=int)
    order = np.argsort(-z[mobile])
    return np.sort(ids[mobile][order[:n]].astype(int))


def render_transport(scene: Scene, engine: str, *, bed_data: str | None = None, restart: str | None = None,
                     outdir: str | Path = ".", launch_ids=None, with_dumps: bool = True,
                     lammps_pair: str = TRANSPORT_PAIR) -> str:
    """The transport deck, from the bed data file or from a restart (then no initial condition is applied).
    `lammps_pair`: LAMMPS contact style, 'granular' (pair granular, the default) or 'legacy' gran/<law>/history."""
    if (bed_data is None) == (restart is None):
        raise ValueError("give exactly one of bed_data (a fresh start) or restart (a resumed run)")
    ctx = _base_context(scene, engine, lammps_pair)
    launch = restart is None and scene.initial.condition == "launch" and launch_ids is not None and len(launch_ids) > 0
    ctx.update(bed_data=bed_data, restart=restart, launch=launch,
               launch_ids=[int(i) for i in (launch_ids if launch else [])],
               launch_v=scene.initial.launch_speed / math.sqrt(2.0))
    dctx = dump_context(scene, outdir, engine)
    if not with_dumps:
        dctx.update(atoms_every=0, contacts_every=0)
    ctx.update(dctx)
    return _env(engine).get_template(f"transport.{SUFFIX[engine]}.j2").render(ctx)


def render_dumps(scene: Scene, engine: str, outdir: str | Path) -> str:
    """Only the dump commands (issued by the runner once the dump start time is reached)."""
    return _env(engine).get_template(f"dumps.{SUFFIX[engine]}.j2").render(dump_context(scene, outdir, engine))


def ntypes(engine: str) -> int:
    return 3 if engine == "liggghts" else 2


def read_data_atoms(path: str | Path) -> dict[str, np.ndarray]:
    """id, type, diameter, x, y, z of the Atoms section of a LAMMPS/LIGGGHTS data file (atom_style sphere)."""
    lines = Path(path).read_text().splitlines()
    try:
        start = next(i for i, l in enumerate(lines) if l.strip().startswith("Atoms"))
    except StopIteration:
        raise ValueError(f"data file {path} has no Atoms section; re-make the bed with `aeolian dem bed`") from None
    rows = []
    for line in lines[start + 1:]:
        s = line.split("#")[0].split()
        if not s:
            if rows:
                break
            continue
        if not s[0].lstrip("-").isdigit():
            break
        rows.append([float(v) for v in s[:7]])
    a = np.array(rows)
    return {"id": a[:, 0].astype(int), "type": a[:, 1].astype(int), "diameter": a[:, 2],
            "x": a[:, 4], "y": a[:, 5], "z": a[:, 6]}
