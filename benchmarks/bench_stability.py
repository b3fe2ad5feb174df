"""Numerical stability: the time-step limit of the contact model and the wind solver under stress.

Prints
  1. a binary head-on collision of two mean grains (LAMMPS, the scene's spring-dashpot coefficients) against
     dt / t_c: the measured restitution coefficient against the target, and whether the pair flies apart;
  2. the stability map of a settled bed (the project's bed and transport decks, ~310 grains, quasi-2D, no wind)
     hit by grains shot downward at speed v: dt swept upward as a fraction of the contact time t_c at a few
     stiffnesses (t_c), both contact laws and impact speeds v = 1, 10, 50, 100 (the impact speeds of hops from s ~ 2,
     water-like, to s ~ 1e6, thin atmospheres: hop speeds scale like u* = sqrt(s tau)). Status per run:
       ok           mechanical energy (kinetic + rotational + potential of the mobile grains) never rises above
                    its start by more than 5% of the launched kinetic energy (the system is dissipative),
       energy gain  it does: the integrator pumps energy into the contacts,
       blow-up      lost atoms, a NaN, or a grain faster than 10 v + 10;
     a sweep stops at its first blow-up;
  3. the wind solver (aeolian.wind.WindSolver) on stress cases, each ending in a stated status and a finite profile.

The validator (aeolian.scene) rejects dt > t_c/10 and warns above t_c/20; tests/test_stability_validator.py checks
that it refuses the unstable region found here (aeolian.presets.MEASURED_UNSTABLE_DT_OVER_TC).

    nice -n 10 .venv/bin/python benchmarks/bench_stability.py [--quick] [--out benchmarks/results]

Writes OUT/bench_stability.json (benchmarks/record.py).
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from aeolian import decks
from aeolian.engines import EngineError, run_in_process
from aeolian.scene import resolve
from record import Record, add_out_option  # benchmarks/record.py: this script's folder is on sys.path

FRACTIONS = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.8, 1.0)  # dt / t_c, swept upward
IMPACT = 5.0  # simulated time per bed run: the shot grains hit and rebound


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="one stiffness, fewer speeds (about a minute less)")
    add_out_option(ap)
    args = ap.parse_args()
    rec = Record("bench_stability", args.out)
    t0 = time.perf_counter()
    binary_collisions(rec)
    bed_map(rec, args.quick)
    wind_stress(rec)
    print(f"\nbench_stability total wall time {time.perf_counter() - t0:.1f} s")
    rec.save()


# ------------------------------------------------------------------------------------------------ 1. binary collision
def binary_collisions(rec: Record) -> None:
    base = resolve("smoke")
    rows = run_in_process("lammps", _binary_child, base.to_dict(), FRACTIONS, timeout=300)
    table = rec.table("binary", "1. Binary head-on collision of two mean grains (v_rel = 2), Hooke, t_c = "
                      f"{base.contact.t_c:g}, target e = {base.contact.restitution}",
                      [("dt/t_c", ".3g"), ("steps in contact", "d"), ("e measured", ".4f"), ("e error", "+.4f")])
    for r in rows:
        table.add(r["frac"], r["contact_steps"], r["e"], r["e"] - base.contact.restitution)


def _binary_child(engine, scene_dict: dict, fractions) -> list[dict]:
    from aeolian.scene import Scene

    scene = Scene.from_dict(scene_dict)
    c = scene.contact_coefficients()
    out = []
    for frac in fractions:
        dt = frac * scene.contact.t_c
        engine.command("clear")
        engine.commands(["units lj", "atom_style sphere", "boundary p p p", "comm_modify vel yes",
                         "region box block -5 5 -5 5 -5 5", "create_box 1 box",
                         "create_atoms 1 single -0.6 0 0", "create_atoms 1 single 0.6 0 0",
                         "set type 1 diameter 1 density 1",
                         f"pair_style gran/hooke/history {c['kn']:.10g} {c['kt']:.10g} {c['gamma_n']:.10g} "
                         f"{c['gamma_t']:.10g} {c['friction']} 1", "pair_coeff * *",
                         "velocity all set 0 0 0", "group left id 1", "group right id 2",
                         "velocity left set 1 0 0", "velocity right set -1 0 0",
                         "neighbor 0.2 bin", "fix nve all nve/sphere", f"timestep {dt:.10g}"])
        n_contact, steps = 0, int(round(1.0 / dt))
        for _ in range(steps):
            engine.run(1)
            x = engine.array("x")
            if abs(x[1, 0] - x[0, 0]) < 1.0:
                n_contact += 1
        v = engine.array("v")
        out.append({"frac": frac, "contact_steps": n_contact, "e": float((v[1, 0] - v[0, 0]) / 2.0)})
    return out


# ------------------------------------------------------------------------------------------------ 2. bed map
def bed_map(rec: Record, quick: bool) -> None:
    from aeolian.dem.bed import prepare_bed

    cases = [("hooke", 0.03, v) for v in ((1.0, 10.0) if quick else (1.0, 10.0, 50.0))]
    if not quick:
        cases += [("hooke", 0.03, 100.0), ("hooke", 0.01, 10.0), ("hooke", 0.1, 10.0)]
        cases += [("hertz", 0.03, v) for v in (1.0, 10.0, 50.0, 100.0)] + [("hertz", 0.01, 10.0)]
    scene = resolve("smoke").with_overrides(["domain.Lx=30", "initial.launch_fraction=0.1", "coupling.window=50"])
    with tempfile.TemporaryDirectory(prefix="aeolian-stability-") as tmp:
        bed = prepare_bed(scene, "lammps", Path(tmp) / "beds")
        t0 = time.perf_counter()
        results = run_in_process("lammps", _map_child, scene.to_dict(), str(bed / "bed.data"), tmp, cases,
                                 FRACTIONS, timeout=1800)
        wall = time.perf_counter() - t0
    table = rec.table("map", f"2. Stability map: settled bed of {results[0]['natoms']} grains (quasi-2D, Lx = "
                      f"{scene.domain.Lx:g}), {scene.initial.launch_fraction:.0%} of the mobile grains shot down into "
                      f"it at 45 deg with speed v, {IMPACT} time units per run; dE = max rise of the mechanical energy "
                      f"over the run / launched kinetic energy (map wall time {wall:.1f} s, {len(results)} runs in one "
                      "engine process)",
                      [("law", ""), ("t_c", ".3g"), ("v", ".0f"), ("dt/t_c", ".3g"), ("status", ""), ("dE", ".3g"),
                       ("max speed", ".4g"), ("note", "")])
    limits = {}
    for r in results:
        table.add(r["law"], r["t_c"], r["v"], r["frac"], r["status"], r["dE"], r["vmax"], r["note"])
        key = (r["law"], r["t_c"], r["v"])
        limits.setdefault(key, [None, None])
        if r["status"] != "ok" and limits[key][0] is None:
            limits[key][0] = r["frac"]
        if r["status"] == "blow-up" and limits[key][1] is None:
            limits[key][1] = r["frac"]
    table = rec.table("limits", "First dt/t_c that is not ok / that blows up, per (law, t_c, v)",
                      [("law", ""), ("t_c", "g"), ("v", "g"), ("first dt/t_c not ok", "g"), ("first blow-up", "g")])
    for (law, tc, v), (bad, boom) in limits.items():
        table.add(law, tc, v, bad, boom)


def _map_child(engine, scene_dict: dict, bed_data: str, tmp: str, cases, fractions) -> list[dict]:
    from aeolian.scene import Scene

    out = []
    for law, t_c, v in cases:
        for frac in fractions:
            scene = Scene.from_dict(scene_dict).with_overrides([f"contact.law={law}", f"contact.t_c={t_c}"])
            scene.time.dt = frac * t_c  # past the validator on purpose: this is the map it is checked against
            row = {"law": law, "t_c": t_c, "v": v, "frac": frac, "natoms": 0, "note": ""}
            row.update(_shoot(engine, scene, bed_data, tmp, v))
            out.append(row)
            if row["status"] == "blow-up":
                break
    return out


def _shoot(engine, scene, bed_data: str, tmp: str, v: float) -> dict:
    atoms = decks.read_data_atoms(bed_data)
    ids = decks.launch_selection(scene, atoms["id"], atoms["z"], atoms["type"])
    deck = decks.render_transport(scene, "lammps", bed_data=bed_data, outdir=tmp, launch_ids=ids, with_dumps=False)
    engine.command("clear")
    engine.commands(deck.splitlines())
    engine.command(f"velocity launched set {v / math.sqrt(2):.6g} 0.0 {-v / math.sqrt(2):.6g} units box")
    engine.command("thermo 0")
    engine.run(0)
    mobile = engine.array("type") == 1
    e0 = _mech_energy(engine, mobile)
    ke0 = 0.5 * float((engine.array("mass")[mobile] * (engine.array("v")[mobile] ** 2).sum(1)).sum())
    steps = int(round(IMPACT / scene.dt))
    chunk = max(1, steps // 40)
    emax, vmax, status, note = e0, 0.0, "ok", ""
    done = 0
    try:
        while done < steps:
            engine.run(min(chunk, steps - done))
            done += chunk
            vel = engine.array("v")
            if not np.all(np.isfinite(vel)) or not np.all(np.isfinite(engine.array("x"))):
                status, note = "blow-up", "NaN"
                break
            vmax = max(vmax, float(np.sqrt((vel**2).sum(1)).max()))
            emax = max(emax, _mech_energy(engine, mobile))
            if vmax > 10 * v + 10:
                status, note = "blow-up", "runaway speed"
                break
    except EngineError as exc:
        status, note = "blow-up", "lost atoms" if "ost atoms" in str(exc) else str(exc).splitlines()[0][:60]
    de = (emax - e0) / ke0 if ke0 > 0 else float("nan")
    if status == "ok" and de > 0.05:
        status = "energy gain"
    return {"status": status, "dE": de, "vmax": vmax, "note": note, "natoms": int(atoms["id"].size)}


def _mech_energy(engine, mobile: np.ndarray) -> float:
    """Kinetic + rotational + potential energy (g~ = 1) of the mobile grains; contact springs are not counted."""
    m = engine.array("mass")[mobile]
    v = engine.array("v")[mobile]
    w = engine.array("omega")[mobile]
    r = engine.array("radius")[mobile]
    z = engine.array("x")[mobile, 2]
    inertia = 0.4 * m * r**2
    return float((0.5 * m * (v**2).sum(1) + 0.5 * inertia * (w**2).sum(1) + m * z).sum())


# ------------------------------------------------------------------------------------------------ 3. wind solver
def wind_stress(rec: Record) -> None:
    from aeolian.drag import viscosity_from_settling
    from aeolian.wind import WindSolver

    table = rec.table("wind", "3. Wind solver stress cases (mixing_length closure unless said; grid from the bed at "
                      "z = 0, dz = 0.5)", [("case", ""), ("finite profile", ""), ("u_top", ".4g"), ("ms/call", ".2f"),
                                           ("stated status", "")])
    nu2000 = viscosity_from_settling(30.0, 2000.0, "duran")
    cases = []
    z = np.arange(0.0, 150.01, 0.5)
    tau = 0.05
    cases.append(("tau_g = 1.5 tau near the bed (reverse shear)", WindSolver(z, 2000.0, tau, nu2000),
                  tau * 1.5 * np.exp(-z / 3.0), None))
    cases.append(("tau_g = tau everywhere (no fluid stress)", WindSolver(z, 2000.0, tau, nu2000),
                  np.full_like(z, tau), None))
    cases.append(("near threshold: tau_g = 0.99 tau below z = 1", WindSolver(z, 2000.0, 0.011, nu2000),
                  np.where(z < 1.0, 0.99 * 0.011, 0.0), None))
    cases.append(("NaN entries in tau_g (broken binning)", WindSolver(z, 2000.0, tau, nu2000),
                  np.where(z % 10 < 0.5, np.nan, 0.5 * tau * np.exp(-z / 5.0)), None))
    z_tall = np.arange(0.0, 5000.01, 0.5)
    nu_high = viscosity_from_settling(150.0, 1e6, "duran")
    cases.append(("s = 1e6, tall domain (10^4 cells to z = 5000)", WindSolver(z_tall, 1e6, 0.002, nu_high),
                  0.002 * 0.9 * np.exp(-z_tall / 300.0), None))
    cases.append(("s = 2 (water-like), tau = 0.5", WindSolver(z, 2.0, 0.5, viscosity_from_settling(1.0, 2.0, "duran")),
                  0.5 * 0.5 * np.exp(-z / 2.0), None))
    cases.append(("fully_rough, z_s above the grid top", WindSolver(z, 2000.0, tau, closure="fully_rough"),
                  np.zeros_like(z), 200.0))
    cases.append(("fully_rough, tau_g = 1.5 tau near the bed", WindSolver(z, 2000.0, tau, closure="fully_rough"),
                  tau * 1.5 * np.exp(-z / 3.0), 1.0))
    for name, solver, taug, z_s in cases:
        t0 = time.perf_counter()
        prof = solver.profile(taug, z_s=z_s)
        ms = 1e3 * (time.perf_counter() - t0)
        finite = bool(np.all(np.isfinite(prof.u)))
        table.add(name, "yes" if finite else "no", prof.u[-1], ms, prof.status.message)


if __name__ == "__main__":
    main()
