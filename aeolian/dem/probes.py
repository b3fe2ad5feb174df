"""Small probes of an engine's contact law with the transport decks themselves: one impact, one splash.

Each runs inside an engine child (``aeolian.engines.run_in_process(engine, probe, ...)``) on a scene's rendered
transport deck, without wind, on atoms written to a data file: ``(id, type, diameter, x, z, ...)`` in the plane
y = Ly/2, density 1 (type 1 mobile, 2 glued). The tests compare them between the engines and against a direct
integration of the law (tests/test_contacts.py); benchmarks/compare_engines.py runs them as ensembles.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from aeolian import decks
from aeolian.scene import Scene


def load(engine, scene: Scene, atoms: list, directory: str, lammps_pair: str = decks.TRANSPORT_PAIR,
         velocities: bool = False) -> None:
    """Write `atoms` as a data file in `directory` and run `scene`'s transport deck on it (no wind; `lammps_pair`
    as in :func:`aeolian.decks.render_transport`). `velocities`: the atoms are (id, type, diameter, x, z, v_x, v_z)
    and start with these velocities (a Velocities section: no per-atom group, LAMMPS allows only 32 groups)."""
    data = Path(directory) / "atoms.data"
    lines = ["# aeolian probe", "", f"{len(atoms)} atoms", f"{decks.ntypes(engine.name)} atom types", "",
             f"0.0 {scene.domain.Lx} xlo xhi", f"0.0 {scene.box_Ly} ylo yhi", f"0.0 {scene.wind.top} zlo zhi", "",
             "Atoms", ""]
    lines += [f"{i} {t} {dia} 1.0 {float(x)!r} {scene.box_Ly / 2} {float(z)!r}" for i, t, dia, x, z, *_ in atoms]
    if velocities:
        lines += ["", "Velocities", ""] + [f"{a[0]} {float(a[5])!r} 0.0 {float(a[6])!r} 0.0 0.0 0.0" for a in atoms]
    data.write_text("\n".join(lines) + "\n")
    engine.commands(decks.render_transport(scene, engine.name, bed_data=str(data), outdir=directory,
                                           with_dumps=False, lammps_pair=lammps_pair).splitlines())


def impact(engine, scene: Scene, atoms: list, t_end: float = 0.1,
           lammps_pair: str = decks.TRANSPORT_PAIR) -> tuple[list, list]:
    """`atoms` [(id, type, diameter, x, z, v_x, v_z)] without gravity for `t_end` time units: velocity and spin of
    the highest-id grain after it."""
    with tempfile.TemporaryDirectory() as d:
        load(engine, scene, atoms, d, lammps_pair)
        engine.command("fix antigravity mobile gravity 1.0 vector 0 0 1")  # cancels the deck's gravity
        for i, _, _, _, _, vx, vz in atoms:
            engine.commands([f"group g{i} id {i}", f"velocity g{i} set {vx} 0 {vz} units box"])
        engine.run(int(round(t_end / engine.dt())))
        last = int(np.argmax(engine.array("id")))
        return engine.array("v")[last].tolist(), engine.array("omega")[last].tolist()


def splash(engine, scene: Scene, bed: list, x0: float, speed: float = 15.0, angle: float = 15.0,
           t_end: float = 2.0, lammps_pair: str = decks.TRANSPORT_PAIR) -> tuple[float, int]:
    """One grain shot into the settled `bed` [(id, type, diameter, x, z)] at x0, `speed` sqrt(g d) and `angle`
    degrees below the horizontal, with gravity: the impactor's highest point above the bed top afterwards, and how
    many bed grains rise by more than 1 d above it (sampled every 0.05 time units)."""
    top = max(a[4] for a in bed)
    n = len(bed) + 1
    a = math.radians(angle)
    with tempfile.TemporaryDirectory() as d:
        load(engine, scene, [*bed, (n, 1, 1.0, x0, top + 1.5)], d, lammps_pair)
        engine.commands(["velocity mobile set 0 0 0 units box", f"group imp id {n}",
                         f"velocity imp set {speed * math.cos(a)} 0 {-speed * math.sin(a)} units box"])
        chunk, zmax = int(round(0.05 / engine.dt())), None
        for _ in range(int(round(t_end / 0.05))):
            engine.run(chunk)
            order = np.argsort(engine.array("id"))
            z = engine.array("x")[order, 2]
            zmax = z if zmax is None else np.maximum(zmax, z)
        return float(zmax[-1] - top), int((zmax[:-1] > top + 1.0).sum())


def collide(engine, scene: Scene, atoms: list, nsteps: int, dt: float | None = None,
            lammps_pair: str = decks.TRANSPORT_PAIR) -> dict:
    """`atoms` [(id, type, diameter, x, z, v_x, v_z)] without gravity for `nsteps` steps of `dt` (default: the
    scene's; any value, the scene validator's limit not applied: this probes the steps it forbids), one step at a
    time. Returns, in id order, the positions after every step ("x", (nsteps + 1, n, 3), the start first), the
    final velocities and spins ("v", "omega", (n, 3)) and the step ("dt"). Batches many well-separated pairs into
    one engine run (aeolian.dem.accuracy)."""
    with tempfile.TemporaryDirectory() as d:
        load(engine, scene, atoms, d, lammps_pair, velocities=True)
        engine.command("fix antigravity mobile gravity 1.0 vector 0 0 1")  # cancels the deck's gravity
        if dt is not None:
            engine.command(f"timestep {dt!r}")
        xs = [_by_id(engine, "x")]
        for _ in range(int(nsteps)):
            engine.run(1)
            xs.append(_by_id(engine, "x"))
        return {"x": np.array(xs), "v": _by_id(engine, "v"), "omega": _by_id(engine, "omega"), "dt": engine.dt()}


def splash_samples(engine, scene: Scene, bed: list, impacts: list, dt: float | None = None, speed: float = 30.0,
                   angle: float = 12.0, t_end: float = 1.0, every: float = 0.02, relax: float = 0.3,
                   lammps_pair: str = decks.TRANSPORT_PAIR) -> list[dict]:
    """For each impact point x0 in `impacts`: the settled `bed` [(id, type, diameter, x, z)] at rest and one grain
    (the last id) shot into it from (x0, bed top + 1.5) at `speed` sqrt(g d), `angle` degrees below the horizontal,
    with gravity, at the step `dt` (default the scene's; not validated), the system cleared between impacts. The
    bed first relaxes for `relax` time units under this contact law with the impactor held in place (a bed settled
    at another stiffness moves), then is stopped, and the impactor is shot. Returns per impact the samples every
    `every` time units up to `t_end` in id order: "t" (m,), "x", "v" (m + 1, n, 3, the start after relaxing first), and "ids", "types" (n,). aeolian.dem.accuracy.splash_measures reads them."""
    top = max(a[4] for a in bed)
    n = len(bed) + 1
    a = math.radians(angle)
    out = []
    for x0 in impacts:
        engine.command("clear")
        with tempfile.TemporaryDirectory() as d:
            load(engine, scene, [*bed, (n, 1, 1.0, float(x0), top + 1.5)], d, lammps_pair)
            if dt is not None:
                engine.command(f"timestep {dt!r}")
            engine.commands([f"group imp id {n}", "velocity mobile set 0 0 0 units box"])
            step = engine.dt()
            if relax > 0:  # the bed settles into this contact stiffness with the impactor held, then stops
                engine.command("fix hold imp setforce 0.0 0.0 0.0")
                engine.run(int(round(relax / step)))
                engine.commands(["unfix hold", "velocity mobile set 0 0 0 units box"])
            engine.command(f"velocity imp set {speed * math.cos(a)!r} 0 {-speed * math.sin(a)!r} units box")
            chunk = max(1, int(round(every / step)))
            xs, vs = [_by_id(engine, "x")], [_by_id(engine, "v")]
            for _ in range(int(math.ceil(t_end / (chunk * step) - 1e-9))):
                engine.run(chunk)
                xs.append(_by_id(engine, "x"))
                vs.append(_by_id(engine, "v"))
            out.append({"t": chunk * step * np.arange(1, len(xs)), "x": np.array(xs), "v": np.array(vs),
                        "ids": np.sort(engine.array("id")).astype(int), "types": _by_id(engine, "type").astype(int),
                        "dt": step})
    return out


def bare_rate(engine, scene: Scene, bed: list, dt: float, nsteps: int, launch: bool = True,
              lammps_pair: str = decks.TRANSPORT_PAIR) -> dict:
    """Engine cost of `nsteps` steps of `dt` on the settled `bed` without wind (the scene's launch initial condition
    if `launch`): atoms, steps and the CPU seconds of this process for them (setup excluded)."""
    import time

    with tempfile.TemporaryDirectory() as d:
        load(engine, scene, bed, d, lammps_pair)
        engine.command(f"timestep {dt!r}")
        if launch:
            ids = decks.launch_selection(scene, np.array([b[0] for b in bed]), np.array([b[4] for b in bed]),
                                         np.array([b[1] for b in bed]))
            v = scene.initial.launch_speed / math.sqrt(2.0)
            engine.commands([f"group launched id {' '.join(map(str, ids))}",
                             f"velocity launched set {v!r} 0.0 {v!r} units box"])
        engine.run(1)
        c0, t0 = time.process_time(), time.perf_counter()
        engine.run(int(nsteps))
        return {"natoms": engine.natoms(), "steps": int(nsteps), "cpu": time.process_time() - c0,
                "wall": time.perf_counter() - t0}


def settle(engine, scene: Scene, bed: list, duration: float = 10.0, every: float = 1.0,
           lammps_pair: str = decks.TRANSPORT_PAIR) -> tuple[list, list]:
    """`bed` [(id, type, diameter, x, z)] at rest under gravity for `duration`, no wind: the bed as it then is, and
    the largest grain speed after every `every` time units (a bed's data file is written at rest but not
    necessarily in equilibrium: a bed's upper part can sink by a diameter in the first time units)."""
    with tempfile.TemporaryDirectory() as d:
        load(engine, scene, bed, d, lammps_pair)
        speeds = []
        for _ in range(int(round(duration / every))):
            engine.run(int(round(every / engine.dt())))
            speeds.append(float(np.abs(_by_id(engine, "v")).max()))
        x = _by_id(engine, "x")
        return [(b[0], b[1], b[2], float(x[i, 0]), float(x[i, 2])) for i, b in enumerate(sorted(bed))], speeds


def forces_by_bins(engine, scene: Scene, bed_data: str, sizes: list[float]) -> list[np.ndarray]:
    """The force on every grain of the bed in the data file `bed_data` at its first step under the transport deck
    (contacts and gravity, no wind, nobody launched), in id order, with each neighbour-bin edge of `sizes` (0: the
    engine's default)."""
    with tempfile.TemporaryDirectory() as d:
        engine.commands(decks.render_transport(scene, engine.name, bed_data=bed_data, outdir=d,
                                               with_dumps=False).splitlines())
        out = []
        for size in sizes:
            engine.command(f"neigh_modify binsize {size!r}")
            engine.run(0)
            out.append(_by_id(engine, "f"))
        return out


def _by_id(engine, name: str) -> np.ndarray:
    """Per-atom array `name` of this process's atoms in id order."""
    return np.asarray(engine.array(name))[np.argsort(engine.array("id"))].copy()


def read_bed(path: str | Path) -> list:
    """The Atoms section of a bed's data file (``bed.data`` of ``aeolian dem bed``) as [(id, type, diameter, x, z)]."""
    text = Path(path).read_text()
    block = text[text.index("\nAtoms"):].split("\n\n")[1]  # id type diameter density x y z ...
    rows = (r.split() for r in block.splitlines())
    return [(int(w[0]), int(w[1]), float(w[2]), float(w[4]), float(w[6])) for w in rows]
