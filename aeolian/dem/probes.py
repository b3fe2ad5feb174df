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


def load(engine, scene: Scene, atoms: list, directory: str, lammps_pair: str = decks.TRANSPORT_PAIR) -> None:
    """Write `atoms` as a data file in `directory` and run `scene`'s transport deck on it (no wind; `lammps_pair`
    as in :func:`aeolian.decks.render_transport`)."""
    data = Path(directory) / "atoms.data"
    lines = ["# aeolian probe", "", f"{len(atoms)} atoms", f"{decks.ntypes(engine.name)} atom types", "",
             f"0.0 {scene.domain.Lx} xlo xhi", f"0.0 {scene.box_Ly} ylo yhi", f"0.0 {scene.wind.top} zlo zhi", "",
             "Atoms", ""]
    lines += [f"{i} {t} {dia} 1.0 {x} {scene.box_Ly / 2} {z}" for i, t, dia, x, z, *_ in atoms]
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


def read_bed(path: str | Path) -> list:
    """The Atoms section of a bed's data file (``bed.data`` of ``aeolian dem bed``) as [(id, type, diameter, x, z)]."""
    text = Path(path).read_text()
    block = text[text.index("\nAtoms"):].split("\n\n")[1]  # id type diameter density x y z ...
    rows = (r.split() for r in block.splitlines())
    return [(int(w[0]), int(w[1]), float(w[2]), float(w[4]), float(w[6])) for w in rows]
