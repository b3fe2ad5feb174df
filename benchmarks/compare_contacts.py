"""LAMMPS against LIGGGHTS, one contact at a time, with the project's own transport decks (smoke scene contact law).

Three single oblique impacts without gravity (the deck's gravity is cancelled), each run for 0.1 time units (one
contact of t_c = 0.03), and the velocity and spin of the moving grain after it:
  * wall:     a grain (d = 1) at v = (1.5, 0, -1) onto the floor wall (fix wall/gran);
  * glued:    the same grain onto a glued grain (type 2, d = 1) right below it;
  * mobile:   two mobile grains (d = 0.97, 1.08) meeting off-centre at (2, 0, 0) and (-1, 0, -0.5).
The normal rebound checks that both engines see the same normal law; the streamwise velocity and the spin show the
tangential law (spring + dashpot, Coulomb cap). The numbers go to docs/dem.md ("LAMMPS against LIGGGHTS, contact by
contact").

    .venv/bin/python benchmarks/compare_contacts.py
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from aeolian import decks
from aeolian.engines import run_in_process
from aeolian.scene import resolve

# case -> [(id, type, diameter, x, z, vx, vz)]; the grain reported is the last one
CASES = {
    "wall": [(1, 2, 1.0, 15.0, 0.5, 0.0, 0.0), (2, 1, 1.0, 4.0, 0.52, 1.5, -1.0)],
    "glued": [(1, 2, 1.0, 15.0, 0.5, 0.0, 0.0), (2, 1, 1.0, 15.0, 1.52, 1.5, -1.0)],
    "mobile": [(1, 2, 1.0, 2.0, 0.5, 0.0, 0.0), (2, 1, 0.97, 14.0, 5.0, 2.0, 0.0), (3, 1, 1.08, 15.1, 5.3, -1.0, -0.5)],
}


def impact(engine, atoms: list, t_end: float = 0.1) -> tuple[list, list]:
    sc = resolve("smoke").with_overrides({"domain.Lx": 20.0})
    y = sc.box_Ly / 2
    with tempfile.TemporaryDirectory() as d:
        data = Path(d) / "atoms.data"
        lines = ["# one impact", "", f"{len(atoms)} atoms", f"{decks.ntypes(engine.name)} atom types", "",
                 "0.0 20 xlo xhi", f"0.0 {sc.box_Ly} ylo yhi", f"0.0 {sc.wind.top} zlo zhi", "", "Atoms", ""]
        lines += [f"{i} {t} {dia} 1.0 {x} {y} {z}" for i, t, dia, x, z, *_ in atoms]
        data.write_text("\n".join(lines) + "\n")
        engine.commands(decks.render_transport(sc, engine.name, bed_data=str(data), outdir=d,
                                               with_dumps=False).splitlines())
        engine.command("fix antigravity mobile gravity 1.0 vector 0 0 1")  # cancels the deck's gravity
        for i, _, _, _, _, vx, vz in atoms:
            engine.commands([f"group g{i} id {i}", f"velocity g{i} set {vx} 0 {vz} units box"])
        engine.run(int(round(t_end / engine.dt())))
        last = int(np.argmax(engine.array("id")))
        return engine.array("v")[last].tolist(), engine.array("omega")[last].tolist()


def main() -> None:
    print(f"{'case':8} {'engine':9} {'vx':>9} {'vz':>9} {'omega_y':>9}")
    for case, atoms in CASES.items():
        for name in decks.ENGINES:
            v, w = run_in_process(name, impact, atoms, timeout=300)
            print(f"{case:8} {name:9} {v[0]:9.4f} {v[2]:9.4f} {w[1]:9.4f}")


if __name__ == "__main__":
    main()
