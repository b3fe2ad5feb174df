"""Single contacts with the transport decks' own contact law (smoke scene: Hooke, t_c = 0.03, e = 0.9, mu = 0.5), on
both engines: an oblique impact on the floor wall against a direct integration of the law, and impacts between
grains, LAMMPS against LIGGGHTS. Run with ``-rP`` to see the table (docs/dem.md, "LAMMPS against LIGGGHTS, contact
by contact")."""

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest

from aeolian import decks
from aeolian.engines import run_in_process
from aeolian.scene import resolve

V0 = (1.5, -1.0)  # (v_x, v_z) of the impacting grain
# case -> [(id, type, diameter, x, z, vx, vz)]; the grain reported is the last one
CASES = {
    "wall": [(1, 2, 1.0, 15.0, 0.5, 0.0, 0.0), (2, 1, 1.0, 4.0, 0.52, *V0)],
    "glued": [(1, 2, 1.0, 15.0, 0.5, 0.0, 0.0), (2, 1, 1.0, 15.0, 1.52, *V0)],
    "mobile": [(1, 2, 1.0, 2.0, 0.5, 0.0, 0.0), (2, 1, 0.97, 14.0, 5.0, 2.0, 0.0), (3, 1, 1.08, 15.1, 5.3, -1.0, -0.5)],
}


def impact(engine, atoms: list, t_end: float = 0.1) -> tuple[list, list]:
    """The atoms in the smoke transport deck (gravity cancelled), `t_end` time units (one contact of t_c = 0.03);
    velocity and spin of the highest-id grain after it."""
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


def direct_wall_impact(cap: str, t_end: float = 0.1, dt: float = 1e-6) -> tuple[float, float, float]:
    """The same wall impact integrated directly from the law (m_eff = m): F_n = kn delta - m gamma_n v_n; tangential
    F_t = -(kt xi + m gamma_t v_t), xi = int v_t dt over the contact, capped at mu |F_n| with xi rescaled; `cap`
    'total' caps spring + dashpot (LAMMPS), 'spring' caps the spring and drops the dashpot when sliding (LIGGGHTS).
    Returns (v_x, v_z, omega_y) after `t_end`."""
    c = decks._base_context(resolve("smoke"), "lammps")["c"]
    kn, kt, gn, gt, mu = c["kn"], c["kt"], c["gamma_n"], c["gamma_t"], c["friction"]
    r, m = 0.5, math.pi / 6
    inertia = 0.4 * m * r * r
    z, (vx, vz), w, xi = 0.52, V0, 0.0, 0.0
    for _ in range(int(round(t_end / dt))):
        delta = r - z
        if delta > 0:
            vt = vx - r * w  # contact point below the centre: v + omega x (0, 0, -r)
            fn = kn * delta - m * gn * vz
            xi += vt * dt
            if cap == "total":
                ft = -(kt * xi + m * gt * vt)
                if abs(ft) > mu * abs(fn):
                    ft = math.copysign(mu * abs(fn), ft)
                    xi = -(ft + m * gt * vt) / kt
            else:
                ft = -kt * xi
                if abs(ft) > mu * abs(fn):
                    ft = math.copysign(mu * abs(fn), ft)
                    xi = -ft / kt
                else:
                    ft -= m * gt * vt
        else:
            fn = ft = xi = 0.0
        vx += ft / m * dt
        vz += fn / m * dt
        w -= ft * r / inertia * dt  # torque (0, 0, -r) x (F_t, 0, 0) = (0, -r F_t, 0)
        z += vz * dt
    return vx, vz, w


@pytest.mark.parametrize("engine, cap", [("lammps", "total"), ("liggghts", "spring")])
def test_oblique_wall_impact_follows_the_contact_law(engine, cap):
    """The floor wall: rebound, streamwise velocity and spin as the direct integration of each engine's form of the
    Coulomb cap (the engines' dt = t_c/20 against 1e-6 here)."""
    v, w = run_in_process(engine, impact, CASES["wall"], timeout=300)
    vx, vz, wy = direct_wall_impact(cap)
    print(f"{engine}: v_x {v[0]:.4f} v_z {v[2]:.4f} omega_y {w[1]:.4f}; direct {vx:.4f} {vz:.4f} {wy:.4f}")
    assert v[2] == pytest.approx(vz, rel=5e-3)
    assert v[0] == pytest.approx(vx, rel=0.025)
    assert w[1] == pytest.approx(wy, rel=0.01)


@pytest.mark.parametrize("case", ["glued", "mobile"])
def test_engines_agree_on_grain_impacts(case):
    """Grain contacts: the same normal law (rebound to 0.01 of the impact speed) and a tangential response that
    differs by 1-4% (measured; LIGGGHTS caps the spring alone, LAMMPS spring + dashpot)."""
    (va, wa), (vb, wb) = (run_in_process(e, impact, CASES[case], timeout=300) for e in decks.ENGINES)
    print(f"{case}: LAMMPS v {np.round(va, 4)} omega_y {wa[1]:.4f}; LIGGGHTS v {np.round(vb, 4)} omega_y {wb[1]:.4f}")
    speed = math.hypot(*CASES[case][-1][5:])
    assert abs(va[2] - vb[2]) < 0.01 * speed
    assert abs(va[0] - vb[0]) < 0.05 * abs(va[0])
    assert wa[1] == pytest.approx(wb[1], rel=0.05)
