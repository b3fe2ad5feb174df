"""Engine throughput and the cost of the external-force path, LAMMPS and LIGGGHTS side by side.

Prints, for ~1000 grains settling on a floor (Hooke contacts, gravity, natural units):
  * bare atom-steps per second of each engine;
  * atom-steps per second with a drag-like external force F = -c v refreshed every 1, 10, 100 steps, and the
    slowdown relative to bare;
  * the isolation costs behind aeolian.engines.run_in_process: child start-up (spawn + engine open), and per-call
    costs inside the child (run(1), array read, command) next to a parent<->child pipe round trip of an
    (N, 3) array, i.e. what a per-call proxy would pay.
The machine is shared: compare the ratios printed in one run, not absolute numbers across runs.

    .venv/bin/python benchmarks/bench_engines.py [--grains 1000] [--steps 2000] [--out benchmarks/results]

Writes OUT/bench_engines.json (benchmarks/record.py).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import time

import numpy as np

from aeolian.engines import run_in_process
from record import Record, add_out_option  # benchmarks/record.py: this script's folder is on sys.path


def scene(name: str, n: int, dt: float) -> list[str]:
    """n grains in touching contact on a cubic lattice (spacing d = 1) on a floor at z = 0, periodic in x and y, so
    gravity loads every contact (a bed, not a gas)."""
    side = math.ceil(n ** (1 / 3))
    length = 1.0 * side
    if name == "lammps":
        e, kn = 0.6, 2e5
        a = -math.log(e)
        gam = 2 * math.sqrt(kn / (math.pi / 12)) * a / math.sqrt(math.pi**2 + a**2)
        lines = ["units lj", "atom_style sphere", "boundary p p f", f"region box block 0 {length} 0 {length} 0 "
                 f"{3 * length}", "create_box 1 box", f"pair_style gran/hooke/history {kn} NULL {gam} NULL 0.5 1",
                 "pair_coeff * *", "comm_modify vel yes", f"timestep {dt}",
                 f"fix wall all wall/gran hooke/history {kn} NULL {gam} NULL 0.5 1 zplane 0.0 NULL"]
        units = ""
    else:
        lines = ["atom_style granular", "atom_modify map array", "boundary p p f", "newton off",
                 "communicate single vel yes", "units lj", "soft_particles yes",
                 f"region box block 0 {length} 0 {length} 0 {3 * length} units box", "create_box 1 box",
                 "fix m1 all property/global youngsModulus peratomtype 1e7",
                 "fix m2 all property/global poissonsRatio peratomtype 0.3",
                 "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.6",
                 "fix m4 all property/global coefficientFriction peratomtypepair 1 0.5",
                 "fix m5 all property/global characteristicVelocity scalar 2.0",
                 "pair_style gran model hooke tangential history", "pair_coeff * *", f"timestep {dt}",
                 "fix wall all wall/gran model hooke tangential history primitive type 1 zplane 0.0"]
        units = " units box"
    k = 0
    for i in range(side):
        for j in range(side):
            for m in range(side):
                if k < n:
                    lines.append(f"create_atoms 1 single {0.5 + i} {0.5 + j} {0.5 + m}{units}")
                    k += 1
    return lines + ["set group all diameter 1 density 1", "fix integrate all nve/sphere",
                    "fix gravity all gravity 1.0 vector 0 0 -1", "neighbor 0.2 bin", "neigh_modify delay 0"]


def _contacts(x: np.ndarray) -> int:
    """Number of overlapping grain pairs (centre distance < d = 1; x, y periodic ignored)."""
    from scipy.spatial import cKDTree
    return len(cKDTree(x).query_pairs(1.0))


def drag(engine):
    """Drag-like force F = -0.1 v (rho_p g~ d^3 units)."""
    return -0.1 * engine.array("v")


def throughput(engine, n: int, steps: int, dt: float) -> dict:
    """Atom-steps per second: bare, then with the external force refreshed every 1, 10, 100 steps."""
    engine.commands(scene(engine.name, n, dt))
    engine.run(100)  # setup and neighbour lists
    out = {"natoms": engine.natoms(), "contacts": _contacts(engine.array("x"))}
    t0 = time.perf_counter()
    engine.run(steps)
    out["bare"] = engine.natoms() * steps / (time.perf_counter() - t0)
    for every in (100, 10, 1):
        engine.set_external_force("all", drag, every=every)
        engine.run(every)  # the setup after the new fix, not timed
        t0 = time.perf_counter()
        engine.run(steps)
        out[every] = engine.natoms() * steps / (time.perf_counter() - t0)
    return out


def call_costs(engine, n: int, repeat: int = 300) -> dict:
    """Seconds per call inside the engine's process: run(1) without setup, array('x') read, the coupling callback's
    fetch of five arrays (views reused while nlocal, nmax stay), a command."""
    engine.commands(scene(engine.name, n, 2e-4))
    engine.run(10)
    out = {}
    t0 = time.perf_counter()
    for _ in range(repeat):
        engine.run(1)
    out["run(1)"] = (time.perf_counter() - t0) / repeat
    t0 = time.perf_counter()
    for _ in range(repeat):
        engine.array("x").sum()
    out["array('x')"] = (time.perf_counter() - t0) / repeat
    names = ("x", "v", "radius", "type", "f")  # the Coupler's fetch (aeolian/coupling.py)
    t0 = time.perf_counter()
    for _ in range(100 * repeat):
        engine.arrays(*names)
    out["arrays(5 names)"] = (time.perf_counter() - t0) / (100 * repeat)
    t0 = time.perf_counter()
    for _ in range(repeat):
        engine.command("variable aeolian_bench equal 1.0")
    out["command"] = (time.perf_counter() - t0) / repeat
    return out


def noop(engine) -> None:
    return None


def _echo(conn) -> None:
    while True:
        msg = conn.recv()
        if msg is None:
            return
        conn.send(msg)


def pipe_roundtrip(n: int, repeat: int = 300) -> float:
    """Seconds per parent->child->parent round trip of an (n, 3) float array (a per-call proxy's floor)."""
    ctx = mp.get_context("spawn")
    a, b = ctx.Pipe()
    p = ctx.Process(target=_echo, args=(b,), daemon=True)
    p.start()
    x = np.random.default_rng(1).random((n, 3))
    a.send(x), a.recv()
    t0 = time.perf_counter()
    for _ in range(repeat):
        a.send(x)
        a.recv()
    dt = (time.perf_counter() - t0) / repeat
    a.send(None)
    p.join(5)
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grains", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=2000)
    add_out_option(ap)
    args = ap.parse_args()
    rec = Record("bench_engines", args.out)
    dt = 2e-4
    engines = ("lammps", "liggghts")

    startup = {}
    for name in engines:
        ts = []
        for _ in range(3):
            t0 = time.perf_counter()
            run_in_process(name, noop, timeout=120)
            ts.append(time.perf_counter() - t0)
        startup[name] = min(ts) * 1e3
    rt = pipe_roundtrip(args.grains)
    costs = {name: run_in_process(name, call_costs, args.grains, timeout=600) for name in engines}
    table = rec.table("calls", f"Isolation costs (start-up: best of 3); a pipe round trip of a ({args.grains}, 3) "
                      f"array parent<->child takes {rt * 1e6:.1f} us",
                      [("", "")] + [(n, ".1f") for n in engines])
    table.add("child start-up + open + close (spawn), ms", *(startup[n] for n in engines))
    for key in costs["lammps"]:
        table.add(f"per call inside the child, us: {key}", *(costs[n][key] * 1e6 for n in engines))
    rec.values(grains=args.grains, steps=args.steps, startup_ms=startup, pipe_roundtrip_us=rt * 1e6)

    res = {name: run_in_process(name, throughput, args.grains, args.steps, dt, timeout=1200) for name in engines}
    table = rec.table("throughput", f"Throughput, {args.grains} grains, {args.steps} steps, dt = {dt} (overlapping "
                      "pairs after 100 steps: " + ", ".join(f"{n} {res[n]['contacts']}" for n in engines) + ")",
                      [("", "")] + [(f"{n} atom-steps/s", ".3g") for n in engines] + [("lammps/liggghts", ".2f")]
                      + [(f"{n} slowdown against bare", ".2f") for n in engines])
    for key, label in (("bare", "bare"), (100, "force every 100"), (10, "force every 10"), (1, "force every 1")):
        a, b = res["lammps"][key], res["liggghts"][key]
        table.add(label, a, b, a / b, *(res[n]["bare"] / res[n][key] for n in engines))
    rec.values(slowdown={n: {str(k): res[n]["bare"] / res[n][k] for k in (100, 10, 1)} for n in engines})
    rec.save()


if __name__ == "__main__":
    main()
